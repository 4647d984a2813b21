"""Explicit polynomial references and the cubic Hermite between two poses."""

from __future__ import annotations

import math
from collections.abc import Sequence

import numpy as np

from wmr_adrc.errors import TrajectoryError
from wmr_adrc.trajectories.base import Reference


class Polynomial(Reference):
    """``x_d(t) = sum_k cx[k] t^k``, ``y_d(t) = sum_k cy[k] t^k`` (ascending powers).

    Defined for all t (the formula is evaluated as is, also beyond ``duration``).

    Parameters
    ----------
    cx, cy : sequence of float
        Coefficients per axis, ascending powers [m / s^k].
    duration : float
        Nominal length [s] of the reference.
    """

    def __init__(self, cx, cy, duration: float = 10.0):
        cx = np.atleast_1d(np.asarray(cx, dtype=float))
        cy = np.atleast_1d(np.asarray(cy, dtype=float))
        for name, c in (("x", cx), ("y", cy)):
            if c.ndim != 1 or c.size == 0:
                raise TrajectoryError(f"reference.{name}: need a non-empty list of coefficients")
            if not np.all(np.isfinite(c)):
                raise TrajectoryError(f"reference.{name}: coefficients must be finite")
        if not (np.isfinite(duration) and duration > 0):
            raise TrajectoryError(f"reference.duration: must be > 0, got {duration!r}")
        self.coefficients = (cx, cy)
        self.duration = float(duration)
        # derivative coefficient tables, ascending powers, orders 0..3
        self._polys = [[np.polynomial.Polynomial(c).deriv(k) for k in range(4)] for c in (cx, cy)]

    defined_beyond_duration = True

    @classmethod
    def line(cls, start: tuple[float, float], velocity: tuple[float, float], duration: float = 10.0) -> Polynomial:
        """A straight line at constant velocity: ``p(t) = start + velocity t`` [m, m/s]."""
        (x0, y0), (vx, vy) = start, velocity
        return cls([x0, vx], [y0, vy], duration)

    def to_config(self) -> dict:
        if self.config is not None:
            return dict(self.config)
        cx, cy = self.coefficients
        return {"kind": "polynomial", "x": cx.tolist(), "y": cy.tolist(), "duration": self.duration}

    def _derivatives(self, t):
        out = np.empty((4, 2, t.size))
        for i in range(2):
            for k in range(4):
                out[k, i] = self._polys[i][k](t)
        return out

    def __repr__(self):
        cx, cy = self.coefficients
        return f"Polynomial(cx={cx.tolist()}, cy={cy.tolist()}, duration={self.duration})"


class Hermite(Polynomial):
    """Cubic Hermite between two poses with given boundary speeds.

    The flat outputs go from ``(x0, y0)`` to ``(x1, y1)`` in ``duration`` seconds with
    velocity ``start_speed * (cos th0, sin th0)`` at t = 0 and
    ``goal_speed * (cos th1, sin th1)`` at t = duration, so by (10) the heading is
    th0 and th1 at the ends. Speeds must be > 0: at zero speed the heading (10) is
    undefined and B_r (15) singular.

    Parameters
    ----------
    start, goal : (x [m], y [m], theta [rad])
    start_speed, goal_speed : float
        Boundary speeds [m/s], > 0.
    duration : float
        [s], > 0. Past it the cubic would be extrapolated, so a scenario may not run longer.

    Examples
    --------
    >>> import math
    >>> ref = Hermite((0, 0, math.radians(45)), (3.5, 5, math.radians(-90)), 0.5, 0.5, 10.0)
    >>> [round(float(c), 3) for c in ref(10.0)[:, 0]]
    [3.5, 5.0]
    """

    defined_beyond_duration = False

    def __init__(self, start, goal, start_speed: float, goal_speed: float, duration: float = 10.0):
        for name, val in (("start_speed", start_speed), ("goal_speed", goal_speed), ("duration", duration)):
            if not (np.isfinite(val) and val > 0):
                raise TrajectoryError(f"reference.{name}: must be > 0, got {val!r}")
        x0, y0, th0 = (float(a) for a in start)
        x1, y1, th1 = (float(a) for a in goal)
        T = float(duration)
        coeffs = []
        for p0, p1, m0, m1 in (
            (x0, x1, start_speed * np.cos(th0), goal_speed * np.cos(th1)),
            (y0, y1, start_speed * np.sin(th0), goal_speed * np.sin(th1)),
        ):
            # p(t) = a0 + a1 t + a2 t^2 + a3 t^3 with p(0)=p0, p'(0)=m0, p(T)=p1, p'(T)=m1
            a2 = (3 * (p1 - p0) / T - 2 * m0 - m1) / T
            a3 = (2 * (p0 - p1) / T + m0 + m1) / T**2
            coeffs.append([p0, m0, a2, a3])
        super().__init__(coeffs[0], coeffs[1], duration=T)
        self.start = (x0, y0, th0)
        self.goal = (x1, y1, th1)
        self.start_speed = float(start_speed)
        self.goal_speed = float(goal_speed)

    def to_config(self) -> dict:
        if self.config is not None:
            return dict(self.config)
        pose = lambda p: [p[0], p[1], math.degrees(p[2])]  # noqa: E731
        return {
            "kind": "hermite",
            "start": pose(self.start),
            "goal": pose(self.goal),
            "start_speed": self.start_speed,
            "goal_speed": self.goal_speed,
            "duration": self.duration,
        }

    def __repr__(self):
        return (
            f"Hermite(start={self.start}, goal={self.goal}, start_speed={self.start_speed}, "
            f"goal_speed={self.goal_speed}, duration={self.duration})"
        )


def hermite_reference(
    start: Sequence[float], goal: Sequence[float], start_speed: float, goal_speed: float, duration: float
) -> Hermite:
    """:class:`Hermite` (former name)."""
    return Hermite(start, goal, start_speed, goal_speed, duration)


#: former name
PolynomialReference = Polynomial
