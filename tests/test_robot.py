"""Wheel maps (2)-(3), nonholonomic residual (4), kinematics (1) and (24)."""

import numpy as np
import pytest
from hypothesis import given
from hypothesis import strategies as st

from wmr_adrc.errors import ConfigError
from wmr_adrc.robot import (
    RobotParams,
    Signal,
    body_to_wheels,
    ideal_rhs,
    nonholonomic_residual,
    uncertain_velocity,
    wheels_to_body,
)

finite = st.floats(-50, 50, allow_nan=False)
positive = st.floats(0.01, 2.0)


@given(finite, finite, positive, positive)
def test_wheel_maps_round_trip(v, w, r, b):
    wr, wl = body_to_wheels(v, w, r, b)
    v2, w2 = wheels_to_body(wr, wl, r, b)
    np.testing.assert_allclose([v2, w2], [v, w], rtol=1e-12, atol=1e-10)


def test_wheel_maps_paper_values():
    # (2)-(3) with r = 0.1, b = 0.15: both wheels at 10 rad/s -> 1 m/s straight
    assert wheels_to_body(10.0, 10.0, 0.1, 0.15) == pytest.approx((1.0, 0.0))
    # spin in place: w = r (w_r - w_l) / (2 b) = 0.1 * 20 / 0.3
    assert wheels_to_body(10.0, -10.0, 0.1, 0.15)[1] == pytest.approx(20 / 3)


def test_ros_wheel_separation_is_twice_half_track():
    assert RobotParams.from_ros(0.1, 0.3) == RobotParams(0.1, 0.15)


@given(st.floats(-np.pi, np.pi), finite, finite)
def test_ideal_kinematics_satisfy_nonholonomic_constraint(th, v, w):
    xd, yd, _ = ideal_rhs(th, v, w)
    assert abs(nonholonomic_residual(xd, yd, th)) <= 1e-12 * (1 + abs(v))


def test_uncertain_reduces_to_ideal_and_lateral_slip_breaks_constraint():
    th, v, w = 0.7, 1.3, -0.4
    assert uncertain_velocity(th, v, w, 0.0, 0.0, 0.0, 0.0, 0.0) == pytest.approx(ideal_rhs(th, v, w))
    xd, yd, thd = uncertain_velocity(th, v, w, 0.5, 0.5, 0.5, 0.0, 0.0)
    # (24): lateral slip v_s = mu_s v shows up as residual (4) = v_s (sin^2 + cos^2) = v_s
    assert nonholonomic_residual(xd, yd, th) == pytest.approx(0.5 * v)
    assert thd == pytest.approx(w + 0.5 * v)


def test_signal_value_and_rate():
    s = Signal(offset=1.5, slope=0.2, sinusoids=((2.5, 4.0, 0.3), (0.5, 1.0, 0.0)))
    t = np.linspace(0, 3, 7)
    np.testing.assert_allclose(s(t), 1.5 + 0.2 * t + 2.5 * np.sin(4 * t + 0.3) + 0.5 * np.sin(t), rtol=1e-14)
    np.testing.assert_allclose(s.rate(t), 0.2 + 10.0 * np.cos(4 * t + 0.3) + 0.5 * np.cos(t), rtol=1e-14)


@pytest.mark.parametrize(
    ("kw", "msg"),
    [
        ({"offset": float("nan")}, "must be finite"),
        ({"sinusoids": ((1.0, float("inf"), 0.0),)}, "must be finite"),
        ({"sinusoids": ((1.0, 2.0),)}, "each sinusoid is"),
        ({"slope": "x"}, "must be numbers"),
        ({"sinusoids": ((1.0, None, 0.0),)}, "must be numbers"),
    ],
)
def test_signal_refuses_bad_values_with_a_config_error(kw, msg):
    with pytest.raises(ConfigError, match=f"^disturbance: .*{msg}"):
        Signal(**kw)
    assert Signal(offset=1, sinusoids=[(1, 2, 3)]).sinusoids == ((1.0, 2.0, 3.0),)


@pytest.mark.parametrize("kw", [{"wheel_radius": 0.0}, {"half_track": -1.0}, {"wheel_radius": float("nan")}])
def test_robot_params_refuse_impossible_values(kw):
    with pytest.raises(ConfigError, match="robot\\."):
        RobotParams(**kw)
