"""Scenarios of the physics-plant tests: a circle and paper-hermite started on its reference."""

from __future__ import annotations

from wmr_adrc.scenario import load_scenario, scenario_from_dict

CALM = {"x": {"offset": 0.0}, "y": {"offset": 0.0}}
NO_SLIP = {"mu_t": 0.0, "mu_s": 0.0, "mu_w": 0.0}


def circle(duration=8.0, radius=1.5, speed=0.5, disturbance=None, gains=None, **extra):
    """Circle R 1.5 m at 0.5 m/s, started on it, 1 ms control; no slip (the physics plant refuses it)."""
    d = {
        "name": "circle",
        "duration": duration,
        "dt": 0.001,
        "sample_time": 0.001,
        "controllers": ["fbtc", "fsmc", "fbadrc"],
        "slip": NO_SLIP,
        "disturbance": disturbance or CALM,
        # counter-clockwise from the origin, heading +x
        "reference": {
            "kind": "circle",
            "center": [0.0, radius],
            "radius": radius,
            "speed": speed,
            "start_angle_deg": -90.0,
        },
        "gains": {"smc_boundary": 0.3, **(gains or {})},
        "metrics": {"after": min(2.0, 0.5 * duration)},
    }
    d.update(extra)
    return scenario_from_dict(d)


def hermite(duration=10.0, disturbance=None, gains=None):
    """paper-hermite started on its reference, without slip, FSMC with a boundary layer of 0.3."""
    d = load_scenario("paper-hermite").to_dict()
    d.update(initial={}, slip=NO_SLIP, disturbance=disturbance or CALM, duration=duration)
    d["gains"] = {**d["gains"], "smc_boundary": 0.3, **(gains or {})}
    return scenario_from_dict(d)


#: the moving floor of issue 10: 0.3 + 0.2 sin 2t [m/s] on both axes
_FLOOR_AXIS = {"offset": 0.3, "amplitude": 0.2, "frequency": 2.0}
FLOOR = {"x": dict(_FLOOR_AXIS), "y": dict(_FLOOR_AXIS)}
