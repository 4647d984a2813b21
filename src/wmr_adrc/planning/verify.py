"""Verification of a path on a dense grid and the planner's cost (numpy only, independent of the NLP)."""

from __future__ import annotations

import math

import numpy as np

from wmr_adrc.planning.basis import gauss
from wmr_adrc.planning.problem import PlannerOptions, PlanningProblem
from wmr_adrc.trajectories.base import Reference
from wmr_adrc.trajectories.bspline import BSplineReference

__all__ = ["check_grid", "dense_check", "spline_cost", "verify"]


def check_grid(duration: float, step: float) -> np.ndarray:
    """Dense grid ``0, step, 2 step, ..., duration`` (the end included) [s]."""
    n = int(math.floor(duration / step + 1e-9))
    t = np.arange(n + 1) * step
    return t if t[-1] == duration else np.append(t, duration)


def verify(reference: Reference, problem: PlanningProblem, step: float = 1e-3) -> dict:
    """Check a reference against a problem on a dense grid.

    Returns a dict with the report's ``obstacles``, ``worst_penetration``,
    ``worst_room_violation``, ``limits`` and ``boundary_error`` entries (see
    :class:`PlanReport`). Works for any :class:`Reference`.
    """
    return dense_check(reference, problem, step)[0]


def dense_check(reference: Reference, problem: PlanningProblem, step: float) -> tuple[dict, dict]:
    """:func:`verify`'s dict and the grid samples (``t, x, y, v2, w, wheel``) it was computed from."""
    t = check_grid(problem.duration, step)
    d = reference.derivatives(t, 2)
    x, y = d[0]
    obs = []
    for i, o in enumerate(problem.obstacles):
        sd = o.signed_distance(x, y)
        j = int(np.argmin(sd))
        obs.append(
            {
                "name": o.name or f"{o.kind}{i}",
                "kind": o.kind,
                "min_distance": float(sd[j]),
                "required": problem.clearance,
                "penetration": float(max(0.0, problem.clearance - sd[j])),
                "time": float(t[j]),
            }
        )
    room = float(np.max(problem.room.violation(x, y))) if problem.room is not None else 0.0
    v = np.hypot(d[1, 0], d[1, 1])
    w = (d[1, 0] * d[2, 1] - d[2, 0] * d[1, 1]) / np.maximum(v * v, 1e-300)
    b, r = problem.half_track, problem.wheel_radius
    wheel = np.maximum(np.abs(v + b * w), np.abs(v - b * w)) / r
    lim = {
        "min_speed": float(v.min()),
        "max_speed": float(v.max()),
        "max_angular_rate": float(np.abs(w).max()),
        "max_wheel_speed": float(wheel.max()),
    }
    viol = [problem.min_speed - lim["min_speed"]]
    if problem.max_speed is not None:
        viol.append(lim["max_speed"] - problem.max_speed)
    if problem.max_angular_rate is not None:
        viol.append(lim["max_angular_rate"] - problem.max_angular_rate)
    if problem.max_wheel_speed is not None:
        viol.append(lim["max_wheel_speed"] - problem.max_wheel_speed)
    lim["worst_violation"] = float(max(0.0, *viol))
    # boundary conditions: exact positions; velocities s (cos th, sin th)
    e = reference.derivatives(np.array([0.0, problem.duration]), 1)
    errs = []
    for j, (pose, spd) in enumerate(((problem.start, problem.start_speed), (problem.goal, problem.goal_speed))):
        errs += [abs(e[0, 0, j] - pose[0]), abs(e[0, 1, j] - pose[1])]
        vel = e[1, :, j]
        s = float(np.hypot(*vel)) if spd is None else spd
        errs += [abs(vel[0] - s * math.cos(pose[2])), abs(vel[1] - s * math.sin(pose[2]))]
    return {
        "obstacles": obs,
        "worst_penetration": max([o["penetration"] for o in obs], default=0.0),
        "worst_room_violation": room,
        "limits": lim,
        "boundary_error": float(max(errs)),
    }, {"t": t, "x": x, "y": y, "v2": v * v, "w": w, "wheel": wheel}


def spline_cost(reference: BSplineReference, options: PlannerOptions | None = None) -> float:
    """Cost of a spline reference by the planner's quadrature (``options.cost``)."""
    options = options or PlannerOptions()
    nq = options.quadrature_points or 2 * reference.degree
    t, wt = gauss(np.unique(reference.knots), nq)
    d = reference.derivatives(t, 2)
    if options.cost == "acceleration":
        f = d[2, 0] ** 2 + d[2, 1] ** 2
    else:
        v2 = d[1, 0] ** 2 + d[1, 1] ** 2
        w = (d[1, 0] * d[2, 1] - d[2, 0] * d[1, 1]) / v2
        f = v2 + options.turn_weight * w * w
    return float(np.sum(wt * f))
