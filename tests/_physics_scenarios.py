"""Scenarios of the physics-plant tests: a circle reference and paper-hermite started on its reference."""

from __future__ import annotations

import numpy as np

from wmr_adrc.scenario import load_scenario, scenario_from_dict
from wmr_adrc.trajectories.base import Reference

CALM = {"x": {"offset": 0.0}, "y": {"offset": 0.0}}
NO_SLIP = {"mu_t": 0.0, "mu_s": 0.0, "mu_w": 0.0}


class CircleRef(Reference):
    """Counter-clockwise circle of radius R [m] at speed V [m/s], from the origin heading +x."""

    def __init__(self, radius: float, speed: float, duration: float):
        self.R = radius
        self.w = speed / radius
        self.duration = duration

    def _derivatives(self, t):
        R, w = self.R, self.w
        s, c = np.sin(w * t), np.cos(w * t)
        out = np.empty((4, 2, t.size))
        out[0, 0], out[0, 1] = R * s, R * (1.0 - c)
        out[1, 0], out[1, 1] = R * w * c, R * w * s
        out[2, 0], out[2, 1] = -R * w**2 * s, R * w**2 * c
        out[3, 0], out[3, 1] = -R * w**3 * c, R * w**3 * s
        return out


def circle(duration=8.0, radius=1.5, speed=0.5, disturbance=None, gains=None, **extra):
    """Circle R 1.5 m at 0.5 m/s, started on it, 1 ms control; no slip (the physics plant refuses it)."""
    d = {
        "name": "circle", "duration": duration, "dt": 0.001, "sample_time": 0.001,
        "controllers": ["fbtc", "fsmc", "fbadrc"], "slip": NO_SLIP, "disturbance": disturbance or CALM,
        "reference": {"kind": "polynomial", "x": [0.0], "y": [0.0]},  # replaced by the circle below
        "gains": {"smc_boundary": 0.3, **(gains or {})}, "metrics": {"after": min(2.0, 0.5 * duration)},
    }  # fmt: skip
    d.update(extra)
    return scenario_from_dict(d, reference=CircleRef(radius, speed, duration))


def hermite(duration=10.0, disturbance=None, gains=None):
    """paper-hermite started on its reference, without slip, FSMC with a boundary layer of 0.3."""
    d = load_scenario("paper-hermite").to_dict()
    d.update(initial={}, slip=NO_SLIP, disturbance=disturbance or CALM, duration=duration)
    d["gains"] = {**d["gains"], "smc_boundary": 0.3, **(gains or {})}
    return scenario_from_dict(d)


#: the moving floor of issue 10: 0.3 + 0.2 sin 2t [m/s] on both axes
_FLOOR_AXIS = {"offset": 0.3, "amplitude": 0.2, "frequency": 2.0}
FLOOR = {"x": dict(_FLOOR_AXIS), "y": dict(_FLOOR_AXIS)}
