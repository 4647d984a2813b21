"""The sampled ESO (35)-(41) against its closed forms, and the compiled recursion against numpy.

For the paper's three-state chain the zero-order-hold model is
``Ad = [[1, T, T^2/2], [0, 1, T], [0, 0, 1]]``, ``Bd = [T^2/2, T, 0]``; the current
observer's gain with all eigenvalues at beta = exp(-w_o T) is
``Lc = [1 - beta^3, 3/(2T)(1 - beta)^2(1 + beta), (1 - beta)^3/T^2]``, the predictive
one's ``Lp = Ad Lc``, and Euler's is T L with L = [3 w_o, 3 w_o^2, w_o^3] (41).
"""

from __future__ import annotations

import math

import numpy as np
import pytest

from wmr_adrc.errors import ConfigError
from wmr_adrc.observers.eso import (
    chain_matrices,
    continuous_gains,
    design_eso,
    half_gain_poles,
    initial_state,
    observer_estimate,
    observer_update,
    zoh_model,
)

CASES = [(6.0, 0.001), (12.0, 0.01), (40.0, 0.005)]


def _closed_form(w, T):
    b = math.exp(-w * T)
    Ad = np.array([[1, T, T * T / 2], [0, 1, T], [0, 0, 1]])
    Bd = np.array([T * T / 2, T, 0.0])
    Lc = np.array([1 - b**3, 1.5 / T * (1 - b) ** 2 * (1 + b), (1 - b) ** 3 / T**2])
    return Ad, Bd, Lc


@pytest.mark.parametrize("w, T", CASES)
def test_current_form_recursion_is_the_closed_form(w, T):
    Ad, Bd, Lc = _closed_form(w, T)
    C = np.array([1.0, 0.0, 0.0])
    o = design_eso(w, T, "current")
    P = np.eye(3) - np.outer(Lc, C)  # zhat = z + Lc (y - C z)
    np.testing.assert_allclose(o.P, P, rtol=1e-9, atol=1e-12)
    np.testing.assert_allclose(o.q, Lc, rtol=1e-9)
    np.testing.assert_allclose(o.Phi, Ad @ P, rtol=1e-9, atol=1e-9)  # z+ = Ad zhat + Bd nu
    np.testing.assert_allclose(o.g_nu, Bd, rtol=1e-12)
    np.testing.assert_allclose(o.g_y, Ad @ Lc, rtol=1e-9)
    np.testing.assert_allclose(o.tau_out, [0, 0, 1])
    assert o.bandwidth == w and o.sample_time == T and o.form == "current" and o.order == 3


@pytest.mark.parametrize("w, T", CASES)
def test_predictive_form_recursion_is_the_closed_form(w, T):
    Ad, Bd, Lc = _closed_form(w, T)
    Lp = Ad @ Lc
    o = design_eso(w, T, "predictive")
    np.testing.assert_allclose(o.gain, Lp, rtol=1e-9)
    np.testing.assert_allclose(o.P, np.eye(3), atol=0)
    np.testing.assert_allclose(o.q, 0.0, atol=0)
    np.testing.assert_allclose(o.Phi, Ad - np.outer(Lp, [1, 0, 0]), rtol=1e-9, atol=1e-9)
    np.testing.assert_allclose(o.g_nu, Bd, rtol=1e-12)
    np.testing.assert_allclose(o.g_y, Lp, rtol=1e-9)
    np.testing.assert_allclose(np.poly(o.Phi), np.poly(np.full(3, math.exp(-w * T))), atol=1e-9)


@pytest.mark.parametrize("w, T", [(6.0, 0.001), (100.0, 0.01)])
def test_euler_form_is_forward_euler_of_37(w, T):
    L = np.array([3 * w, 3 * w * w, w**3])
    A = np.eye(3, k=1)
    o = design_eso(w, T, "euler")
    np.testing.assert_allclose(o.Phi, np.eye(3) + T * (A - np.outer(L, [1, 0, 0])), rtol=1e-14)
    np.testing.assert_allclose(o.g_nu, [0, T, 0], rtol=1e-14)
    np.testing.assert_allclose(o.g_y, T * L, rtol=1e-14)
    np.testing.assert_allclose(o.P, np.eye(3))
    np.testing.assert_allclose(o.q, 0.0)
    h = design_eso(w, T, "euler", half_gain=True)
    np.testing.assert_allclose(h.g_y, T * L / 2, rtol=1e-14)


def test_four_state_chain_and_its_gains():
    A, B, C = chain_matrices(4)
    np.testing.assert_array_equal(A, np.eye(4, k=1))
    np.testing.assert_array_equal(B, [0, 1, 0, 0])
    np.testing.assert_array_equal(C, [1, 0, 0, 0])
    w = 3.0
    np.testing.assert_allclose(continuous_gains(w, 4), [4 * w, 6 * w**2, 4 * w**3, w**4], rtol=1e-15)
    T = 0.1
    Ad, Bd = zoh_model(T, 4)
    np.testing.assert_allclose(Ad, [[1, T, T**2 / 2, T**3 / 6], [0, 1, T, T**2 / 2], [0, 0, 1, T], [0, 0, 0, 1]],
                               rtol=1e-14, atol=1e-16)  # fmt: skip
    np.testing.assert_allclose(Bd, [T**2 / 2, T, 0, 0], rtol=1e-14, atol=1e-16)
    o = design_eso(w, T, "current", n=4)
    np.testing.assert_allclose(np.poly(o.Phi), np.poly(np.full(4, math.exp(-w * T))), atol=1e-9)
    with pytest.raises(ConfigError, match="observer.order"):
        chain_matrices(2)


def test_initial_state_is_position_velocity_zero_disturbance():
    o = design_eso(6.0, 0.01, "current", n=4)
    np.testing.assert_array_equal(initial_state(o, 1.5, -0.25), [1.5, -0.25, 0.0, 0.0])


@pytest.mark.parametrize("ax, off", [(0, 1), (1, 4)])
def test_compiled_recursion_is_the_matrix_products(ax, off):
    rng = np.random.default_rng(ax)
    n = 3
    P, Phi = rng.normal(size=(2, n, n)), rng.normal(size=(2, n, n))
    q, g_nu, g_y = rng.normal(size=(2, n)), rng.normal(size=(2, n)), rng.normal(size=(2, n))
    state = rng.normal(size=1 + 2 * n)
    z = state[off : off + n].copy()
    y, nu = 0.7, -1.3
    est = np.empty(n)
    observer_estimate(P, q, ax, state, off, y, est)
    np.testing.assert_allclose(est, P[ax] @ z + q[ax] * y, rtol=1e-13)
    before = state.copy()
    observer_update(Phi, g_nu, g_y, ax, state, off, nu, y, np.empty(n))
    np.testing.assert_allclose(state[off : off + n], Phi[ax] @ z + g_nu[ax] * nu + g_y[ax] * y, rtol=1e-13)
    mask = np.ones(state.size, bool)
    mask[off : off + n] = False
    np.testing.assert_array_equal(state[mask], before[mask])  # the other channel is untouched


def test_defaults_are_the_papers_three_state_current_observer():
    A, B, C = chain_matrices()
    assert A.shape == (3, 3) and B.shape == (3,) and C.shape == (3,)
    np.testing.assert_allclose(continuous_gains(2.0), [6.0, 12.0, 8.0], rtol=1e-15)  # (41)
    Ad, Bd = zoh_model(0.1)
    assert Ad.shape == (3, 3)
    o = design_eso(6.0, 0.01)
    assert o.form == "current" and o.order == 3
    np.testing.assert_allclose(o.q, _closed_form(6.0, 0.01)[2], rtol=1e-9)  # full gains, not halved


def _by_imag(z):
    z = np.asarray(z, complex)
    return z[np.argsort(z.imag)]


@pytest.mark.parametrize("n", [3, 4, 5])
def test_half_gain_poles_are_the_roots_of_the_halved_polynomial(n):
    """Half gains L/2: s^n + sum (L_i / 2) s^(n-i) = ((s + w)^n + s^n) / 2, roots on Re s = -w/2."""
    w = 6.0
    got = _by_imag(half_gain_poles(w, n))
    want = _by_imag(np.roots(np.poly(np.full(n, -w)) + np.eye(1, n + 1)[0]))
    np.testing.assert_allclose(got, want, rtol=1e-9, atol=1e-9)
    if n == 3:
        h = w * 3**0.5 / 2
        np.testing.assert_allclose(_by_imag(half_gain_poles(w)), [-w / 2 - 1j * h, -w / 2, -w / 2 + 1j * h],
                                   rtol=1e-12, atol=1e-12)  # fmt: skip
    o = design_eso(w, 0.01, "current", n=n, half_gain=True)
    np.testing.assert_allclose(np.poly(o.Phi), np.real(np.poly(np.exp(want * 0.01))), atol=1e-9)
