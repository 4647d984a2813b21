"""The measurement path (noise, delay, rate), half-gain observer, Euler's stability bound."""

import math

import numpy as np
import pytest

from _scenarios import paper
from wmr_adrc.errors import ConfigError
from wmr_adrc.observers.eso import continuous_gains, design_eso, half_gain_poles
from wmr_adrc.simulation import simulate
from wmr_adrc.simulation.setup import sensor_noise


def _noisy(seed, **extra):
    return paper(duration=4.0, dt=0.002, sample_time=0.002,
                 sensor={"noise_xy": 0.01, "noise_theta_deg": 1.0, "seed": seed, **extra})  # fmt: skip


def test_noisy_run_is_reproducible_from_its_seed():
    a = simulate(_noisy(7), "fbadrc", record=False).metrics
    b = simulate(_noisy(7), "fbadrc", record=False).metrics
    c = simulate(_noisy(8), "fbadrc", record=False).metrics
    assert a == b
    assert a["rmse"] != c["rmse"]


def test_noise_statistics_and_truth_in_the_metrics():
    s = _noisy(3)
    r = simulate(s, "fbadrc")
    se = r.series
    dx, dy, dth = se["x_meas"] - se["x"], se["y_meas"] - se["y"], se["theta_meas"] - se["theta"]
    n = len(dx)
    # n independent N(0, sd^2) draws: the sample std has standard error sd / sqrt(2 (n - 1)) and
    # the sample mean sd / sqrt(n); 5 standard errors (a false alarm once in ~2e6 seeds)
    for d, sd in ((dx, 0.01), (dy, 0.01), (dth, math.radians(1.0))):
        assert abs(np.std(d, ddof=1) / sd - 1) < 5 / math.sqrt(2 * (n - 1))
        assert abs(np.mean(d)) < 5 * sd / math.sqrt(n)
    # the noise is exactly the seeded draw, and the metrics use the true pose
    z = sensor_noise(s)
    np.testing.assert_allclose(dx, z[:n, 0], atol=1e-12)
    e = np.hypot(se["x_ref"] - se["x"], se["y_ref"] - se["y"])
    assert r.metrics["final_error"] == pytest.approx(e[-1], rel=1e-12)


@pytest.mark.parametrize("delay, period", [(0, 0.004), (3, 0.002), (2, 0.006), (5, 0.01)])
def test_delay_and_rate_hold_the_right_sample(delay, period):
    s = paper(duration=3.0, dt=0.002, sample_time=0.002, sensor={"delay_samples": delay, "measurement_period": period})
    se = simulate(s, "fbadrc").series
    m = round(period / 0.002)
    k = np.arange(len(se["t"]))
    j = np.maximum(k - delay, 0)
    j = j - j % m
    for c in ("x", "y", "theta"):
        np.testing.assert_array_equal(se[c + "_meas"], se[c][j])


def test_default_sensor_measures_the_true_pose():
    se = simulate(paper(duration=3.0), "fbadrc").series
    for c in ("x", "y", "theta"):
        np.testing.assert_array_equal(se[c + "_meas"], se[c])


@pytest.mark.parametrize(
    "section, msg",
    [
        ({"noise_xy": -0.1}, "sensor.noise_xy: must be >= 0"),
        ({"delay_samples": 1.5}, "sensor.delay_samples: must be a whole number"),
        ({"delay_samples": -1}, "sensor.delay_samples: must be >= 0"),
        ({"measurement_period": 0.0015}, "sensor.measurement_period: must be a whole multiple"),
        ({"seed": True}, "sensor.seed: must be a whole number"),
        ({"bias": 1.0}, "sensor.bias: unknown key"),
    ],
)
def test_sensor_config_errors_name_the_key(section, msg):
    with pytest.raises(ConfigError, match=msg):
        paper(sensor=section)


# ------------------------------------------------------------------ half-gain observer
def test_half_gain_poles_are_the_roots_of_the_halved_characteristic_polynomial():
    w = 6.0
    p = half_gain_poles(w, 3)
    np.testing.assert_allclose(p.real, -w / 2, atol=1e-12)
    L = continuous_gains(w, 3) / 2
    np.testing.assert_allclose(np.real(np.poly(p)), [1.0, *L], rtol=1e-12)  # same roots


@pytest.mark.parametrize("form", ["current", "predictive"])
def test_half_gain_discrete_eigenvalues_and_continuous_limit(form):
    w, T = 6.0, 0.001
    o = design_eso(w, T, form, half_gain=True)
    # same characteristic polynomial as the mapped poles exp(s_k T)
    want = np.real(np.poly(np.exp(half_gain_poles(w) * T)))
    np.testing.assert_allclose(np.poly(o.Phi), want, rtol=0, atol=1e-9)
    # as T -> 0 the sampled gain tends to the continuous half gain L / 2
    o = design_eso(w, 1e-5, form, half_gain=True)
    np.testing.assert_allclose(o.gain / 1e-5, continuous_gains(w) / 2, rtol=2e-3)


def _noise_response(o, z):
    """Frequency response y -> estimates of the recursion zhat = P z + q y, z+ = Phi z + g_y y (nu = 0)."""
    return o.P @ np.linalg.solve(z * np.eye(o.order) - o.Phi, o.g_y) + o.q


def _white_noise_std(o, n=20000):
    y = np.random.default_rng(0).standard_normal(n)
    z, out = np.zeros(o.order), np.empty((n, o.order))
    for k in range(n):
        out[k] = o.P @ z + o.q * y[k]
        z = o.Phi @ z + o.g_y * y[k]
    return out[2000:].std(axis=0)


@pytest.mark.parametrize("form", ["current", "predictive", "euler"])
def test_half_gain_halves_the_high_frequency_noise_gain(form):
    full, half = design_eso(6.0, 0.001, form), design_eso(6.0, 0.001, form, half_gain=True)
    ratio = np.abs(_noise_response(half, -1.0)) / np.abs(_noise_response(full, -1.0))  # at Nyquist
    np.testing.assert_allclose(ratio, 0.5, atol=0.01)  # -6 dB on position, velocity and tau
    # white measurement noise: every estimate is quieter (the mid band keeps part of it)
    assert np.all(_white_noise_std(half) < 0.85 * _white_noise_std(full))


def test_half_gain_is_selected_by_the_scenario():
    s = paper(observer={"form": "current", "half_gain": True})
    from wmr_adrc.simulation.setup import observers

    np.testing.assert_allclose(observers(s).P[0], design_eso(6.0, 0.001, "current", half_gain=True).P)
    with pytest.raises(ConfigError, match="observer.half_gain: must be true or false"):
        paper(observer={"half_gain": "yes"})


# ------------------------------------------------------------------ Euler's bound
@pytest.mark.parametrize("wT", [2.0, 2.5, 40.0])
def test_euler_is_refused_at_and_beyond_its_stability_bound(wT):
    with pytest.raises(ConfigError, match="euler"):
        design_eso(wT / 0.01, 0.01, "euler")
    with pytest.raises(ConfigError, match="observer.form"):
        paper(dt=0.01, sample_time=0.01, observer={"form": "euler"},
              gains={"observer_bandwidth": wT / 0.01})  # fmt: skip


@pytest.mark.parametrize("wT", [0.1, 1.0, 1.9])
def test_euler_below_the_bound_has_eigenvalues_one_minus_wT(wT):
    o = design_eso(wT / 0.01, 0.01, "euler")
    ev = o.eigenvalues()
    np.testing.assert_allclose(ev, 1 - wT, atol=1e-4)  # a triple eigenvalue: computed to ~eps^(1/3)
    assert np.max(np.abs(ev)) < 1


def test_example_scenario_file_round_trips_through_toml(tmp_path):
    import tomllib
    from pathlib import Path

    from wmr_adrc.scenario import load_scenario, scenario_from_dict, scenario_to_toml

    s = load_scenario(Path(__file__).parents[1] / "examples" / "catchup_limited.toml")
    assert s.actuator.max_wheel_speed == 8.0 and s.sensor.delay_samples == 1 and s.observer.half_gain
    again = scenario_from_dict(tomllib.loads(scenario_to_toml(s)), s.base_dir)
    assert again == s
    r = simulate(s, "fbadrc", record=False).metrics
    assert r["status"] == "ok" and 0.0 < r["saturation_fraction"] < 1.0 and r["max_error_after"] < 0.05
