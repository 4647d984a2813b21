"""Numbers quoted in docs/realtime.md: anti-windup, start from rest, half gain, paper limits.

Run: ``python benchmarks/realtime_report.py [--only gate]``.
"""

from __future__ import annotations

import sys
from pathlib import Path

import numpy as np

from wmr_adrc.observers.eso import design_eso
from wmr_adrc.scenario import load_scenario, scenario_from_dict
from wmr_adrc.simulation import simulate

CATCHUP = {
    "name": "catchup",
    "duration": 12.0,
    "dt": 0.01,
    "sample_time": 0.01,
    "controllers": ["fbadrc"],
    "initial": {"x": -1.0, "y": 0.3, "theta_deg": 0.0, "v": 0.5},
    "reference": {"kind": "polynomial", "x": [0.0, 0.5], "y": [0.0]},
    "disturbance": {"x": {"offset": 0.1}, "y": {"offset": -0.1}},
    "gains": {"observer_bandwidth": 10.0},
    "metrics": {"after": 6.0},
}
REST = {
    "name": "rest",
    "duration": 10.0,
    "dt": 0.01,
    "sample_time": 0.01,
    "metrics": {"after": 2.0},
    "reference": {"kind": "polynomial", "x": [0.0, 0.0, 6e-2, -4e-3], "y": [0.0, 0.0, 3e-2, -2e-3]},
}


def _row(label, m, extra=""):
    return (
        f"| {label} | {m['saturation_fraction']:.3f} | {m['rmse']:.4f} | {m['max_error_after']:.2e} | "
        f"{m['final_error']:.2e} |{extra}"
    )


def _rmse_after(s, log) -> tuple[float, float]:
    """rmse and max of the true tracking error for t >= metrics.after, from a loop's log."""
    p = s.reference.derivatives(log["t"], 0)[0]
    e = np.hypot(log["x"] - p[0], log["y"] - p[1])[log["t"] >= s.metrics.after]
    return float(np.sqrt(np.mean(e**2))), float(np.max(e))


def gate_report() -> None:
    """What the innovation gate costs on honest noisy measurements, and what it buys against one outlier."""
    sys.path.insert(0, str(Path(__file__).resolve().parents[1] / "examples"))
    from realtime_loop import realtime_loop

    base = load_scenario("paper-hermite").to_dict()
    print("## innovation gate, FBADRC through RealtimeController (examples/realtime_loop.py), honest noisy sensor")
    print("| scenario | sensor noise_xy [m] | gate [m] | gated samples | rmse_after [m] | max error after [m] |")
    print("|---|---|---|---|---|---|")
    for name, d in (("catchup (light wind, T = 10 ms)", CATCHUP), ("paper-hermite (wind to 4 m/s, T = 1 ms)", base)):
        for sigma in (0.01, 0.05):
            s = scenario_from_dict({**d, "sensor": {"noise_xy": sigma, "seed": 1}})
            for gate in (None, 3 * sigma, 4 * sigma, 6 * sigma):
                log = realtime_loop(s, "fbadrc", gate=gate)
                rm, mx = _rmse_after(s, log)
                g = "off" if gate is None else f"{gate:g} ({gate / sigma:g} sigma)"
                print(
                    f"| {name} | {sigma:g} | {g} | {int(log['gated'].sum())} of {log['t'].size} | {rm:.5f} | {mx:.4f} |"
                )
    s = scenario_from_dict(base)
    clean = realtime_loop(s, "fbadrc")
    print("\none 5 km position sample at t = 5 s (noise-free sensor otherwise): largest deviation from the clean run")
    for gate in (None, 0.5):
        log = realtime_loop(s, "fbadrc", outliers={5000: (5000.0, 0.0)}, gate=gate)
        dev = max(float(np.max(np.abs(log[c] - clean[c]))) for c in ("x", "y"))
        late = log["t"] >= 6.0
        dev1 = max(float(np.max(np.abs(log[c][late] - clean[c][late]))) for c in ("x", "y"))
        print(f"gate {'off' if gate is None else gate}: {dev:.3g} m (after t = 6 s: {dev1:.3g} m)")


def main() -> None:
    if sys.argv[1:] == ["--only", "gate"]:
        gate_report()
        return
    print("## anti-windup (catch-up at max_wheel_speed = 8 rad/s, max_wheel_accel = 20 rad/s^2), FBADRC")
    print("| ESO fed | saturation_fraction | rmse [m] | max_error_after (t >= 6 s) [m] | final_error [m] |")
    print("|---|---|---|---|---|")
    for label, act in (
        ("unlimited (no limits)", None),
        ("applied command (anti_windup = true)", True),
        ("requested command (anti_windup = false)", False),
    ):
        d = dict(CATCHUP)
        if act is not None:
            d["actuator"] = {"max_wheel_speed": 8.0, "max_wheel_accel": 20.0, "anti_windup": act}
        print(_row(label, simulate(scenario_from_dict(d), "fbadrc", record=False).metrics))

    print("\n## reference starting at rest (v_d(0) = 0), max |w| [rad/s] / rmse [m]")
    print("| controller | floor | damped | floor + limits | damped + limits |")
    print("|---|---|---|---|---|")
    for c in ("fbtc", "fsmc", "fbadrc"):
        cells = []
        for act in ({}, {"max_wheel_speed": 10.0, "max_wheel_accel": 20.0}):
            for sing in ("floor", "damped"):
                r = simulate(scenario_from_dict({**REST, "gains": {"singularity": sing}, "actuator": act}), c)
                finite = all(np.all(np.isfinite(v)) for v in r.series.values())
                cell = f"{np.max(np.abs(r.series['w'])):.3g} / {r.metrics['rmse']:.2g}"
                cells.append(cell if finite else cell + " NaN")
        print(f"| {c} | " + " | ".join(cells) + " |")

    print("\n## half-gain observer (w_o = 6 rad/s, T = 1 ms): |estimate / noise| at Nyquist, half / full")
    for form in ("current", "predictive", "euler"):
        full, half = design_eso(6.0, 0.001, form), design_eso(6.0, 0.001, form, half_gain=True)

        def h(o):
            return np.abs(o.P @ np.linalg.solve(-np.eye(3) - o.Phi, o.g_y) + o.q)

        print(f"{form:>10}: position, velocity, tau: {np.round(h(half) / h(full), 3)}")

    print("\n## paper scenario (wind up to 4 m/s) under wheel-speed limits, FBADRC")
    base = load_scenario("paper")
    m = simulate(base, "fbadrc", record=False).metrics
    print(f"unlimited: peak_wheel_speed {m['peak_wheel_speed']:.0f} rad/s, rmse {m['rmse']:.3f} m")
    for W in (60.0, 30.0):
        for aw in (True, False):
            d = base.to_dict()
            d["actuator"] = {"max_wheel_speed": W, "anti_windup": aw}
            m = simulate(scenario_from_dict(d), "fbadrc", record=False).metrics
            print(
                f"max_wheel_speed {W:g}, anti_windup {aw}: saturation_fraction {m['saturation_fraction']:.2f}, "
                f"rmse {m['rmse']:.3f} m"
            )
    print()
    gate_report()


if __name__ == "__main__":
    main()
