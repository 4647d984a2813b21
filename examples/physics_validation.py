"""The validation table of issue 10: the MuJoCo plant against the kinematic ``simulate()``.

Friction 1; no disturbance, then the moving floor 0.3 + 0.2 sin 2t [m/s] on both axes
(``physics.disturbance = "floor"``, the exact physical form of Delta in (24)) with the
same Delta in ``simulate()``. References: the circle (R 1.5 m, 0.5 m/s, 8 s) and
``paper-hermite`` started on its reference (10 s); no slip model; FSMC with a boundary
layer of 0.3. Prints per run: the largest position and heading gaps between the two plants, both
rmse_after, their ratio, the physics run's rms and peak slip ratio, its peak commanded
|w| [rad/s] and its loop wall time.

Run: ``python examples/physics_validation.py``.
"""

from __future__ import annotations

import numpy as np
from physics_robustness import CIRCLE, NO_SLIP

from wmr_adrc.physics import simulate_physics
from wmr_adrc.scenario import load_scenario, scenario_from_dict
from wmr_adrc.simulation.simulator import simulate

CALM = {"x": {"offset": 0.0}, "y": {"offset": 0.0}}
AXIS = {"offset": 0.3, "amplitude": 0.2, "frequency": 2.0}
FLOOR = {"x": AXIS, "y": AXIS}


def scenario(name: str, disturbance: dict):
    if name == "circle":
        d = {
            "name": "circle",
            "duration": 8.0,
            "dt": 0.001,
            "sample_time": 0.001,
            "slip": NO_SLIP,
            "disturbance": disturbance,
            "reference": CIRCLE,
            "gains": {"smc_boundary": 0.3},
        }
        return scenario_from_dict(d)
    d = load_scenario("paper-hermite").to_dict()
    d.update(initial={}, slip=NO_SLIP, disturbance=disturbance)
    d["gains"]["smc_boundary"] = 0.3
    return scenario_from_dict(d)


def main() -> None:
    print(
        f"{'reference':14s} {'Delta':6s} {'ctrl':7s} {'max gap':>9s} {'dth deg':>7s} {'rmse_a mj':>10s} "
        f"{'rmse_a kin':>10s} {'ratio':>7s} {'slip rms':>8s} {'slip max':>8s} {'max|w|':>7s} {'wall_s':>7s}"
    )
    for name in ("circle", "paper-hermite"):
        for label, dist in (("none", CALM), ("floor", FLOOR)):
            s = scenario(name, dist)
            for c in ("fbtc", "fsmc", "fbadrc"):
                p, k = simulate_physics(s, c), simulate(s, c)
                gap = np.hypot(p.series["x"] - k.series["x"], p.series["y"] - k.series["y"]).max()
                dth = np.degrees(np.abs(p.series["theta"] - k.series["theta"]).max())
                pm, km = p.metrics, k.metrics
                ratio = f"{pm['rmse_after'] / km['rmse_after']:7.3f}" if km["rmse_after"] > 1e-4 else f"{'-':>7s}"
                print(
                    f"{name:14s} {label:6s} {c:7s} {gap:9.4f} {dth:7.2f} {pm['rmse_after']:10.5f} "
                    f"{km['rmse_after']:10.5f} {ratio} {pm['slip_ratio_rms']:8.4f} {pm['slip_ratio_max']:8.4f} "
                    f"{np.abs(p.series['w']).max():7.2f} {pm['wall_s']:7.3f}"
                )


if __name__ == "__main__":
    main()
