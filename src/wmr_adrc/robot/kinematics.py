"""Unicycle kinematics of the differential-drive robot, eqs (1)-(4), (13), (24)-(25).

All functions are compiled with numba and are the single implementation used by the
simulator, the batch engine and the real-time controller. They accept scalars or numpy
arrays (element-wise) when called from Python.

Conventions: ``r`` is the wheel radius [m], ``b`` the *half* track [m] (the distance
between the wheels is ``2 b``; ROS's ``wheel_separation`` is ``2 b``). Wheel speeds are
angular [rad/s], right wheel first.
"""

from __future__ import annotations

import numpy as np

from wmr_adrc.jit import Real, njit
from wmr_adrc.robot.plant import plant_rhs


@njit(cache=True, error_model="numpy")
def body_to_wheels(v: Real, w: Real, r: Real, b: Real) -> tuple[Real, Real]:
    """Wheel speeds ``(w_r, w_l)`` [rad/s] from body velocities, inverse of (2)-(3)."""
    return (v + b * w) / r, (v - b * w) / r


@njit(cache=True)
def wheels_to_body(w_r: Real, w_l: Real, r: Real, b: Real) -> tuple[Real, Real]:
    """Body velocities ``(v, w)`` from wheel speeds: (2) v = r (w_r + w_l)/2, (3) w = r (w_r - w_l)/(2b)."""
    return 0.5 * r * (w_r + w_l), 0.5 * r * (w_r - w_l) / b


@njit(cache=True)
def nonholonomic_residual(xdot: Real, ydot: Real, theta: Real) -> Real:
    """(4) ``xdot sin(theta) - ydot cos(theta)``: zero for rolling without slip."""
    return xdot * np.sin(theta) - ydot * np.cos(theta)


@njit(cache=True)
def ideal_rhs(theta: Real, v: Real, w: Real) -> tuple[Real, Real, Real]:
    """(1) ideal kinematics: returns ``(xdot, ydot, thetadot)``."""
    return np.cos(theta) * v, np.sin(theta) * v, w


@njit(cache=True)
def uncertain_velocity(
    theta: float, v: float, w: float, mu_t: float, mu_s: float, mu_w: float, dist_x: float, dist_y: float
) -> tuple[float, float, float]:
    """(24) with slip (25): ``(xdot, ydot, thetadot)`` of the uncertain robot.

    Slip velocities (25), one coefficient each as bounds (26) allow:
    ``v_t = mu_t v`` (forward), ``v_s = mu_s v`` (lateral), ``w_s = mu_w v`` (angular;
    ``mu_w`` has units 1/m). ``dist_x``, ``dist_y`` are the external disturbances
    Delta_x, Delta_y [m/s] (the wind (60) in Section 5). Evaluates the simulator's own
    :func:`wmr_adrc.robot.plant.plant_rhs`.
    """
    xdot, ydot, thdot, _ = plant_rhs(np.cos(theta), np.sin(theta), v, 0.0, w, mu_t, mu_s, mu_w, dist_x, dist_y)
    return xdot, ydot, thdot


@njit(cache=True, inline="always")
def flat_acceleration(
    theta: Real, v: Real, u1: Real, u2: Real, mu_t: Real, mu_s: Real, mu_w: Real, ddist_x: Real, ddist_y: Real
) -> tuple[Real, Real]:
    """Actual second derivatives ``(xddot, yddot)`` of the flat outputs of (24)+(13).

    See :func:`flat_acceleration_cs`.
    """
    return flat_acceleration_cs(np.cos(theta), np.sin(theta), v, u1, u2, mu_t, mu_s, mu_w, ddist_x, ddist_y)


@njit(cache=True, inline="always")
def flat_acceleration_cs(
    c: Real, s: Real, v: Real, u1: Real, u2: Real, mu_t: Real, mu_s: Real, mu_w: Real, ddist_x: Real, ddist_y: Real
) -> tuple[Real, Real]:
    """Actual second derivatives ``(xddot, yddot)`` of the flat outputs of (24)+(13).

    Differentiates (24) along the dynamic extension (13) (``vdot = u1``, ``w = u2``):
    ``xddot = u1 [(1+mu_t) c + mu_s s] + v thetadot [-(1+mu_t) s + mu_s c] + Delta_x'``
    and likewise for y. ``ddist_*`` are the disturbance rates [m/s^2]. Used for the true
    lumped disturbance tau_i = alpha_i'' - nu_i of (33). ``c, s`` = cos, sin of theta.
    """
    a = 1.0 + mu_t
    thdot = u2 + mu_w * v
    xdd = u1 * (a * c + mu_s * s) + v * thdot * (-a * s + mu_s * c) + ddist_x
    ydd = u1 * (a * s - mu_s * c) + v * thdot * (a * c + mu_s * s) + ddist_y
    return xdd, ydd
