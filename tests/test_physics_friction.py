"""The MuJoCo plant's traction limit against the friction circle, quantitatively (issue 21 §5).

A straight acceleration is driven open loop (both wheels' speed targets ramped at the
demanded acceleration ``a``). Rolling, the floor's friction force accelerates the whole
robot, ``F = M a``; it is bounded by the friction circle ``|F| <= mu N_w``, N_w the wheels'
normal load. So the body follows a demand below ``a_max = mu N_w / M`` and, beyond it, the
wheels spin and the body accelerates at ``a_max`` (kinetic friction).

N_w is not quite the weight: the drive pitches the chassis back onto its rear caster
(frictionless, ``CASTER_X`` behind the axle). Moments about the wheels' contact line give
the caster's load ``N_c = (sum_i m_i h_i a + 2 I_w alpha) / CASTER_X`` (the parts' masses
at their heights above the floor, the wheels' spin-up ``alpha``), so

    a_max = mu (M g - N_c) / M,   solved for a_max (N_c depends on it),

about 5 % below ``mu g`` at mu = 0.05 and 19 % at 0.2. Measured (``drive_wheels``,
1 ms step) against this prediction: -0.09 % (mu = 0.05) and -0.30 % (mu = 0.2) when
overdriven 2x, -0.17 % at 1.1x; a demand of 0.9 a_max is followed to +0.6 %. The test's
tolerance is 1.5 %; a friction coefficient written 10 % off moves a_max by about 9 %.
"""

from __future__ import annotations

import numpy as np
import pytest

pytest.importorskip("mujoco")

from wmr_adrc.physics import drive_wheels  # noqa: E402
from wmr_adrc.physics.mjcf import (  # noqa: E402
    CASTER_GAP,
    CASTER_MASS,
    CASTER_RADIUS,
    CASTER_X,
    CHASSIS_OFFSET,
    GRAVITY,
)
from wmr_adrc.robot.params import RobotParams  # noqa: E402
from wmr_adrc.settings.physics import Physics  # noqa: E402

T = 0.001
TIME = np.arange(1001) * T  # 1 s


def _traction_limit(mu: float, overdrive: float, robot: RobotParams, p: Physics) -> float:
    """Predicted a_max [m/s^2] of a straight run whose wheels are driven at ``overdrive`` a_max."""
    r = robot.wheel_radius
    parts = [  # (mass [kg], height of its centre above the floor [m])
        (p.chassis_mass, r + CHASSIS_OFFSET[2]),
        (2 * p.wheel_mass, r),
        (2 * CASTER_MASS, CASTER_RADIUS + CASTER_GAP),
    ]
    M = sum(m for m, _ in parts)
    mh = sum(m * h for m, h in parts)
    i_w = 0.5 * p.wheel_mass * r * r  # a wheel (solid cylinder) about its axle
    # a = mu (M g - N_c) / M,  N_c = (mh a + 2 i_w overdrive a / r) / CASTER_X  -> linear in a
    k = (mh + 2 * i_w * overdrive / r) / CASTER_X
    return mu * M * GRAVITY / (M + mu * k)


def _body_accel(mu: float, demand: float) -> float:
    """Body acceleration [m/s^2] over the last half second of a straight run at ``demand`` [m/s^2]."""
    w = demand * TIME / RobotParams().wheel_radius
    S = drive_wheels(RobotParams(), Physics(friction=mu), np.column_stack([w, w]), T)
    late = TIME > 0.5
    return float(np.polyfit(TIME[late], S["v_meas"][late], 1)[0])


@pytest.mark.parametrize("mu", [0.05, 0.2])
def test_overdriven_wheels_accelerate_the_body_at_the_friction_limit(mu):
    want = _traction_limit(mu, 2.0, RobotParams(), Physics(friction=mu))
    got = _body_accel(mu, 2.0 * want)
    assert got == pytest.approx(want, rel=0.015), (got / (mu * GRAVITY), want / (mu * GRAVITY))
    assert got <= mu * GRAVITY  # the wheels never carry more than the weight


@pytest.mark.parametrize("f", [0.9, 1.1])
def test_slip_onset_of_a_straight_acceleration_is_at_the_friction_limit(f):
    """Just below the limit the body follows the demand; just above it, it does not."""
    mu = 0.05
    limit = _traction_limit(mu, f, RobotParams(), Physics(friction=mu))
    got = _body_accel(mu, f * limit)
    if f < 1.0:
        assert got == pytest.approx(f * limit, rel=0.015)  # rolling
    else:
        assert got == pytest.approx(limit, rel=0.015)  # slipping at the limit, 10 % short of the demand


def test_a_floor_accelerating_faster_than_friction_allows_drags_the_robot_at_the_limit():
    """Wheels held, the floor accelerating at 0.5 m/s^2 from rest, friction 0.02 (mu g = 0.2 m/s^2):
    the floor slides under the robot, which the friction drags along at a_max (the formula
    above without wheel spin-up). Measured -0.16 % from it. A floor whose acceleration did
    not reach the model (the tilted gravity of the floor frame) would carry the robot along."""
    mu, A = 0.02, 0.5
    delta = np.column_stack([A * TIME, np.zeros(TIME.size)])
    S = drive_wheels(RobotParams(), Physics(friction=mu), np.zeros((TIME.size, 2)), T, disturbance=delta)
    np.testing.assert_allclose(S["floor_x"], 0.5 * A * TIME**2, rtol=0, atol=1e-9)
    late = TIME > 0.3
    accel = 2.0 * np.polyfit(TIME[late], S["x"][late], 2)[0]  # world frame
    assert accel == pytest.approx(_traction_limit(mu, 0.0, RobotParams(), Physics(friction=mu)), rel=0.015)


def test_recorded_true_disturbance_of_a_rolling_robot_is_small():
    """Friction 1, calm, on the circle: the wheels roll, so the measured flat acceleration is
    the nu applied and the recorded tau (its difference) is small against nu (0.009 and
    0.004 m/s^2 rms measured against 0.06 / 0.16 m/s^2 of nu)."""
    from _physics_scenarios import circle
    from wmr_adrc.physics import simulate_physics

    se = simulate_physics(circle(duration=2.0), "fbadrc", Physics()).series
    k = slice(100, -1)
    rms = {c: float(np.sqrt(np.mean(se[c][k] ** 2))) for c in ("tau_x", "tau_y", "nu1", "nu2")}
    assert rms["nu1"] > 0.05 and rms["nu2"] > 0.1, rms
    assert rms["tau_x"] < 0.02 and rms["tau_y"] < 0.02, rms
