"""The compiled closed loop, sample by sample, against a plain-numpy re-implementation.

``_reference_loop.py`` writes the loop again from the paper (ESO in closed form, the
three laws, regularised B_r^-1, RK4 of (24)-(25)+(13), the metrics) without calling the
library's laws, observer, decoupling, plant or metrics. The two must agree to rounding
(tolerances below, about 1e-9 of the signals) on every recorded signal and metric.

Why this pins the laws: a gain moved by a few percent moves the trajectory by far more
than these tolerances; ``test_fsmc_gain_changes_move_the_run_far_beyond_the_tolerance``
measures it for the FSMC's k and beta with this same reference loop.
"""

from __future__ import annotations

from dataclasses import replace

import numpy as np
import pytest

from _reference_loop import World, poly, reference_loop
from wmr_adrc.scenario import scenario_from_dict
from wmr_adrc.simulation import simulate

T, DT, DURATION, AFTER = 0.01, 0.005, 2.0, 0.75
R, B = 0.1, 0.15
SLIP = {"mu_t": 0.1, "mu_s": 0.05, "mu_w": 0.2}
DIST = {
    "x": {"offset": 0.2, "slope": 0.05, "amplitude": 0.3, "frequency": 3.0, "phase": 0.5},
    "y": {"offset": -0.1, "amplitude": 0.2, "frequency": 5.0},
}
MOVING = {"x": [0.0, 0.4, 0.01], "y": [0.5, 0.1, 0.02, -0.001]}  # ascending powers of t
FROM_REST = {"x": [0.0, 0.0, 0.06, -0.004], "y": [0.0, 0.0, 0.03, -0.002]}  # v(0) = 0
GAINS = {"controller_bandwidth": 2.5, "damping": 0.9, "observer_bandwidth": 12.0, "smc_beta": 3.0, "smc_k": 0.8,
         "v_min": 0.05}  # fmt: skip


def _scenario(ref, initial, **gains):
    d = {
        "name": "pinned", "duration": DURATION, "dt": DT, "sample_time": T,
        "robot": {"wheel_radius": R, "half_track": B},
        "reference": {"kind": "polynomial", **ref}, "initial": initial, "slip": SLIP, "disturbance": DIST,
        "gains": {**GAINS, **gains}, "observer": {"form": "current"}, "metrics": {"after": AFTER},
    }  # fmt: skip
    return scenario_from_dict(d)


# ------------------------------------------------------------------ the comparisons
OFF = {"x": 0.1, "y": 0.4, "theta_deg": 15.0}
CASES = [
    ("fbtc", MOVING, OFF, {}),
    ("fsmc", MOVING, OFF, {}),  # sign(sigma), as (59)
    ("fsmc", MOVING, OFF, {"smc_boundary": 0.05}),  # boundary layer
    ("fbadrc", MOVING, OFF, {}),
    ("fbadrc", FROM_REST, {"x": 0.05, "y": -0.05}, {"singularity": "floor"}),  # B_r^-1 floored at v ~ 0
    ("fbadrc", FROM_REST, {"x": 0.05, "y": -0.05}, {"singularity": "damped"}),
    ("fsmc", FROM_REST, {"x": 0.05, "y": -0.05}, {"singularity": "damped", "smc_boundary": 0.02}),
]
# tolerances: positions and speeds agree to ~1e-12 in practice; 1e-9 leaves room for
# libm and summation-order differences, and is 1e5-1e6 times below what a gain moved by a
# few percent changes (measured in the last test)
ATOL = {"x": 1e-9, "y": 1e-9, "theta": 1e-9, "v": 1e-9, "u1": 1e-7, "u2": 1e-7, "nu1": 1e-7, "nu2": 1e-7,
        "zx_pos": 1e-9, "zx_vel": 1e-8, "tau_hat_x": 1e-6, "zy_pos": 1e-9, "zy_vel": 1e-8, "tau_hat_y": 1e-6,
        "tau_x": 1e-6, "tau_y": 1e-6, "omega_r": 1e-6, "omega_l": 1e-6, "error": 1e-9}  # fmt: skip


def _world(ref, gains=None):
    g = {**GAINS, **(gains or {})}
    return World(ref=ref, T=T, dt=DT, duration=DURATION, after=AFTER, r=R, b=B,
                 slip=(SLIP["mu_t"], SLIP["mu_s"], SLIP["mu_w"]), dist=DIST, gamma_c=g["controller_bandwidth"],
                 damping=g["damping"], w_o=g["observer_bandwidth"], beta=g["smc_beta"], k=g["smc_k"],
                 boundary=g.get("smc_boundary", 0.0), v_min=g["v_min"],
                 singularity=g.get("singularity", "floor"))  # fmt: skip


@pytest.mark.parametrize("controller, ref, initial, gains", CASES)
def test_closed_loop_equals_the_numpy_reimplementation(controller, ref, initial, gains):
    r = simulate(_scenario(ref, initial, **gains), controller)
    want, wm = reference_loop(_world(ref, gains), initial, controller)
    se = r.series
    assert r.metrics["status"] == "ok" and len(se["t"]) == len(want["t"])
    np.testing.assert_allclose(se["t"], want["t"], rtol=0, atol=1e-12)
    for c, tol in ATOL.items():
        np.testing.assert_allclose(se[c], want[c], rtol=0, atol=tol, err_msg=c)
    np.testing.assert_allclose(se["w"], want["u2"], rtol=0, atol=1e-7)
    np.testing.assert_allclose(se["x_ref"], poly(ref["x"], want["t"]), rtol=0, atol=1e-12)
    for key, val in wm.items():
        assert r.metrics[key] == pytest.approx(val, rel=1e-7, abs=1e-10), key


@pytest.mark.parametrize("controller", ["fsmc", "fbtc", "fbadrc"])
def test_streaming_metrics_without_a_record_equal_the_recorded_run(controller):
    s = _scenario(MOVING, OFF)
    want = reference_loop(_world(MOVING), OFF, controller)[1]
    got = simulate(s, controller, record=False).metrics
    for key, val in want.items():
        assert got[key] == pytest.approx(val, rel=1e-7, abs=1e-10), key


@pytest.mark.parametrize("change", [{"k": 0.9 * GAINS["smc_k"]}, {"beta": 0.95 * GAINS["smc_beta"]},
                                    {"k": 1.03 * GAINS["smc_k"]}, {"beta": 1.03 * GAINS["smc_beta"]}])  # fmt: skip
def test_fsmc_gain_changes_move_the_run_far_beyond_the_tolerance(change):
    """k or beta moved by a few percent changes the FSMC trajectory by > 1e3 x the tolerance above."""
    base, _ = reference_loop(_world(MOVING), OFF, "fsmc")
    moved, _ = reference_loop(replace(_world(MOVING), **change), OFF, "fsmc")
    assert np.max(np.abs(moved["x"] - base["x"]) + np.abs(moved["y"] - base["y"])) > 1e3 * ATOL["x"]
    assert np.max(np.abs(moved["u2"] - base["u2"])) > 1e3 * ATOL["u2"]
