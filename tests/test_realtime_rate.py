"""The real-time controller's rate and time base (issue 22, section 1).

A loop at another rate than ``sample_time`` is refused after ``off_rate_limit`` (10)
consecutive off-rate samples (``SampleRateError``, or a stop ramp under "hold"); epoch
timestamps track as timestamps from 0 when ``reset`` is given ``t0``; a first sample far
from t0 is refused with a hint; every timestamp error gives t, the previous t and the
bound. The robot is a TurtleBot-sized one (r = 0.033 m, b = 0.08 m, 6.67 rad/s).
"""

import math

import numpy as np
import pytest

import wmr_adrc as w
from wmr_adrc.errors import (
    ConfigError,
    SampleRateError,
    StaleTimestampError,
    TimeBaseError,
    TimestampJumpError,
)
from wmr_adrc.realtime import RealtimeController

R, B, W = 0.033, 0.08, 6.67  # TurtleBot: wheel radius, half track (wheel_separation 0.16 / 2), wheel limit
V = 0.15  # reference speed [m/s]: V / R = 4.5 rad/s at the wheels, within W on the circle
P0 = (0.0, 0.0, 0.0)
EPOCH = 1.77e9  # a ROS / wall clock in epoch seconds


def _settings(sample_time=0.001, speed=V, **actuator):
    ref = w.Circle(center=(0.0, 1.0), radius=1.0, speed=speed, start_angle=-math.pi / 2, duration=20.0)
    return w.ControllerSettings(
        reference=ref,
        sample_time=sample_time,
        robot=w.Robot(wheel_radius=R, half_track=B),
        actuator=w.Actuator(max_wheel_speed=W, **actuator),
    )


def _ctl(policy="raise", sample_time=0.001, t0=0.0, **options):
    ctl = RealtimeController(_settings(sample_time), "fbadrc", on_bad_input=policy, **options)
    ctl.reset(P0, V, t0=t0)
    return ctl


def _arc(pose, cmd, dt):
    """The unicycle moved exactly along its arc for dt with (v, w) held (an independent plant)."""
    x, y, th = pose
    v, om = cmd.v, cmd.w
    if abs(om) > 1e-12:
        x += v / om * (math.sin(th + om * dt) - math.sin(th))
        y -= v / om * (math.cos(th + om * dt) - math.cos(th))
    else:
        x += v * dt * math.cos(th)
        y += v * dt * math.sin(th)
    return x, y, th + om * dt


# ------------------------------------------------------------------ sustained wrong rate
def test_a_100hz_loop_with_the_default_1ms_sample_time_raises_within_20_samples():
    # issue 22: before, no error; after 20 s the robot was 114.9 m off the path
    ctl = _ctl("raise")
    pose = P0
    with pytest.raises(SampleRateError) as err:
        for k in range(21):
            cmd = ctl.update(0.01 * k, pose)
            pose = _arc(pose, cmd, 0.01)
    assert k == 10  # samples 1..9 off-rate and used; the 10th completes the run and is refused
    msg = str(err.value)
    assert "sample_time = 0.001 s" in msg and "is 0.01 s" in msg and "previous sample's t = 0.09" in msg
    assert msg.startswith("update(t=0.1): 10 consecutive samples")
    assert isinstance(err.value, w.WmrAdrcError)


def test_a_refused_wrong_rate_changes_nothing():
    ctl = _ctl("raise")
    for k in range(10):
        ctl.update(0.002 * k, P0)
    before = (ctl.estimates.copy(), ctl.speed, ctl.off_rate_samples)
    with pytest.raises(SampleRateError):
        ctl.update(0.02, P0)
    np.testing.assert_array_equal(ctl.estimates, before[0])
    assert (ctl.speed, ctl.off_rate_samples) == before[1:]
    # a twin fed the same samples without the refused one gives the same next command
    twin = _ctl("raise")
    for k in range(10):
        twin.update(0.002 * k, P0)
    assert ctl.update(0.019, P0) == twin.update(0.019, P0)  # in rate after the refused sample: as if it never came


@pytest.mark.parametrize("limit", [10, 3])
def test_both_sides_of_the_run_limit(limit):
    # limit - 1 consecutive off-rate samples are used; an in-rate one ends the run; the limit-th is refused
    T = 0.001
    ctl = _ctl("raise", off_rate_limit=limit)
    t = 0.0
    ctl.update(t, P0)
    for _ in range(3):
        for _ in range(limit - 1):
            t += 2 * T
            assert ctl.update(t, P0).off_rate
        t += T
        assert not ctl.update(t, P0).off_rate  # in rate: the run starts again
    for _ in range(limit - 1):
        t += 2 * T
        ctl.update(t, P0)
    with pytest.raises(SampleRateError, match=f"{limit} consecutive"):
        ctl.update(t + 2 * T, P0)
    assert ctl.off_rate_samples == 4 * (limit - 1)


def test_a_correct_rate_loop_with_jitter_never_raises():
    # interval T (1 + u), |u| <= 0.45, and every 50th sample 0.8 T late then early (two off-rate in a row)
    rng = np.random.default_rng(7)
    T = 0.02
    ctl = _ctl("raise", sample_time=T)
    pose, t, prev = P0, 0.0, 0.0
    for k in range(3000):
        step = T * (1.0 + rng.uniform(-0.45, 0.45))
        if k % 50 == 1:
            step = 1.8 * T
        elif k % 50 == 2:
            step = 0.2 * T
        t += step
        cmd = ctl.update(t, pose)
        pose = _arc(pose, cmd, t - prev)
        prev = t
    assert ctl.off_rate_samples == 2 * 60  # the late/early pairs were flagged, and never made a run of 10
    assert math.hypot(pose[0] - ctl.reference(t)[0], pose[1] - ctl.reference(t)[1]) < 0.02


@pytest.mark.parametrize("every", [10.0, 0.2])  # a 100 Hz and a 5 kHz loop for T = 1 ms
def test_hold_ramps_to_a_stop_within_the_limits_after_a_wrong_rate(every):
    A = 20.0  # max_wheel_accel [rad/s^2]
    T = 0.001
    ctl = RealtimeController(_settings(T, max_wheel_accel=A), "fbadrc", on_bad_input="hold")
    ctl.reset(P0, V)
    pose, dt = P0, every * T
    cmds = []
    n = 1500
    for k in range(n):
        cmd = ctl.update(k * dt, pose)
        pose = _arc(pose, cmd, dt)
        cmds.append(cmd)
    assert not any(c.degraded for c in cmds[:10]) and all(c.degraded and c.stopping for c in cmds[10:])
    assert "sample_time = 0.001 s" in ctl.rate_fault and ctl.degraded
    for k, (prev, c) in enumerate(zip(cmds, cmds[1:]), start=1):
        vals = (c.v, c.w, c.omega_r, c.omega_l, c.accel, c.v_next)
        assert all(math.isfinite(x) for x in vals)
        assert abs(c.omega_r) <= W and abs(c.omega_l) <= W
        # each wheel's end-of-sample speed changes by at most A T (the stage's bound per sample), and on the
        # stop ramp by at most A min(T, interval): within A in real time however fast the loop runs
        bound = A * (T if k < 10 else min(T, dt))
        for s in (1, -1):
            step = abs((c.v_next + s * B * c.w) - (prev.v_next + s * B * prev.w)) / R
            assert step <= bound * (1 + 1e-12)
    last = cmds[-1]
    assert last.v_next == 0.0 and last.w == 0.0  # stopped, exactly
    stopped = next(k for k, c in enumerate(cmds) if c.v_next == 0.0 and c.w == 0.0)
    assert stopped >= 10 + int(0.99 * V / R / (A * min(T, dt)))  # a ramp, not a jump
    # it stays stopped, whatever is measured, until reset
    assert ctl.update(n * dt, pose).v_next == 0.0
    ctl.reset(P0, V)
    assert ctl.rate_fault is None and not ctl.update(0.0, P0).degraded


# ------------------------------------------------------------------ time base
def _loop(stamps, t0, T=0.01, n_skip=0):
    """The closed loop on the arc plant with the given timestamps; rows (x, y, theta, v, w, accel)."""
    ctl = RealtimeController(_settings(T), "fbadrc")
    pose = (0.05, -0.05, 0.1)
    ctl.reset(pose, V, t0=t0)
    rows = []
    for t in stamps:
        cmd = ctl.update(t, pose)
        rows.append((*pose, cmd.v, cmd.w, cmd.accel))
        pose = _arc(pose, cmd, T)
    return np.array(rows)


def test_epoch_timestamps_with_t0_track_as_timestamps_from_0():
    T, n, t0 = 0.01, 1001, EPOCH + 0.123456
    k = np.arange(n)
    zero = _loop([float(x) for x in k * T], 0.0)
    stamps = [t0 + float(x) for x in k * T]  # what an epoch clock gives: t0 + kT rounded to float64
    epoch = _loop(stamps, t0)
    # t - t0 is exact in float64 (Sterbenz: t within a factor 2 of t0), so the epoch run IS the run on
    # the relative stamps, bit for bit
    rel = [s - t0 for s in stamps]
    np.testing.assert_array_equal(epoch, _loop(rel, 0.0))
    # and those differ from kT only by the rounding of the stamps: |e| <= ulp(t0) / 2
    e = np.max(np.abs(np.array(rel) - k * T))
    assert e <= np.spacing(t0) / 2 and np.spacing(t0) / 2 == pytest.approx(1.19e-7, rel=0.01)
    # Tolerances derived from e. The circle (radius 1, V = 0.15) seen e late: reference position off by
    # <= V e, velocity by <= V^2 e, acceleration by <= V^3 e. The law (23) u = a_d + 2 xi gamma_c (v_d -
    # v^) + gamma_c^2 (p_d - p^) (xi = 1, gamma_c = 2) moves by du <= e (V^3 + 4 V^2 + 4 V) plus
    # gamma_c^2 times the pose difference. The tracking loop is critically damped (xi = 1: no overshoot),
    # so it passes the reference's position perturbation to the pose with gain <= 1: |dpose| <= V e.
    # w = (u_y cos - u_x sin) / v with v >= 0.1 here: |dw| <= du / 0.1; accel = u1: |daccel| <= du; v
    # integrates accel over the run without the feedback's help: |dv| <= n T du.
    g = 2.0
    dpose = V * e
    du = e * (V**3 + 2 * g * V**2 + g * g * V) + g * g * dpose
    assert zero[:, 3].min() > 0.1 and not np.any(np.isnan(zero))
    assert np.max(np.hypot(epoch[:, 0] - zero[:, 0], epoch[:, 1] - zero[:, 1])) <= dpose
    assert np.max(np.abs(epoch[:, 4] - zero[:, 4])) <= du / 0.1
    assert np.max(np.abs(epoch[:, 2] - zero[:, 2])) <= n * T * du / 0.1  # the heading integrates w
    assert np.max(np.abs(epoch[:, 5] - zero[:, 5])) <= du
    assert np.max(np.abs(epoch[:, 3] - zero[:, 3])) <= n * T * du
    # both track (below 1 mm after 5 s), their errors to the reference equal to within V e
    p = _settings().reference.derivatives(k * T, 0)[0]
    err0 = np.hypot(zero[:, 0] - p[0], zero[:, 1] - p[1])
    err1 = np.hypot(epoch[:, 0] - p[0], epoch[:, 1] - p[1])
    assert np.max(np.abs(err1 - err0)) <= dpose and np.max(err0[500:]) < 1e-3


def test_reference_and_command_time_are_on_the_callers_clock():
    ctl = _ctl("raise", sample_time=0.02, t0=EPOCH)
    cmd = ctl.update(EPOCH + 0.02, P0)
    assert cmd.t == EPOCH + 0.02
    np.testing.assert_array_equal(ctl.reference(EPOCH + 1.0), _ctl("raise", sample_time=0.02).reference(1.0))


@pytest.mark.parametrize(
    "t0, t, hint",
    [
        (0.0, EPOCH, "(epoch seconds? pass t0 to reset())"),
        (EPOCH, EPOCH * 1e9, "(nanoseconds? t / t0 = 1e+09)"),
        (EPOCH * 1e9, EPOCH, "(nanoseconds? t / t0 = 1e-09)"),
        (10.0, 2.0, ""),  # before t0 by more than max_gap
        (0.0, 5.0, ""),
    ],
)
@pytest.mark.parametrize("policy", ["raise", "hold"])
def test_a_first_sample_far_from_t0_is_refused_with_t_t0_max_gap_and_a_hint(t0, t, hint, policy):
    ctl = _ctl(policy, t0=t0)
    with pytest.raises(TimeBaseError) as err:
        ctl.update(t, P0)
    msg = str(err.value)
    assert msg.startswith(f"update(t={t!r}): the first sample after reset is ")
    assert f"from reset's t0 = {t0!r}, more than max_gap = 0.5 s" in msg
    assert msg.endswith(hint) if hint else not msg.endswith(")")
    assert ctl.update(t0 + 0.4, P0).t == t0 + 0.4  # within max_gap of t0: accepted, nothing was changed


@pytest.mark.parametrize(
    "stamps, error, text",
    [
        (
            (1.0, 1.0),
            StaleTimestampError,
            "update(t=1.0): timestamp does not advance: t must be finite and > the previous sample's t = 1.0",
        ),
        (
            (1.0, 0.5),
            StaleTimestampError,
            "update(t=0.5): timestamp does not advance: t must be finite and > the previous sample's t = 1.0",
        ),
        (
            (1.0, math.nan),
            StaleTimestampError,
            "update(t=nan): timestamp is not finite: t must be finite and > the previous sample's t = 1.0",
        ),
        (
            (math.inf,),
            StaleTimestampError,
            "update(t=inf): timestamp is not finite: t must be finite and > the previous sample's t = none since reset",
        ),
        (
            (1.0, 3.0),
            TimestampJumpError,
            "update(t=3.0): timestamp is 2 s after the previous sample's t = 1.0, more "
            "than max_gap = 0.5 s (refused; the clock is not moved)",
        ),
        (
            (1.0, 1e9),
            TimestampJumpError,
            "update(t=1000000000.0): timestamp is 1e+09 s after the previous sample's "
            "t = 1.0, more than max_gap = 0.5 s (refused; the clock is not moved) "
            "(nanoseconds? t / previous t = 1e+09)",
        ),
    ],
)
def test_every_timestamp_error_gives_t_the_previous_t_and_the_bound(stamps, error, text):
    ctl = RealtimeController(_settings(0.02), "fbadrc")
    ctl.reset(P0, V, t0=1.0)
    for t in stamps[:-1]:
        ctl.update(t, P0)
    with pytest.raises(error) as err:
        ctl.update(stamps[-1], P0)
    assert str(err.value) == text


def test_reset_keeps_its_positional_callers_and_checks_t0():
    ctl = RealtimeController(_settings(0.02), "fbadrc")
    with pytest.raises(ConfigError, match="reset: w0"):
        ctl.reset(P0, V, 100.0)  # the third positional argument is still w0 (100 rad/s: past the wheel limit)
    ctl.reset(P0, V, 0.1, 0.0)
    assert ctl.update(0.0, P0).t == 0.0
    for bad in (math.nan, math.inf, "0", None):
        with pytest.raises(ConfigError, match="reset: t0"):
            ctl.reset(P0, V, t0=bad)
    with pytest.raises(ConfigError, match="off_rate_limit"):
        RealtimeController(_settings(0.02), "fbadrc", off_rate_limit=0)
