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
