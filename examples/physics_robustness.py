"""The physics-robustness study of issue 10 (item 4), as a script: a grid on the MuJoCo plant.

Grid: wheel-floor friction x wind drag k [N s/m] x the three controllers, on a circle
(R 1.5 m, 0.5 m/s) and on ``paper-hermite`` started on its reference, with the wind of
(60) (1.5 + 2.5 sin 4t m/s on both axes) acting as a force F = k (Delta - v_body) on the
chassis (``physics.disturbance = "force"``), no slip model (slip comes from contact).
Three settings per cell: the paper's (no actuator limits), ``wheel_acc`` (the
wheel-acceleration limit ``max_wheel_accel = mu g / r``: it bounds the tangential
acceleration only) and ``max_accel`` (the friction circle ``[actuator] max_accel = mu g``
on v' and v w together, see ``controllers.laws.actuator_stage``). FSMC uses a boundary
layer of 0.3 (sign() is not realisable on motors).

Prints one row per (reference, friction, drag, settings): rmse_after [m] of each
controller, or ``div`` when the run diverged; then per (settings, friction) how often
FBADRC's rmse_after <= FBTC's, and in how many cells FBADRC lost the path (diverged or
rmse_after > LOST = 0.5 m) where FBTC held it.

Run: ``python examples/physics_robustness.py [--full] [--duration S]``. The default grid is
reduced (friction 0.1, 1; drag 0, 1); ``--full`` runs friction 0.05, 0.1, 0.2, 0.5, 1 x
drag 0, 0.5, 1, 2 (160 runs per setting).
"""

from __future__ import annotations

import argparse
import itertools

from wmr_adrc.physics import simulate_physics
from wmr_adrc.scenario import load_scenario, scenario_from_dict
from wmr_adrc.settings.physics import Physics

CONTROLLERS = ("fbtc", "fsmc", "fbadrc")
WIND_60 = {"offset": 1.5, "amplitude": 2.5, "frequency": 4.0}
NO_SLIP = {"mu_t": 0.0, "mu_s": 0.0, "mu_w": 0.0}
#: R 1.5 m at 0.5 m/s, counter-clockwise from the origin heading +x
CIRCLE = {"kind": "circle", "center": [0.0, 1.5], "radius": 1.5, "speed": 0.5, "start_angle_deg": -90.0}
LOST = 0.5  # rmse_after [m] beyond which a run has lost the path


def scenarios(duration: float, actuator: dict):
    base = {"slip": NO_SLIP, "disturbance": {"x": WIND_60, "y": WIND_60}, "actuator": actuator}
    d = {
        "name": "circle",
        "duration": duration,
        "dt": 0.001,
        "sample_time": 0.001,
        "reference": CIRCLE,
        "gains": {"smc_boundary": 0.3},
        "metrics": {"after": min(2.0, duration / 2)},
        **base,
    }
    yield "circle", scenario_from_dict(d)
    h = load_scenario("paper-hermite").to_dict()
    h.update(initial={}, duration=duration, **base)
    h["reference"]["duration"] = 10.0  # the paper's path, cut at the study's duration
    h["gains"]["smc_boundary"] = 0.3
    h["metrics"]["after"] = min(2.0, duration / 2)
    yield "paper-hermite", scenario_from_dict(h)


def main(argv=None) -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--full", action="store_true")
    ap.add_argument("--duration", type=float, default=10.0)
    a = ap.parse_args(argv)
    frictions = (0.05, 0.1, 0.2, 0.5, 1.0) if a.full else (0.1, 1.0)
    drags = (0.0, 0.5, 1.0, 2.0) if a.full else (0.0, 1.0)
    print(f"{'reference':14s} {'mu':>5s} {'k':>4s} {'settings':9s} " + " ".join(f"{c:>8s}" for c in CONTROLLERS))
    tally: dict = {}
    for mu, k in itertools.product(frictions, drags):
        phys = Physics(friction=mu, disturbance="force", drag=k)
        settings = (
            ("paper", {}),
            ("wheel_acc", {"max_wheel_accel": mu * 9.81 / 0.1}),
            ("max_accel", {"max_accel": mu * 9.81}),
        )
        for label, act in settings:
            for name, s in scenarios(a.duration, act):
                rm = {}
                for c in CONTROLLERS:
                    m = simulate_physics(s, c, phys).metrics
                    rm[c] = m["rmse_after"] if m["status"] == "ok" else None
                f, b = rm["fbtc"], rm["fbadrc"]
                t = tally.setdefault((label, mu), [0, 0, 0])
                t[0] += 1
                t[1] += f is not None and b is not None and b <= f
                t[2] += (f is not None and f <= LOST) and (b is None or b > LOST)
                row = " ".join(f"{'div' if rm[c] is None else format(rm[c], '.4f'):>8s}" for c in CONTROLLERS)
                print(f"{name:14s} {mu:5.2f} {k:4.1f} {label:9s} {row}")
    print(f"\n{'settings':9s} {'mu':>5s} {'cells':>5s} {'FBADRC<=FBTC':>12s} {'FBADRC lost, FBTC held':>22s}")
    for (label, mu), (n, wins, lost) in tally.items():
        print(f"{label:9s} {mu:5.2f} {n:5d} {wins:12d} {lost:22d}")
    n, wins, lost = (sum(t[i] for t in tally.values()) for i in range(3))
    print(f"{'all':9s} {'':5s} {n:5d} {wins:12d} {lost:22d}")


if __name__ == "__main__":
    main()
