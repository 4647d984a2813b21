"""Slip detection and holding the ESO on the MuJoCo plant: the friction-0.1, k = 1 cell of the robustness study.

The cell where FBADRC lost the path (``examples/physics_robustness.py``): friction 0.1, the
wind (60) as a force with drag k = 1 N s/m, on the circle and on paper-hermite started on
its reference, with the traction limit ``[actuator] max_accel = mu g``. Rows add, in turn:
slip detection (``[actuator] slip_threshold``, m/s), ``[observer] hold_on_slip`` (the ESO
keeps its disturbance estimate while the robot slides), and ``[sensor] encoders`` (FBTC
and FSMC take their nominal speed from the wheel hinges' odometry). Prints rmse_after [m]
per controller and the percentage of samples flagged slipping.

Run: ``python examples/physics_slip_hold.py`` (30 MuJoCo runs of 10 s; a few minutes).
"""

from __future__ import annotations

from physics_robustness import CONTROLLERS, scenarios

from wmr_adrc.physics import simulate_physics
from wmr_adrc.settings.physics import Physics

MU, DRAG = 0.1, 1.0
ROWS = (
    ("max_accel", None, False, False),
    ("+detect 0.05", 0.05, False, False),
    ("+hold 0.05", 0.05, True, False),
    ("+hold 0.1", 0.1, True, False),
    ("+hold 0.05 +enc", 0.05, True, True),
)


def main() -> None:
    phys = Physics(friction=MU, disturbance="force", drag=DRAG)
    print(f"{'settings':16s} {'reference':14s} " + " ".join(f"{c:>15s}" for c in CONTROLLERS))
    for label, threshold, hold, enc in ROWS:
        act = {"max_accel": MU * 9.81} | ({} if threshold is None else {"slip_threshold": threshold})
        for name, s in scenarios(10.0, act):
            s = s.replace(
                observer=s.to_dict().get("observer", {}) | {"hold_on_slip": hold},
                sensor=s.to_dict().get("sensor", {}) | {"encoders": enc},
            )
            cells = []
            for c in CONTROLLERS:
                r = simulate_physics(s, c, phys)
                m = r.metrics
                rm = "div" if m["status"] != "ok" else format(m["rmse_after"], ".4f")
                cells.append(f"{rm:>7s} ({100 * r.series['slipping'].mean():4.1f}%)")
            print(f"{label:16s} {name:14s} " + " ".join(f"{x:>15s}" for x in cells), flush=True)


if __name__ == "__main__":
    main()
