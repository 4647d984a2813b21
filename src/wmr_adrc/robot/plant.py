"""The uncertain robot as an ODE, (24)+(25) with the dynamic extension (13), and its RK4 step.

The one implementation of the plant: the simulator kernel integrates it,
:func:`wmr_adrc.robot.kinematics.uncertain_velocity` evaluates it, and a loop run outside
the project (``examples/realtime_loop.py``) steps it with :func:`rk4_step`. State
``[x, y, theta, v]`` (v: the dynamic-extension state, ``v' = u1``), inputs ``u1 = v'``,
``u2 = w`` held over a step; ``c, s`` = cos, sin of theta, passed in because the caller
usually has them.
"""

from __future__ import annotations

import numpy as np

from wmr_adrc.jit import Real, njit
from wmr_adrc.robot.signals import signal_value


@njit(cache=True, error_model="numpy")
def plant_rhs(
    c: Real, s: Real, v: Real, u1: Real, u2: Real, mu_t: Real, mu_s: Real, mu_w: Real, dx: Real, dy: Real
) -> tuple[Real, Real, Real, Real]:
    """(24) with slip (25) and the dynamic extension (13): ``(x', y', theta', v')``.

    ``c, s`` are cos, sin of theta; ``dx, dy`` the disturbances Delta_x, Delta_y [m/s].
    Slip (25): ``v_t = mu_t v`` (forward), ``v_s = mu_s v`` (lateral), ``w_s = mu_w v``.
    """
    a = (1.0 + mu_t) * v  # v + v_t
    b = mu_s * v  # v_s
    xdot = a * c + b * s + dx  # (24) first row
    ydot = a * s - b * c + dy  # (24) second row
    thdot = u2 + mu_w * v  # (24) third row: w + w_s
    return xdot, ydot, thdot, u1  # (13) v' = u1


@njit(cache=True, inline="always")
def rk4_step(
    x: float,
    y: float,
    th: float,
    v: float,
    c0: float,
    s0: float,
    t: float,
    h: float,
    u1: float,
    u2: float,
    mu_t: float,
    mu_s: float,
    mu_w: float,
    sigx: np.ndarray,
    sigy: np.ndarray,
    d0x: float,
    d0y: float,
) -> tuple[float, float, float, float, float, float]:
    """One classical RK4 step of (24)+(13), inputs held, disturbances from the packed signals.

    ``c0, s0`` are cos, sin of th and ``d0x, d0y`` the disturbances at t (the caller
    has them already). Returns ``(x, y, th, v, d1x, d1y)`` at t + h, with the
    disturbances at t + h for the next step. (The kernel reads the disturbances from
    its table and calls :func:`rk4_step_dist` directly.)
    """
    hh = 0.5 * h
    dmx = signal_value(sigx, t + hh)
    dmy = signal_value(sigy, t + hh)
    d1x = signal_value(sigx, t + h)
    d1y = signal_value(sigy, t + h)
    x, y, th, v = rk4_step_dist(x, y, th, v, c0, s0, h, u1, u2, mu_t, mu_s, mu_w, d0x, d0y, dmx, dmy, d1x, d1y)
    return x, y, th, v, d1x, d1y


#: |delta| up to which :func:`rotate` uses its series (beyond: libm cos/sin of theta + delta)
ROTATE_SERIES_MAX = 0.25
#: |delta| up to which the short series suffices (2^-6: w up to 31 rad/s at h = 1 ms)
ROTATE_SHORT_MAX = 0.015625


@njit(cache=True, error_model="numpy")
def rotate(th: float, c0: float, s0: float, delta: float) -> tuple[float, float]:
    """``(cos(th + delta), sin(th + delta))`` from ``c0, s0`` = cos, sin of th.

    An RK4 stage turns the heading by a small angle (delta = h theta'/2 or h theta'),
    so the angle-addition formula with Taylor series of cos and sin of delta replaces
    two libm calls: the series is cut after delta^12 (cos) and delta^11 (sin), whose
    remainders are below 1e-17 for |delta| <= 0.25; for the common small turns,
    |delta| <= 2^-6, after delta^6 and delta^7 (remainders below 9e-20 and 2e-22: the
    same bound, ~5 % of a paper sample saved). Larger turns (w beyond 500 rad/s at
    h = 1 ms) fall back to libm.
    """
    if abs(delta) > ROTATE_SERIES_MAX:
        return np.cos(th + delta), np.sin(th + delta)
    d2 = delta * delta
    if abs(delta) <= ROTATE_SHORT_MAX:
        cd = 1.0 + d2 * (-1.0 / 2 + d2 * (1.0 / 24 + d2 * (-1.0 / 720)))
        sd = delta * (1.0 + d2 * (-1.0 / 6 + d2 * (1.0 / 120 + d2 * (-1.0 / 5040))))
        return c0 * cd - s0 * sd, s0 * cd + c0 * sd
    cd = 1.0 + d2 * (
        -1.0 / 2 + d2 * (1.0 / 24 + d2 * (-1.0 / 720 + d2 * (1.0 / 40320 + d2 * (-1.0 / 3628800 + d2 / 479001600))))
    )
    sd = delta * (
        1.0 + d2 * (-1.0 / 6 + d2 * (1.0 / 120 + d2 * (-1.0 / 5040 + d2 * (1.0 / 362880 + d2 * (-1.0 / 39916800)))))
    )
    return c0 * cd - s0 * sd, s0 * cd + c0 * sd


@njit(cache=True, inline="always")
def rk4_step_dist(
    x: float,
    y: float,
    th: float,
    v: float,
    c0: float,
    s0: float,
    h: float,
    u1: float,
    u2: float,
    mu_t: float,
    mu_s: float,
    mu_w: float,
    d0x: float,
    d0y: float,
    dmx: float,
    dmy: float,
    d1x: float,
    d1y: float,
) -> tuple[float, float, float, float]:
    """One classical RK4 step of (24)+(13), inputs held. Scalars in, scalars out.

    ``c0, s0`` are cos, sin of th; ``d0*, dm*, d1*`` the disturbances at the step's
    start, middle and end. Returns ``(x, y, th, v)`` at t + h.
    """
    hh = 0.5 * h
    a1, b1, c1, e1 = plant_rhs(c0, s0, v, u1, u2, mu_t, mu_s, mu_w, d0x, d0y)
    c2_, s2_ = rotate(th, c0, s0, hh * c1)  # heading th + h/2 k1
    v2 = v + hh * e1
    a2, b2, c2, e2 = plant_rhs(c2_, s2_, v2, u1, u2, mu_t, mu_s, mu_w, dmx, dmy)
    c3_, s3_ = rotate(th, c0, s0, hh * c2)  # th + h/2 k2
    v3 = v + hh * e2
    a3, b3, c3, e3 = plant_rhs(c3_, s3_, v3, u1, u2, mu_t, mu_s, mu_w, dmx, dmy)
    c4_, s4_ = rotate(th, c0, s0, h * c3)  # th + h k3
    v4 = v + h * e3
    a4, b4, c4, e4 = plant_rhs(c4_, s4_, v4, u1, u2, mu_t, mu_s, mu_w, d1x, d1y)
    w6 = h / 6.0
    return (
        x + w6 * (a1 + 2.0 * a2 + 2.0 * a3 + a4),
        y + w6 * (b1 + 2.0 * b2 + 2.0 * b3 + b4),
        th + w6 * (c1 + 2.0 * c2 + 2.0 * c3 + c4),
        v + w6 * (e1 + 2.0 * e2 + 2.0 * e3 + e4),
    )


__all__ = ["ROTATE_SERIES_MAX", "plant_rhs", "rk4_step", "rk4_step_dist", "rotate"]
