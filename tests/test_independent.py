"""The sampled simulator against an independent continuous-time implementation.

``benchmarks/bench_simulator.py`` writes the FBADRC closed loop (plant (24)+(13), ESO
(37)-(41), law (45)-(47)) again from the paper, in plain numpy, and integrates it with
scipy's adaptive RK45. On scenarios that are not the paper's, the compiled, sampled
simulator at 1 kHz must agree with it within a few percent.
"""

import importlib.util
from pathlib import Path

import numpy as np
import pytest
from scipy.integrate import solve_ivp

from wmr_adrc.scenario import scenario_from_dict
from wmr_adrc.simulation import simulate

_spec = importlib.util.spec_from_file_location(
    "bench_simulator", Path(__file__).resolve().parents[1] / "benchmarks" / "bench_simulator.py"
)
bench = importlib.util.module_from_spec(_spec)
_spec.loader.exec_module(bench)

BASE = {
    "duration": 8.0,
    "controllers": ["fbadrc"],
    "metrics": {"after": 3.0},
}

CASES = {
    "polynomial, light slip, two-tone wind": {
        "reference": {"kind": "polynomial", "x": [0.0, 0.4, 0.01], "y": [0.5, 0.1, 0.02, -0.001]},
        "initial": {"x": 0.3, "y": 0.2, "theta_deg": 10.0},
        "slip": {"mu_t": 0.2, "mu_s": 0.1, "mu_w": 0.3},
        "disturbance": {
            "x": {"offset": 0.3, "amplitude": [0.6, 0.2], "frequency": [1.5, 5.0]},
            "y": {"offset": -0.2, "amplitude": 0.4, "frequency": 2.5, "phase": 1.0},
        },
        "gains": {"controller_bandwidth": 3.0, "observer_bandwidth": 15.0},
    },
    "hermite, no slip, slow wind": {
        "reference": {
            "kind": "hermite",
            "start_deg": [0.0, 0.0, 0.0],
            "goal_deg": [3.0, 2.0, 60.0],
            "start_speed": 0.5,
            "goal_speed": 0.5,
        },
        "initial": {"x": -0.2, "y": 0.3, "theta_deg": -20.0},
        "disturbance": {"x": {"offset": 0.5, "amplitude": 0.8, "frequency": 1.0}, "y": {"amplitude": 0.5}},
        "gains": {"controller_bandwidth": 1.5, "observer_bandwidth": 8.0},
    },
}


@pytest.mark.parametrize("case", list(CASES))
def test_sampled_simulator_matches_continuous_reimplementation(case):
    s = scenario_from_dict(dict(BASE, name=case.split(",")[0], **CASES[case]))
    ours = simulate(s, "fbadrc", record=False).metrics["rmse_after"]
    rhs, x0, ref = bench.continuous_closed_loop(s)
    t = np.arange(s.n_samples) * s.sample_time
    sol = solve_ivp(rhs, (0.0, s.duration), x0, t_eval=t, method="RK45", rtol=1e-8, atol=1e-10)
    assert sol.success
    theirs = bench.rmse_after(sol.t, sol.y[0], sol.y[1], ref, s.metrics.after)
    assert ours == pytest.approx(theirs, rel=0.03), (ours, theirs)
