"""Periodic references: a circle and a figure-eight, defined for all t."""

from __future__ import annotations

import math

import numpy as np

from wmr_adrc.errors import TrajectoryError
from wmr_adrc.trajectories.base import Reference
from wmr_adrc.validation import radians


def _positive(name: str, value) -> float:
    x = float(value)
    if not (math.isfinite(x) and x > 0):
        raise TrajectoryError(f"reference.{name}: must be > 0, got {value!r}")
    return x


def _point(name: str, value) -> tuple[float, float]:
    try:
        x, y = (float(a) for a in value)
    except (TypeError, ValueError):
        raise TrajectoryError(f"reference.{name}: must be two numbers [x, y], got {value!r}") from None
    if not (math.isfinite(x) and math.isfinite(y)):
        raise TrajectoryError(f"reference.{name}: must be finite, got {value!r}")
    return x, y


class Circle(Reference):
    """Uniform motion on a circle: ``p(t) = c + R (cos phi(t), sin phi(t))``, ``phi = phi_0 +- (v / R) t``.

    Parameters
    ----------
    center : (x [m], y [m])
    radius : float
        R [m] > 0.
    speed : float
        v [m/s] > 0 along the circle (so w = +-v/R by (12)).
    start_angle : float
        phi_0 [rad], the polar angle of the start point about the center (default 0;
        beyond 2 pi in magnitude refused: almost surely degrees).
    start_angle_deg : float
        phi_0 in degrees (the TOML key of the same name), instead of ``start_angle``.
    clockwise : bool
        Direction of travel (default counter-clockwise).
    duration : float
        Nominal length [s]; the formula holds for every t.

    Examples
    --------
    >>> ref = Circle(center=(0, 0), radius=1.5, speed=0.5)
    >>> s = ref.flat_state([0.0, 3.0])
    >>> [round(float(v), 6) for v in s["v"]], [round(float(w), 6) for w in s["w"]]
    ([0.5, 0.5], [0.333333, 0.333333])
    """

    defined_beyond_duration = True

    def __init__(
        self,
        center=(0.0, 0.0),
        radius: float = 1.0,
        speed: float = 0.5,
        *,
        start_angle: float | None = None,
        start_angle_deg: float | None = None,
        clockwise: bool = False,
        duration: float = 10.0,
    ):
        self.center = _point("center", center)
        self.radius = _positive("radius", radius)
        self.speed = _positive("speed", speed)
        phi0 = radians("reference.start_angle", start_angle, start_angle_deg)
        self.start_angle = 0.0 if phi0 is None else phi0
        self.clockwise = bool(clockwise)
        self.duration = _positive("duration", duration)

    def _derivatives(self, t):
        R = self.radius
        w = (-1.0 if self.clockwise else 1.0) * self.speed / R  # phi' [rad/s]
        phi = self.start_angle + w * t
        c, s = np.cos(phi), np.sin(phi)
        out = np.empty((4, 2, t.size))
        out[0, 0], out[0, 1] = self.center[0] + R * c, self.center[1] + R * s
        out[1, 0], out[1, 1] = -R * w * s, R * w * c
        out[2, 0], out[2, 1] = -R * w**2 * c, -R * w**2 * s
        out[3, 0], out[3, 1] = R * w**3 * s, -R * w**3 * c
        return out

    def to_config(self) -> dict:
        return {
            "kind": "circle",
            "center": list(self.center),
            "radius": self.radius,
            "speed": self.speed,
            "start_angle": self.start_angle,  # radians, exactly as held
            "clockwise": self.clockwise,
            "duration": self.duration,
        }

    def __repr__(self):
        return (
            f"Circle(center={self.center}, radius={self.radius}, speed={self.speed}, "
            f"start_angle={self.start_angle}, clockwise={self.clockwise}, duration={self.duration})"
        )


class FigureEight(Reference):
    """A figure-eight (Lissajous 1:2): ``x = c_x + (W/2) sin(a t)``, ``y = c_y + (H/2) sin(2 a t)``, ``a = 2 pi / P``.

    The speed never vanishes (x' and y' are never zero together), so B_r (15) stays
    invertible along it.

    Parameters
    ----------
    center : (x [m], y [m])
        The crossing point, passed at t = 0, P/2, P, ...
    width, height : float
        Extent [m] > 0 along x and y.
    period : float
        P [s] > 0 of one full eight.
    duration : float
        Nominal length [s] (default one period); the formula holds for every t.

    Examples
    --------
    >>> ref = FigureEight(center=(1, 2), width=4.0, height=2.0, period=20.0)
    >>> [round(float(c), 9) for c in ref(5.0)[:, 0]]
    [3.0, 2.0]
    """

    defined_beyond_duration = True

    def __init__(
        self,
        center=(0.0, 0.0),
        width: float = 2.0,
        height: float = 1.0,
        period: float = 20.0,
        *,
        duration: float | None = None,
    ):
        self.center = _point("center", center)
        self.width = _positive("width", width)
        self.height = _positive("height", height)
        self.period = _positive("period", period)
        self.duration = _positive("duration", self.period if duration is None else duration)

    def _derivatives(self, t):
        a = 2.0 * math.pi / self.period
        out = np.empty((4, 2, t.size))
        for k in range(4):  # d^k/dt^k A sin(b t) = A b^k sin(b t + k pi / 2)
            out[k, 0] = 0.5 * self.width * a**k * np.sin(a * t + k * math.pi / 2)
            out[k, 1] = 0.5 * self.height * (2 * a) ** k * np.sin(2 * a * t + k * math.pi / 2)
        out[0, 0] += self.center[0]
        out[0, 1] += self.center[1]
        return out

    def to_config(self) -> dict:
        return {
            "kind": "figure_eight",
            "center": list(self.center),
            "width": self.width,
            "height": self.height,
            "period": self.period,
            "duration": self.duration,
        }

    def __repr__(self):
        return (
            f"FigureEight(center={self.center}, width={self.width}, height={self.height}, "
            f"period={self.period}, duration={self.duration})"
        )
