"""The sampled extended state observer (35)-(41)."""

import math

import numpy as np
import pytest
from scipy.integrate import solve_ivp

from wmr_adrc.errors import ConfigError
from wmr_adrc.observers import OBSERVER_FORMS, chain_matrices, continuous_gains, design_eso


def run_discrete(obs, y, nu, z0):
    """Run the documented recursion in plain numpy; returns zhat per sample."""
    z = z0.copy()
    out = []
    for yk, nk in zip(y, nu):
        out.append(obs.P @ z + obs.q * yk)
        z = obs.Phi @ z + obs.g_nu * nk + obs.g_y * yk
    return np.array(out)


def test_continuous_gains_are_41():
    np.testing.assert_allclose(continuous_gains(6.0), [18.0, 108.0, 216.0])


@pytest.mark.parametrize("w_o, T", [(6.0, 1e-3), (20.0, 1e-2), (50.0, 5e-3)])
def test_current_gains_match_closed_form(w_o, T):
    # closed form of the current discrete ESO (Herbst 2013, Miklosovic et al.):
    # l1 = 1 - b^3, l2 = 3/(2T) (1-b)^2 (1+b), l3 = (1-b)^3 / T^2, b = exp(-w_o T)
    b = math.exp(-w_o * T)
    expected = [1 - b**3, 1.5 / T * (1 - b) ** 2 * (1 + b), (1 - b) ** 3 / T**2]
    np.testing.assert_allclose(design_eso(w_o, T, "current").gain, expected, rtol=1e-9)


@pytest.mark.parametrize("w_o, T", [(6.0, 1e-3), (20.0, 1e-2), (50.0, 5e-3)])
def test_closed_form_eso_equals_the_generic_recursion(w_o, T):
    # the paper's ESO is written out in closed form (paper_eso); the generic design (exact
    # ZOH by expm, Ackermann in scaled coordinates) used for every other observer must
    # give the same recursion
    from wmr_adrc.observers.eso import _chain_gain_scaled, paper_eso, zoh_model

    closed = paper_eso(w_o, T)
    Ad, Bd = zoh_model(T, 3)
    L = np.array([1.0, 1.0 / T, 1.0 / T**2]) * _chain_gain_scaled(3, math.exp(-w_o * T), current=True)
    P = np.eye(3) - np.outer(L, [1.0, 0.0, 0.0])
    for got, want in [(closed.P, P), (closed.q, L), (closed.Phi, Ad @ P), (closed.g_nu, Bd), (closed.g_y, Ad @ L)]:
        np.testing.assert_allclose(got, want, rtol=1e-9, atol=1e-12 * np.max(np.abs(want)))


@pytest.mark.parametrize("form", ["current", "predictive"])
@pytest.mark.parametrize("w_o, T", [(6.0, 1e-3), (30.0, 1e-2)])
def test_error_poles_at_exact_pole_map(form, w_o, T):
    obs = design_eso(w_o, T, form)
    beta = math.exp(-w_o * T)
    np.testing.assert_allclose(np.poly(obs.Phi), np.poly([beta] * 3), atol=1e-11)


def test_euler_poles_and_bound():
    obs = design_eso(6.0, 0.01, "euler")
    np.testing.assert_allclose(np.poly(obs.Phi), np.poly([1 - 0.06] * 3), atol=1e-12)
    with pytest.raises(ConfigError, match="observer_bandwidth \\* sample_time"):
        design_eso(200.0, 0.01, "euler")


def _continuous_reference(w_o, t_end, y, nu, z0):
    A, B, C = chain_matrices(3)
    L = continuous_gains(w_o)

    def rhs(t, z):  # (37)
        return A @ z + B * nu(t) + L * (y(t) - C @ z)

    return solve_ivp(rhs, (0, t_end), z0, rtol=1e-11, atol=1e-12, dense_output=True)


@pytest.mark.parametrize("form", OBSERVER_FORMS)
def test_discrete_tends_to_continuous_observer(form):
    w_o, t_end = 6.0, 2.0
    y = lambda t: np.sin(t) + 0.5 * t**2  # noqa: E731
    nu = lambda t: np.cos(2 * t)  # noqa: E731
    z0 = np.array([0.2, 0.5, -1.0])
    sol = _continuous_reference(w_o, t_end, y, nu, z0)
    errs = []
    for T in (1e-2, 1e-3, 1e-4):
        n = int(round(t_end / T))
        t = np.arange(n + 1) * T
        zh = run_discrete(design_eso(w_o, T, form), y(t), nu(t), z0)
        errs.append(np.max(np.abs(zh[-1] - sol.sol(t_end)) / (1 + np.abs(sol.sol(t_end)))))
    # first order in T: each tenfold smaller period cuts the gap about tenfold
    assert errs[1] < errs[0] / 5 and errs[2] < errs[1] / 5, errs
    assert errs[2] < 2e-3


@pytest.mark.parametrize("form", OBSERVER_FORMS)
def test_converges_to_constant_disturbance(form):
    # plant alpha'' = nu + tau0 sampled exactly, nu = 0.4 constant
    T, tau0, nu0 = 1e-3, 2.5, 0.4
    t = np.arange(4001) * T
    y = 1.0 + 0.3 * t + 0.5 * (nu0 + tau0) * t**2
    obs = design_eso(6.0, T, form)
    zh = run_discrete(obs, y, np.full(t.size, nu0), np.array([1.0, 0.3, 0.0]))
    assert abs(zh[-1, 2] - tau0) < 1e-4
    v_true = 0.3 + (nu0 + tau0) * t[-1]
    if form == "euler":
        # forward Euler lags the velocity of a constant acceleration a by a T / 2
        assert zh[-1, 1] - v_true == pytest.approx((nu0 + tau0) * T / 2, rel=1e-3)
    else:  # the ZOH model is exact for a double integrator under constant input
        assert abs(zh[-1, 1] - v_true) < 1e-6


def test_compiled_recursion_equals_documented_form():
    from wmr_adrc.observers import observer_estimate, observer_update

    obs = design_eso(6.0, 1e-3, "current")
    st = lambda a: np.stack([a, a])  # noqa: E731
    P, q, Phi, gnu, gy = (st(a) for a in (obs.P, obs.q, obs.Phi, obs.g_nu, obs.g_y))
    z = np.array([9.0, 0.1, 0.2, 0.3, 0.1, 0.2, 0.3])
    zh, work = np.zeros(3), np.zeros(3)
    observer_estimate(P, q, 0, z, 1, 0.15, zh)
    np.testing.assert_allclose(zh, obs.P @ z[1:4] + obs.q * 0.15, rtol=1e-15)
    expect = obs.Phi @ z[1:4] + obs.g_nu * 0.7 + obs.g_y * 0.15
    observer_update(Phi, gnu, gy, 0, z, 1, 0.7, 0.15, work)
    np.testing.assert_allclose(z[1:4], expect, rtol=1e-15)
    assert z[0] == 9.0


@pytest.mark.parametrize("bad", [0.0, -1.0, float("inf")])
def test_bad_bandwidth(bad):
    with pytest.raises(ConfigError, match="observer_bandwidth"):
        design_eso(bad, 1e-3)
