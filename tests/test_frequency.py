"""Frequency analysis of the flat channel: analytic transfers, sampling limits, prediction vs simulation."""

from __future__ import annotations

import math

import numpy as np
import pytest
from hypothesis import assume, given, settings
from hypothesis import strategies as st
from scipy.linalg import expm

from analysis_scenarios import no_slip
from wmr_adrc.analysis.frequency import (
    channel_loop,
    channel_response,
    continuous_estimate_system,
    fit_sinusoids,
    predict_scenario,
    sample_entry,
)
from wmr_adrc.errors import ConfigError
from wmr_adrc.observers.eso import design_eso
from wmr_adrc.observers.extended import design_observer
from wmr_adrc.scenario import load_scenario
from wmr_adrc.simulation import simulate

OMEGA = np.array([0.3, 1.0, 4.0, 12.0, 40.0])


def leso_analytic(w_o, om):
    s = 1j * np.asarray(om)
    return w_o**3 / (s + w_o) ** 3


@pytest.mark.parametrize("w_o", [2.0, 6.0, 25.0])
def test_continuous_leso_estimate_is_wo3_over_s_plus_wo_cubed(w_o):
    sys = continuous_estimate_system(w_o)
    H = np.asarray(sys(1j * OMEGA, squeeze=True))
    np.testing.assert_allclose(H, leso_analytic(w_o, OMEGA), rtol=1e-10, atol=1e-13)


def test_paper_numbers_at_the_wind_frequency():
    # NOTES.md: w_o = 6, wind at 4 rad/s -> |.| ~ 0.58, phase ~ -101 deg
    H = complex(np.asarray(continuous_estimate_system(6.0)(4j, squeeze=True)))
    assert abs(H) == pytest.approx((6 / math.sqrt(52)) ** 3, rel=1e-12)
    assert math.degrees(np.angle(H)) == pytest.approx(-3 * math.degrees(math.atan(4 / 6)), abs=1e-9)
    assert abs(H) == pytest.approx(0.576, abs=1e-3)
    assert math.degrees(np.angle(H)) == pytest.approx(-101.07, abs=0.01)


@pytest.mark.parametrize("form", ["current", "predictive", "euler"])
def test_discrete_leso_tends_to_continuous_as_T_shrinks(form):
    errs = []
    for T in (1e-2, 1e-3, 1e-4):
        loop = channel_loop(design_eso(6.0, T, form), 2.0)
        H = channel_response(loop, OMEGA).curves["tau_hat/tau"]
        errs.append(np.max(np.abs(H - leso_analytic(6.0, OMEGA))))
    # first order in T: each decade of T removes about a decade of error
    assert errs[0] > errs[1] > errs[2]
    assert errs[1] < 0.3 * errs[0] and errs[2] < 0.3 * errs[1]
    assert errs[2] < 2e-3


def test_estimate_transfer_does_not_depend_on_controller():
    obs = design_eso(6.0, 1e-3)
    a = channel_response(channel_loop(obs, 1.0), OMEGA).curves["tau_hat/tau"]
    b = channel_response(channel_loop(obs, 3.0), OMEGA).curves["tau_hat/tau"]
    np.testing.assert_allclose(a, b, rtol=1e-8, atol=1e-10)


def test_wind_entry_equals_j_omega_times_tau_entry():
    # Delta entering p' is tau = Delta' entering the acceleration: exactly, sampled
    loop = channel_loop(design_observer("resonant", 8.0, 5e-3, frequencies=(4.0,)), 2.0)
    r = channel_response(loop, OMEGA)
    np.testing.assert_allclose(r.curves["error/wind"], 1j * OMEGA * r.curves["error/tau"], rtol=1e-9, atol=1e-14)


def test_sample_entry_matches_quadrature():
    T, w = 0.02, 7.0
    s = np.linspace(0.0, T, 20001)
    f = np.exp(1j * w * s)
    vel = np.trapezoid(f, s)
    acc = np.array([np.trapezoid((T - s) * f, s), np.trapezoid(f, s)])
    np.testing.assert_allclose(sample_entry([w], T, "velocity")[:, 0], [vel, 0.0], rtol=1e-7, atol=1e-12)
    np.testing.assert_allclose(sample_entry([w], T, "acceleration")[:, 0], acc, rtol=1e-7)
    # and the matrix exponential of the augmented system, at small and large w T
    for T, w in ((1e-3, 0.01), (0.05, 60.0)):
        M = np.zeros((3, 3), dtype=complex)
        M[0, 1] = T
        M[1, 2] = T
        M[2, 2] = 1j * w * T
        np.testing.assert_allclose(sample_entry([w], T)[:, 0], expm(M)[:2, 2], rtol=1e-12)


def test_noise_gain_matches_simulated_variance():
    # H2 norm from the Lyapunov equation against a direct run of the loop on white noise
    import control

    loop = channel_loop(design_eso(20.0, 1e-3), 2.0)
    g = loop.noise_gains()
    rng = np.random.default_rng(1)
    n = rng.standard_normal(200_000)
    u = np.zeros((3, n.size))
    u[2] = n
    resp = control.forced_response(loop.system, U=u)
    nu = resp.outputs[1][20_000:]
    assert np.std(nu) == pytest.approx(g["nu"], rel=0.02)
    # more observer bandwidth, more command noise
    assert channel_loop(design_eso(40.0, 1e-3), 2.0).noise_gains()["nu"] > 2 * g["nu"]


@pytest.mark.parametrize("w_o, T, kind", [(3.0, 1e-3, "leso"), (60.0, 1e-3, "gpi"), (8.0, 1e-2, "resonant")])
def test_noise_gain_matches_frequency_domain_integral(w_o, T, kind):
    # ||H||_2^2 = (1/2 pi) int_{-pi}^{pi} |H(e^{j theta})|^2 d theta, by quadrature on the response
    obs = design_observer(kind, w_o, T, "current", 1 if kind == "gpi" else 0, (4.0,) if kind == "resonant" else ())
    loop = channel_loop(obs, 2.0)
    theta = np.concatenate([[0.0], np.geomspace(1e-8, math.pi, 20_000)])  # fine where the loop resonates
    z = np.exp(1j * theta)
    H = np.asarray(loop.system(z, squeeze=False))[:, 2, :]
    h2 = np.sqrt(np.trapezoid(np.abs(H) ** 2, theta, axis=1) / math.pi)
    g = loop.noise_gains()
    for i, name in enumerate(("error", "nu", "tau_hat")):
        assert g[name] == pytest.approx(h2[i], rel=2e-3), name


def test_unstable_loop_is_reported():
    loop = channel_loop(design_eso(1900.0, 1e-3, "euler"), 2.0)
    assert not loop.stable and loop.spectral_radius > 1
    assert loop.noise_gains()["nu"] == math.inf


def test_bad_inputs_are_config_errors():
    with pytest.raises(ConfigError, match="controller_bandwidth"):
        channel_loop(design_eso(6.0, 1e-3), -1.0)
    with pytest.raises(ConfigError, match="noise_xy"):
        from wmr_adrc.analysis.frequency import predict

        loop = channel_loop(design_eso(6.0, 1e-3), 2.0)
        s = load_scenario("paper")
        predict(loop, s.disturbance_x, s.disturbance_y, noise_xy=-1.0)


# ----------------------------------------------------------------- prediction vs simulation
CASES = [
    # paper-like wind (offset + 4 rad/s) on x, another frequency and phase on y
    ({"offset": 0.5, "amplitude": 0.5, "frequency": 4.0}, {"amplitude": 0.3, "frequency": 2.5, "phase": 1.0}, {}),
    # two sinusoids on x, coarse sampling and a faster observer
    (
        {"amplitude": [0.2, 0.15], "frequency": [3.0, 9.0]},
        {"amplitude": 0.4, "frequency": 5.0},
        {"w_o": 10.0, "T": 0.01},
    ),
    # GPI observer, faster controller
    (
        {"amplitude": 0.4, "frequency": 6.0},
        {"offset": -0.3, "amplitude": 0.3, "frequency": 2.0},
        {"observer": {"kind": "gpi", "degree": 1}, "gamma_c": 3.0},
    ),
    # resonant at the y frequency: x gets the ordinary rejection
    (
        {"amplitude": 0.5, "frequency": 3.0},
        {"amplitude": 0.5, "frequency": 4.0},
        {"observer": {"kind": "resonant", "frequency": 4.0}},
    ),
]


@pytest.mark.parametrize("dx, dy, kw", CASES)
def test_predicted_steady_state_matches_simulation(dx, dy, kw):
    s = no_slip(dx, dy, **kw)
    pred = predict_scenario(s)
    r = simulate(s, "fbadrc")
    t = r.series["t"]
    sel = t >= s.metrics.after
    for ax, p in (("x", pred.x), ("y", pred.y)):
        _, ph = fit_sinusoids(t[sel], r.series[f"error_{ax}"][sel], p.frequencies)
        for a_pred, a_sim in zip(p.amplitudes, np.abs(ph)):
            if a_pred > 1e-3:
                assert a_sim == pytest.approx(a_pred, rel=0.10), (ax, a_pred, a_sim)
            else:  # a rejected component stays rejected
                assert a_sim < 2e-3
    m = r.metrics
    assert m["rmse_after"] == pytest.approx(pred.rmse, rel=0.10)
    assert m["max_error_after"] == pytest.approx(pred.max_error, rel=0.10)
    for ax in ("x", "y"):
        want = getattr(pred, f"tau_rmse_{ax}")
        if want > 0.05:
            assert m[f"tau_rmse_after_{ax}"] == pytest.approx(want, rel=0.10)


@settings(max_examples=6, deadline=None, derandomize=True)
@given(
    a=st.floats(0.05, 0.4),
    w=st.floats(0.8, 12.0),
    ph=st.floats(-3.0, 3.0),
    off=st.floats(-0.4, 0.4),
    w_o=st.sampled_from([5.0, 10.0, 20.0]),
    kind=st.sampled_from(["leso", "gpi"]),
)
def test_prediction_matches_simulation_on_random_winds(a, w, ph, off, w_o, kind):
    from wmr_adrc.analysis.frequency import model_caveats

    s = no_slip(
        {"offset": off, "amplitude": a, "frequency": w, "phase": ph},
        {"amplitude": a / 2, "frequency": w / 2},
        observer={"kind": kind},
        w_o=w_o,
        after=5.0,
    )
    assume(not model_caveats(s))  # inside the model's assumptions
    pred = predict_scenario(s)
    m = simulate(s, "fbadrc", record=False).metrics
    assert m["rmse_after"] == pytest.approx(pred.rmse, rel=0.10)
