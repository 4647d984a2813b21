"""The real-time API: reproduces simulate(), observer forms, reference at t, bad input."""

import math

import numpy as np
import pytest
from realtime_loop import realtime_loop

from _scenarios import paper
from wmr_adrc.errors import (
    ConfigError,
    MeasurementError,
    MeasurementShapeError,
    NonFiniteMeasurementError,
    StaleTimestampError,
)
from wmr_adrc.realtime import Command, RealtimeController
from wmr_adrc.simulation import simulate
from wmr_adrc.simulation.setup import initial_condition

COLS = ("x", "y", "theta", "v", "w", "omega_r", "omega_l")


def _max_dev(log, series):
    assert len(log["t"]) == len(series["t"])
    return max(float(np.max(np.abs(log[c] - series[c]))) for c in COLS)


def test_loop_reproduces_simulate_paper():
    s = paper()
    assert _max_dev(realtime_loop(s, "fbadrc"), simulate(s, "fbadrc").series) <= 1e-12


@pytest.mark.parametrize(
    "controller, form",
    [("fsmc", "predictive"), ("fbtc", "euler"), ("fbadrc", "current"), ("fbadrc", "predictive")],
)
def test_loop_reproduces_simulate_with_limits_substeps_and_forms(controller, form):
    # limits active, two plant steps per controller sample, the form chosen in the API
    s = paper(
        duration=3.0,
        dt=0.001,
        sample_time=0.002,
        actuator={"max_wheel_speed": 40.0, "max_wheel_accel": 400.0, "max_w": 20.0},
    )
    sim = simulate(paper(**{**s.to_dict(), "observer": {"form": form}}), controller)
    assert 0.0 < sim.metrics["saturation_fraction"] < 1.0
    log = realtime_loop(s, controller, form=form)
    assert _max_dev(log, sim.series) <= 1e-12
    np.testing.assert_array_equal(log["saturated"], sim.series["saturated"])


def test_euler_refused_in_realtime_api():
    s = paper(sample_time=0.01, dt=0.01, gains={**paper().to_dict()["gains"], "observer_bandwidth": 250.0})
    with pytest.raises(ConfigError, match="euler"):
        RealtimeController(s, "fbadrc", form="euler")
    RealtimeController(s, "fbadrc", form="current")  # the exact ZOH forms have no such bound


def test_reference_between_samples_and_after_the_end():
    s = paper()
    ctl = RealtimeController(s)
    for t in (0.0, 0.0004, 1.2345678, 5.0005, 9.9996, 10.0):
        d = s.reference.derivatives(t, 2)[:, :, 0]
        want = np.array([d[0, 0], d[0, 1], d[1, 0], d[1, 1], d[2, 0], d[2, 1]])
        np.testing.assert_allclose(ctl.reference(t), want, rtol=0, atol=1e-10)
    end = s.reference.derivatives(10.0, 0)[0, :, 0]
    for t in (10.0 + 1e-9, 12.0, 1e20, 1e300):
        np.testing.assert_array_equal(ctl.reference(t), [end[0], end[1], 0, 0, 0, 0])  # stop at the goal
    np.testing.assert_array_equal(ctl.reference(-5.0), ctl.reference(0.0))  # before the start: the start
    assert ctl.reference(0.0)[0] == s.reference.derivatives(0.0, 0)[0, 0, 0]


def _started(policy="raise", **sections):
    s = paper(**sections)
    ic = initial_condition(s)
    ctl = RealtimeController(s, "fbadrc", on_bad_input=policy)
    ctl.reset((ic.x, ic.y, ic.theta), ic.v)
    return ctl, (ic.x, ic.y, ic.theta)


def test_update_before_reset_is_refused():
    with pytest.raises(RuntimeError, match="reset"):
        RealtimeController(paper()).update(0.0, (0.0, 0.0, 0.0))


BAD = [
    ((0.01, (math.nan, 1.0, 0.7)), NonFiniteMeasurementError),
    ((0.01, (1.0, math.inf, 0.7)), NonFiniteMeasurementError),
    ((0.01, (1.0, 1.0, 1e9)), NonFiniteMeasurementError),
    ((0.0, (1.0, 1.0, 0.7)), StaleTimestampError),  # t does not advance
    ((-1.0, (1.0, 1.0, 0.7)), StaleTimestampError),
    ((math.nan, (1.0, 1.0, 0.7)), StaleTimestampError),
    ((0.01, (1.0, 1.0)), MeasurementShapeError),
    ((0.01, (1.0, 1.0, 0.7, 0.0)), MeasurementShapeError),
    ((0.01, np.ones((3, 1))), MeasurementShapeError),
    ((0.01, ("1", "1", "0.7")), MeasurementShapeError),
    ((0.01, 3.0), MeasurementShapeError),
    ((0.01, (True, 1.0, 0.7)), MeasurementShapeError),
    ((0.01, (10**400, 1.0, 0.7)), MeasurementShapeError),  # an int no float can hold
    (("0.01", (1.0, 1.0, 0.7)), MeasurementShapeError),
]


@pytest.mark.parametrize("args, err", BAD)
def test_raise_policy_raises_the_specific_error_and_keeps_the_state(args, err):
    ctl, pose = _started("raise")
    ref, pose_ref = _started("raise")
    c0 = ctl.update(0.0, pose)
    ref.update(0.0, pose_ref)
    with pytest.raises(err) as exc:
        ctl.update(*args)
    assert isinstance(exc.value, MeasurementError)
    # the failed call changed nothing: the next good sample equals the untouched twin's
    assert ctl.update(0.001, pose) == ref.update(0.001, pose_ref)
    assert not c0.degraded and not ctl.degraded


@pytest.mark.parametrize("args, err", BAD)
def test_hold_policy_returns_the_last_safe_command(args, err):
    ctl, pose = _started("hold")
    c0 = ctl.update(0.0, pose)
    held = ctl.update(*args)
    assert isinstance(held, Command) and held.degraded and ctl.degraded
    assert all(math.isfinite(x) for x in held[1:7])
    assert held.w == c0.w and held.v == c0.v_next and held.accel == 0.0 and held.v_next == held.v
    assert ctl.held_samples == 1
    nxt = ctl.update(0.02, pose)  # recovers on the next good sample
    assert not nxt.degraded and all(math.isfinite(x) for x in nxt[1:7])


def test_hold_propagates_the_observer_when_time_advances():
    ctl, pose = _started("hold")
    ctl.update(0.0, pose)
    z0 = ctl._view["cs"].copy()
    ctl.update(0.001, (math.nan, 0.0, 0.0))  # time advanced, pose bad: open-loop prediction
    z1 = ctl._view["cs"].copy()
    assert not np.array_equal(z0[1:], z1[1:]) and z1[0] == z0[0]
    ctl.update(0.001, pose)  # stale timestamp: nothing changes
    np.testing.assert_array_equal(ctl._view["cs"], z1)


def test_reset_checks():
    s = paper(actuator={"max_wheel_speed": 5.0})
    ctl = RealtimeController(s)
    with pytest.raises(ConfigError, match="v0"):
        ctl.reset((0.0, 0.0, 0.0), 0.6)  # 0.6 m/s > r * 5 rad/s = 0.5 m/s
    with pytest.raises(NonFiniteMeasurementError):
        ctl.reset((0.0, math.nan, 0.0), 0.1)
    with pytest.raises(MeasurementShapeError):
        ctl.reset((0.0, 0.0), 0.1)
    with pytest.raises(ConfigError, match="on_bad_input"):
        RealtimeController(s, on_bad_input="ignore")


def test_bumpless_start_from_the_applied_command():
    s = paper(actuator={"max_wheel_accel": 10.0})
    ctl = RealtimeController(s, "fbadrc")
    ctl.reset((1.0, 1.0, 0.785), 0.5, w0=0.3)
    cmd = ctl.update(0.0, (1.0, 1.0, 0.785))
    r, b, T = 0.1, 0.15, s.sample_time
    # the first command is within one sample's wheel-speed change of (v0, w0)
    assert T * abs(cmd.accel) + b * abs(cmd.w - 0.3) <= r * 10.0 * T * (1 + 1e-12)
    assert cmd.v == 0.5


def test_loop_applies_the_sensor_model_on_catchup_limited():
    # issue 11 item 11: the example fed the true pose while simulate() applied [sensor] (1.93 apart)
    from pathlib import Path

    from wmr_adrc.scenario import load_scenario

    s = load_scenario(Path(__file__).parents[1] / "examples" / "catchup_limited.toml")
    assert s.sensor.noise_xy > 0 and s.sensor.delay_samples > 0 and s.sensor.measurement_period
    assert _max_dev(realtime_loop(s, "fbadrc"), simulate(s, "fbadrc").series) <= 1e-9
