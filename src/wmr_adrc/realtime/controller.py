"""The real-time controller object: ``reset(pose, v0)``, then ``update(t, pose) -> Command``.

One compiled entry point, :func:`rt_update`, does a whole sample: input checks, the
clock policy, the innovation gate, reference at t,
:func:`~wmr_adrc.controllers.laws.controller_step` (law, regularised B_r^-1, actuator
stage, ESO) and the bad-input policy. Its state lives in ONE float64 buffer (a header
of part offsets, then the parts named in :data:`BUFFER_PARTS`), so a call from Python
passes two arrays and four floats: numba's per-argument dispatch cost is what dominates
a few-microsecond call.

Clock policy (both bad-input policies; ``T`` = ``scenario.sample_time``)
    * ``t`` not finite, or ``t <=`` the previous accepted sample's time: refused
      (``StaleTimestampError``), nothing changes.
    * ``t`` more than ``max_gap`` past the previous sample: refused
      (``TimestampJumpError``) without moving the clock; its time is remembered. If the
      next sample continues from it (later than it, by at most ``max_gap``, with a good
      pose), the gap was real: the ESO is re-initialised bumplessly from that measured
      pose (as :meth:`RealtimeController.reset` with the current speed and turn rate) and
      the command is flagged ``reinitialised``. Any accepted sample forgets the
      remembered time, so one wild timestamp costs one sample.
    * an accepted sample whose interval from the previous one differs from T by more
      than ``rate_tolerance * T`` is used (the ESO steps by T) and flagged ``off_rate``:
      the observer and the speed integrator are discretised for T, so a loop calling
      every 2T runs a different observer than the one designed.

Bad input (``on_bad_input``):

``"raise"`` (default)
    a :class:`~wmr_adrc.errors.MeasurementError` subclass is raised and the controller
    state is left as it was (apart from the remembered far-ahead time above):
    :class:`~wmr_adrc.errors.NonFiniteMeasurementError`,
    :class:`~wmr_adrc.errors.StaleTimestampError` (and its
    :class:`~wmr_adrc.errors.TimestampJumpError`),
    :class:`~wmr_adrc.errors.MeasurementShapeError`,
    :class:`~wmr_adrc.errors.NonFiniteCommandError`.
``"hold"``
    the last safe command is returned with ``degraded=True``: the speed v is held
    (``accel = 0``), w is held; the controller is flagged (:attr:`RealtimeController.degraded`).
    If time advanced (a bad pose with a good timestamp) the ESO is propagated open loop
    with the held command (its innovation set to zero, ``y = C z``), so the estimates do
    not go stale; a timestamp that does not advance changes no state. A held command
    stays within the actuator limits (it is the end point of the previous limited one).
    The hold lasts at most ``hold_timeout`` seconds (counted as T per held call, or by
    the timestamps when they advance, whichever is more); after it the command ramps to
    a stop, both wheel speeds scaled towards 0 by at most ``A T`` per sample (A =
    ``stop_wheel_accel``, default ``actuator.max_wheel_accel``; with neither the stop is
    immediate), flagged ``stopping``. The next good sample re-initialises the ESO from
    the measured pose and resumes from the ramp's speed and turn rate (bumpless,
    flagged ``reinitialised``).

Innovation gate (``gate`` [m], optional, off by default)
    a measured position farther than ``gate`` from the ESO's one-step prediction
    ``C z`` is not used: the sample runs on the prediction (open loop, as in a hold) and
    the command is flagged ``gated``. If the measurement stays outside the gate for
    longer than ``hold_timeout``, it is taken as the truth (a relocalisation): the ESO is
    re-initialised from it (``reinitialised``). The heading is not gated.

Never returns NaN or inf: a measurement that would make the command non-finite rolls
the state back and is treated as bad input.
"""

from __future__ import annotations

import dataclasses
import math
import numbers
from collections.abc import Sequence
from typing import NamedTuple

import numpy as np

from wmr_adrc.controllers.laws import CP, CP_SIZE, LIMIT_MARGIN, OUT, OUT_SIZE, command_within_limits, controller_step
from wmr_adrc.errors import (
    ConfigError,
    MeasurementShapeError,
    NonFiniteCommandError,
    NonFiniteMeasurementError,
    NotResetError,
    StaleTimestampError,
    TimestampJumpError,
)
from wmr_adrc.flatness.transform import apply_decoupling_cs
from wmr_adrc.jit import njit
from wmr_adrc.observers.eso import observer_update
from wmr_adrc.settings import ControllerSettings, Scenario
from wmr_adrc.simulation.setup import (
    InitialCondition,
    check_start_speed,
    controller_params,
    controller_state,
    observers,
)

BAD_INPUT_POLICIES = ("raise", "hold")

#: measured |x|, |y| [m] or |theta| [rad] at or beyond this is treated like a non-finite value
MEASUREMENT_LIMIT = 1.0e6
#: default bound on a hold [s] before the command ramps to a stop
HOLD_TIMEOUT = 0.2
#: default largest interval between samples [s] taken as the same run (beyond: refused, or re-init)
MAX_GAP = 0.5
#: default relative tolerance on the interval between samples before it is flagged off_rate
RATE_TOLERANCE = 0.5

# result codes of rt_update
RC_OK, RC_MEASUREMENT, RC_TIMESTAMP, RC_NOT_READY, RC_COMMAND, RC_AHEAD, RC_REINIT = range(7)
# flag bits of a result
FLAG_OFF_RATE, FLAG_STOPPING, FLAG_GATED = 1, 2, 4

# ---- buffer layout, declared once: the header holds the observer order n, then the
# offset of each part, in this order. Offsets are small integers, exact in a float64;
# they stay in the one float buffer because a separate int64 header is one more array
# argument per call (numba's dispatch cost is per argument: about +0.08 us a call).
BUFFER_PARTS = ("cp", "cs", "P", "q", "Phi", "gnu", "gy", "tau", "zh", "work", "out", "st", "back", "ref")
_HEAD = {name: 1 + i for i, name in enumerate(BUFFER_PARTS)}  # header slot of each part's offset
H_N = 0
H_CP = _HEAD["cp"]
H_CS = _HEAD["cs"]
H_P = _HEAD["P"]
H_Q = _HEAD["q"]
H_PHI = _HEAD["Phi"]
H_GNU = _HEAD["gnu"]
H_GY = _HEAD["gy"]
H_TAU = _HEAD["tau"]
H_ZH = _HEAD["zh"]
H_WORK = _HEAD["work"]
H_OUT = _HEAD["out"]
H_ST = _HEAD["st"]
H_BACK = _HEAD["back"]
H_REF = _HEAD["ref"]
H_SIZE = 1 + len(BUFFER_PARTS)
# policy / loop state ("st"), declared once: name -> meaning
STATE_FIELDS = {
    "t_prev": "time of the last accepted sample [s] (-inf after reset)",
    "ready": "1 after reset",
    "hold": "1 under the hold policy",
    "theta": "last measured heading used [rad]",
    "held": "held samples since reset",
    "run": "consecutive held calls",
    "t_good": "time of the last good sample [s] (-inf until the first)",
    "ahead": "time of the last refused far-ahead sample (nan: none)",
    "stopping": "1 while a timed-out hold ramps to a stop",
    "gate_run": "consecutive gated samples",
    "off_rate": "samples flagged off_rate since reset",
    "gated": "samples gated since reset",
    "hold_timeout": "[s]",
    "max_gap": "[s]",
    "rate_tol": "relative",
    "gate": "[m], inf = off",
    "stop_acc": "wheel acceleration of the stop ramp [rad/s^2]",
}
_ST = {name: i for i, name in enumerate(STATE_FIELDS)}
ST_TPREV = _ST["t_prev"]
ST_READY = _ST["ready"]
ST_HOLD = _ST["hold"]
ST_THETA = _ST["theta"]
ST_HELD = _ST["held"]
ST_RUN = _ST["run"]
ST_TGOOD = _ST["t_good"]
ST_AHEAD = _ST["ahead"]
ST_STOP = _ST["stopping"]
ST_GATE_RUN = _ST["gate_run"]
ST_OFFRATE = _ST["off_rate"]
ST_GATED = _ST["gated"]
ST_HOLD_TIMEOUT = _ST["hold_timeout"]
ST_MAX_GAP = _ST["max_gap"]
ST_RATE_TOL = _ST["rate_tol"]
ST_GATE = _ST["gate"]
ST_STOP_ACC = _ST["stop_acc"]
ST_SIZE = len(STATE_FIELDS)


class Command(NamedTuple):
    """One sample's command, held until the next ``update``.

    Attributes
    ----------
    t : float          the sample time it was computed for [s]
    v : float          forward speed [m/s] over the sample (ROS Twist ``linear.x``)
    w : float          turn rate [rad/s] (ROS Twist ``angular.z``)
    omega_r, omega_l : float  wheel speeds [rad/s] of (v, w), (2)-(3)
    accel : float      u1 = v' [m/s^2] of the dynamic extension (13) over the sample
    v_next : float     the speed at the next sample, ``v + T accel`` [m/s]
    saturated : bool   the actuator stage limited this command
    degraded : bool    bad input: this is the held last safe command (or the stop ramp)
    off_rate : bool    the interval since the previous sample is not T (clock policy)
    stopping : bool    the hold timed out: this command ramps to a stop
    gated : bool       the innovation gate rejected the measured position
    reinitialised : bool  the ESO was re-initialised from this measurement (gap, timeout)
    """

    t: float
    v: float
    w: float
    omega_r: float
    omega_l: float
    accel: float
    v_next: float
    saturated: bool
    degraded: bool
    off_rate: bool = False
    stopping: bool = False
    gated: bool = False
    reinitialised: bool = False


# ----------------------------------------------------------------- compiled sample
@njit(cache=True, inline="always")
def reference_at(table, T, t, out):
    """Reference row ``[x_d, y_d, x_d', y_d', x_d'', y_d'']`` at time t into ``out``.

    ``table`` (N, 8) holds the flat outputs and derivatives up to order 3 at
    ``t_k = k T``; between samples a third-order Taylor expansion from the nearest one
    (error O(T^4)); at a sample time it returns the stored row exactly. Before 0 the
    first row; after the last sample the final position with zero velocity and
    acceleration (the robot is asked to stop there).
    """
    N = table.shape[0]
    k = N - 1
    if t > k * T:  # after the end (checked first: t / T may not fit an int)
        for i in range(2):
            out[i] = table[k, i]
            out[2 + i] = 0.0
            out[4 + i] = 0.0
        return
    if t > 0.0:
        k = min(int(np.floor(t / T + 0.5)), N - 1)
        d = t - k * T
    else:
        k = 0
        d = 0.0
    for i in range(2):
        p = table[k, i]
        v = table[k, 2 + i]
        a = table[k, 4 + i]
        j = table[k, 6 + i]
        out[i] = p + d * (v + d * (0.5 * a + d * j / 6.0))
        out[2 + i] = v + d * (a + 0.5 * d * j)
        out[4 + i] = a + d * j


@njit(cache=True, inline="always")
def _result(code, held, cp, out, flags):
    v = out[OUT.v]
    w = out[OUT.u2]
    r = cp[CP.r]
    b = cp[CP.b]
    W = cp[CP.max_wheel]  # inf without a limit: the clamp then returns its input bit for bit
    # (2)-(3) wheel speeds, clamped so that rounding in (v +- b w) / r never crosses W by an ulp
    om_r = min(max((v + b * w) / r, -W), W)
    om_l = min(max((v - b * w) / r, -W), W)
    return (float(code), held, v, w, om_r, om_l, out[OUT.u1], out[OUT.v_next], out[OUT.saturated], float(flags))


@njit(cache=True)
def rt_update(buf, table, t, mx, my, mth):
    """One real-time sample on the packed state ``buf``. Returns a tuple of 10 floats.

    ``(code, held, v, w, omega_r, omega_l, u1, v_next, saturated, flags)``; code 0 is a
    normal sample, otherwise the RC_* reason (with ``held = 1`` under the hold policy, or
    the state untouched under the raise policy). ``RC_REINIT`` asks the caller to
    re-initialise the ESO from this pose and call again (nothing was changed).
    ``flags`` holds the FLAG_* bits.
    """
    n = int(buf[H_N])
    nn = 2 * n * n
    o = int(buf[H_CP])
    cp = buf[o : o + CP_SIZE]
    o = int(buf[H_CS])
    cs = buf[o : o + 1 + 2 * n]
    o = int(buf[H_P])
    P = buf[o : o + nn].reshape((2, n, n))
    o = int(buf[H_Q])
    q = buf[o : o + 2 * n].reshape((2, n))
    o = int(buf[H_PHI])
    Phi = buf[o : o + nn].reshape((2, n, n))
    o = int(buf[H_GNU])
    gnu = buf[o : o + 2 * n].reshape((2, n))
    o = int(buf[H_GY])
    gy = buf[o : o + 2 * n].reshape((2, n))
    o = int(buf[H_TAU])
    tau = buf[o : o + 2 * n].reshape((2, n))
    o = int(buf[H_ZH])
    zh = buf[o : o + n]
    o = int(buf[H_WORK])
    work = buf[o : o + n]
    o = int(buf[H_OUT])
    out = buf[o : o + OUT_SIZE]
    o = int(buf[H_ST])
    st = buf[o : o + ST_SIZE]
    o = int(buf[H_BACK])
    back = buf[o : o + 1 + 2 * n + OUT_SIZE]
    o = int(buf[H_REF])
    ref = buf[o : o + 6]
    if st[ST_READY] == 0.0:
        return _result(RC_NOT_READY, 0.0, cp, out, 0)
    hold = st[ST_HOLD] != 0.0
    T = cp[CP.T]
    t_prev = st[ST_TPREV]
    code = RC_OK
    flags = 0
    pose_ok = abs(mx) < MEASUREMENT_LIMIT and abs(my) < MEASUREMENT_LIMIT and abs(mth) < MEASUREMENT_LIMIT
    if not (t > t_prev and abs(t) < np.inf):  # also refuses NaN
        code = RC_TIMESTAMP
    elif t_prev > -np.inf and t - t_prev > st[ST_MAX_GAP]:  # far ahead (never right after reset)
        ahead = st[ST_AHEAD]
        if pose_ok and t > ahead and t - ahead <= st[ST_MAX_GAP]:
            return _result(RC_REINIT, 0.0, cp, out, 0)  # the gap was real
        st[ST_AHEAD] = t  # refused; the clock does not move
        code = RC_AHEAD
    elif not pose_ok:
        code = RC_MEASUREMENT
    if code == RC_OK and hold and st[ST_STOP] != 0.0:
        return _result(RC_REINIT, 0.0, cp, out, 0)  # a good sample after a timed-out hold
    if code == RC_OK:
        if st[ST_GATE] < np.inf:
            ex = mx - cs[1]  # innovation: measured minus predicted position (C z)
            ey = my - cs[1 + n]
            if math.sqrt(ex * ex + ey * ey) > st[ST_GATE]:
                if (st[ST_GATE_RUN] + 1.0) * T > st[ST_HOLD_TIMEOUT]:
                    return _result(RC_REINIT, 0.0, cp, out, 0)  # outside the gate too long: relocalised
                mx = cs[1]
                my = cs[1 + n]
                flags |= FLAG_GATED
        if t_prev > -np.inf and abs((t - t_prev) - T) > st[ST_RATE_TOL] * T:
            flags |= FLAG_OFF_RATE
        ncs = 1 + 2 * n
        for i in range(ncs):
            back[i] = cs[i]
        for i in range(OUT_SIZE):
            back[ncs + i] = out[i]
        reference_at(table, T, t, ref)
        controller_step(cp, cs, mx, my, mth, ref, out[OUT.v], out[OUT.u2], (P, q, Phi, gnu, gy, tau), zh, work, out)
        ok = np.isfinite(out[OUT.u1]) and np.isfinite(out[OUT.u2]) and np.isfinite(out[OUT.v])
        for i in range(ncs):
            ok = ok and np.isfinite(cs[i])
        for i in range(OUT.zx_pos, OUT.zy_pos + 3):
            ok = ok and np.isfinite(out[i])
        if ok:
            st[ST_TPREV] = t
            st[ST_TGOOD] = t
            st[ST_THETA] = mth
            st[ST_AHEAD] = np.nan
            st[ST_RUN] = 0.0
            if flags & FLAG_GATED:
                st[ST_GATE_RUN] += 1.0
                st[ST_GATED] += 1.0
            else:
                st[ST_GATE_RUN] = 0.0
            if flags & FLAG_OFF_RATE:
                st[ST_OFFRATE] += 1.0
            return _result(RC_OK, 0.0, cp, out, flags)
        for i in range(ncs):  # roll back: this sample never happened
            cs[i] = back[i]
        for i in range(OUT_SIZE):
            out[i] = back[ncs + i]
        code = RC_COMMAND
        flags = 0
    if not hold:
        return _result(code, 0.0, cp, out, 0)
    # ---- hold the last safe command: v held (u1 = 0), w held; after the timeout, stop
    advanced = code != RC_TIMESTAMP and code != RC_AHEAD
    if advanced:
        st[ST_TPREV] = t
    st[ST_RUN] += 1.0
    st[ST_HELD] += 1.0
    v = cs[0]
    w = out[OUT.u2]
    u1 = 0.0
    elapsed = st[ST_RUN] * T
    if st[ST_TGOOD] > -np.inf:  # -inf until the first good sample after reset
        elapsed = max(elapsed, st[ST_TPREV] - st[ST_TGOOD])
    if elapsed > st[ST_HOLD_TIMEOUT]:
        # ramp to a stop: both wheels' end-of-sample speeds scaled by k, each changing by
        # at most A T: (1 - k) (|v| + b |w|) / r <= A T  (the actuator stage's rate bound)
        st[ST_STOP] = 1.0
        flags |= FLAG_STOPPING
        m = (abs(v) + cp[CP.b] * abs(w)) / cp[CP.r]
        k = 0.0
        if m > 0.0:
            k = max(0.0, 1.0 - st[ST_STOP_ACC] * T * LIMIT_MARGIN / m)
        v_next = k * v
        w = k * w
        u1 = (v_next - v) / T
        cs[0] = v_next
    if advanced:
        # time advanced: propagate the ESO open loop with the held command, y = C z
        c = np.cos(st[ST_THETA])
        s = np.sin(st[ST_THETA])
        a1, a2 = apply_decoupling_cs(c, s, v, u1, w)
        observer_update(Phi, gnu, gy, 0, cs, 1, a1, cs[1], work)
        observer_update(Phi, gnu, gy, 1, cs, 1 + n, a2, cs[1 + n], work)
    out[OUT.v] = v
    out[OUT.v_next] = cs[0]
    out[OUT.u1] = u1
    out[OUT.u2] = w
    out[OUT.saturated] = 0.0
    return _result(code, 1.0, cp, out, flags)


# ----------------------------------------------------------------- Python object
def reference_table(settings, horizon: float) -> np.ndarray:
    """Reference at every controller sample of ``[0, horizon]``, shape (N, 8): x, y and derivatives to order 3."""
    t = np.arange(int(round(horizon / settings.sample_time)) + 1) * settings.sample_time
    d = settings.reference.derivatives(t, 3)  # (4, 2, N)
    return np.ascontiguousarray(d.transpose(2, 0, 1).reshape(t.size, 8))


def _with_observer(settings, form, half_gain):
    """The settings with ``observer.form`` / ``observer.half_gain`` overridden (validated again)."""
    changes = {k: v for k, v in (("form", form), ("half_gain", half_gain)) if v is not None}
    return dataclasses.replace(settings, observer=dataclasses.replace(settings.observer, **changes))


_FAST = frozenset((float, int, np.float64))
_ERRORS = {
    RC_MEASUREMENT: NonFiniteMeasurementError,
    RC_TIMESTAMP: StaleTimestampError,
    RC_AHEAD: TimestampJumpError,
    RC_COMMAND: NonFiniteCommandError,
}
_MESSAGES = {
    RC_MEASUREMENT: "measured pose is not finite or beyond |value| < 1e6",
    RC_TIMESTAMP: "timestamp is not finite or does not advance",
    RC_AHEAD: "timestamp is more than max_gap ahead of the previous sample (refused; the clock is not moved)",
    RC_COMMAND: "the measurement drives the command to a non-finite value",
}
_NOT_RESET = "call reset(pose, v0) before update()"
_NOT_POSES = (str, bytes, bytearray, memoryview)


def _real(x) -> float:
    """``float(x)`` for a real number; anything else (str, bool, array, complex) raises TypeError."""
    if type(x) in _FAST:
        return float(x)
    if isinstance(x, numbers.Real) and not isinstance(x, bool | np.bool_):
        return float(x)
    raise TypeError(f"not a real number: {x!r}")


def _pose(p) -> tuple[float, float, float]:
    """``(x, y, theta)`` as floats from a tuple, list, shape-(3,) array or other sequence; else TypeError/ValueError.

    Refused: strings and bytes (a sequence of characters or small integers), mappings
    and sets (unordered: which element is x?), arrays of any other shape.
    """
    tp = type(p)
    if tp is not tuple and tp is not list:
        if tp is np.ndarray:
            if p.shape != (3,):
                raise ValueError(f"shape {p.shape}")
        elif not isinstance(p, Sequence) or isinstance(p, _NOT_POSES):
            raise TypeError(f"not a sequence (x, y, theta): {type(p).__name__}")
    x, y, th = p
    return _real(x), _real(y), _real(th)


def _option(name, value, *, allow_none=False, allow_zero=False) -> float:
    if value is None and allow_none:
        return math.inf
    try:
        f = _real(value)
    except TypeError:
        raise ConfigError(f"{name}: must be a real number, got {value!r}") from None
    if not (f > 0.0 or (allow_zero and f == 0.0)) or math.isnan(f):
        raise ConfigError(f"{name}: must be > 0, got {value!r}")
    return f


class RealtimeController:
    """A tracking controller for a real loop: ``reset(pose, v0)``, then ``update(t, pose)``.

    Parameters
    ----------
    settings : ControllerSettings or Scenario
        What the controller knows: robot geometry, sample time, gains, observer,
        actuator limits and reference (:class:`~wmr_adrc.ControllerSettings`). Of a
        :class:`~wmr_adrc.Scenario` only that part is read
        (``scenario.controller_settings``), and its duration as the reference's
        horizon: the simulated world (slip, disturbances, sensor, initial pose) is the
        real robot's business here.
    controller : {"fbadrc", "fsmc", "fbtc"}
    form : {"current", "predictive", "euler"}, optional
        Overrides ``observer.form`` (Euler is refused where observer_bandwidth *
        sample_time >= 2).
    half_gain : bool, optional
        Overrides ``observer.half_gain``.
    on_bad_input : {"raise", "hold"}
        Policy for a non-finite, implausible or wrongly shaped measurement or a
        timestamp that does not advance (module docstring).
    hold_timeout : float, default 0.2  [s]
        Longest hold ("hold" policy) before the command ramps to a stop.
    max_gap : float, default 0.5  [s]
        Largest interval between samples taken as the same run; a sample further ahead
        is refused, and re-initialises the ESO when the next one confirms the gap
        (clock policy, module docstring). At least 2 sample times.
    rate_tolerance : float, default 0.5
        An interval between accepted samples outside ``T (1 +- rate_tolerance)`` is
        flagged ``off_rate``.
    gate : float, optional  [m]
        Innovation gate on the measured position (off when None).
    stop_wheel_accel : float, optional  [rad/s^2]
        Wheel acceleration of the stop ramp after a timed-out hold; default and upper
        bound ``actuator.max_wheel_accel`` (without either, the stop is immediate).

    Notes
    -----
    ``update`` must be called once per ``settings.sample_time``: the ESO and the speed
    integrator are discretised for that period. ``t`` is simulated or robot time (never
    read from a wall clock here); it selects the reference and must increase.

    Examples
    --------
    >>> import wmr_adrc as w
    >>> ctl = RealtimeController(w.load_scenario("paper").controller_settings, "fbadrc")
    >>> ctl.reset((1.0, 1.0, 0.785), 0.6)
    >>> cmd = ctl.update(0.0, (1.0, 1.0, 0.785))
    >>> bool(abs(cmd.v - 0.6) < 1e-12)
    True
    """

    def __init__(
        self,
        settings,
        controller: str = "fbadrc",
        *,
        form: str | None = None,
        half_gain: bool | None = None,
        on_bad_input: str = "raise",
        hold_timeout: float = HOLD_TIMEOUT,
        max_gap: float = MAX_GAP,
        rate_tolerance: float = RATE_TOLERANCE,
        gate: float | None = None,
        stop_wheel_accel: float | None = None,
    ):
        if isinstance(settings, Scenario):  # only what the controller knows, and the horizon
            horizon = settings.duration
            settings = settings.controller_settings
        elif isinstance(settings, ControllerSettings):
            horizon = settings.reference.duration
        else:
            name = type(settings).__name__
            raise ConfigError(f"settings: must be a wmr_adrc.ControllerSettings or Scenario, got {name}")
        scenario = settings
        if on_bad_input not in BAD_INPUT_POLICIES:
            raise ConfigError(f"on_bad_input: must be one of {', '.join(BAD_INPUT_POLICIES)}, got {on_bad_input!r}")
        hold_timeout = _option("hold_timeout", hold_timeout, allow_zero=True)
        max_gap = _option("max_gap", max_gap)
        rate_tolerance = _option("rate_tolerance", rate_tolerance)
        gate = _option("gate", gate, allow_none=True)
        stop_acc = _option("stop_wheel_accel", stop_wheel_accel, allow_none=True)
        if max_gap < 2.0 * scenario.sample_time:
            raise ConfigError(f"max_gap: must be >= 2 sample times ({2.0 * scenario.sample_time:g} s), got {max_gap!r}")
        if form is not None or half_gain is not None:
            scenario = _with_observer(scenario, form, half_gain)
        self.settings = scenario
        self.controller = controller
        self.on_bad_input = on_bad_input
        self.sample_time = scenario.sample_time
        cp = controller_params(scenario, controller)
        self.obs = observers(scenario)
        n = self.obs.order
        st = np.zeros(ST_SIZE)
        st[ST_HOLD] = 1.0 if on_bad_input == "hold" else 0.0
        st[ST_HOLD_TIMEOUT] = hold_timeout
        st[ST_MAX_GAP] = max_gap
        st[ST_RATE_TOL] = rate_tolerance
        st[ST_GATE] = gate
        st[ST_STOP_ACC] = min(stop_acc, cp[CP.max_wacc])  # inf (an immediate stop) when neither is set
        arrays = {
            "cp": cp,
            "cs": np.zeros(1 + 2 * n),
            "zh": np.zeros(n),
            "work": np.zeros(n),
            "out": np.zeros(OUT_SIZE),
            "st": st,
            "back": np.zeros(1 + 2 * n + OUT_SIZE),
            "ref": np.zeros(6),
        }
        arrays.update(zip(("P", "q", "Phi", "gnu", "gy", "tau"), (a.ravel() for a in self.obs.as_tuple())))
        size = H_SIZE + sum(arrays[name].size for name in BUFFER_PARTS)
        self._buf = buf = np.zeros(size)
        buf[H_N] = n
        off = H_SIZE
        self._view = {}
        for h, name in enumerate(BUFFER_PARTS, start=1):
            a = arrays[name]
            buf[h] = off
            buf[off : off + a.size] = a
            self._view[name] = buf[off : off + a.size]
            off += a.size
        self._table = reference_table(scenario, max(horizon, scenario.reference.duration))
        self.degraded = False

    # ------------------------------------------------------------- lifecycle
    def reset(self, pose, v0: float, w0: float = 0.0) -> None:
        """Start at the measured ``pose = (x [m], y [m], theta [rad])``, moving at ``v0`` [m/s], ``w0`` [rad/s].

        Bumpless start: the ESO starts at the measured position, the velocity
        ``v0 (cos theta, sin theta)`` and zero disturbance; the speed integrator (13) at
        v0; the actuator stage's rate limit from the command ``(v0, w0)`` already applied.
        A start the actuator limits cannot hold is refused (``ConfigError``), compared
        exactly as the command computes it: ``|v0| <= max_v``, ``|w0| <= max_w`` and
        both wheel speeds ``(v0 +- b w0) / r`` within ``max_wheel_speed`` after rounding.
        Clears :attr:`degraded`.
        """

        try:
            x, y, th = _pose(pose)
            v0, w0 = _real(v0), _real(w0)
        except (TypeError, ValueError, OverflowError) as exc:
            raise MeasurementShapeError(f"reset: pose must be three real numbers (x, y, theta): {exc}") from None
        if not all(math.isfinite(a) and abs(a) < MEASUREMENT_LIMIT for a in (x, y, th, v0, w0)):
            raise NonFiniteMeasurementError("reset: pose, v0 and w0 must be finite and |value| < 1e6")
        check_start_speed(self.settings, v0, "reset: v0")
        a = self.settings.actuator
        if a.max_w is not None and abs(w0) > a.max_w:
            raise ConfigError(f"reset: w0: |w0| = {abs(w0):g} rad/s exceeds actuator.max_w = {a.max_w:g}")
        if not command_within_limits(self._view["cp"], v0, w0):  # the stage's own exact check
            raise ConfigError(
                f"reset: w0: the wheel speeds of (v0, w0) = ({v0!r}, {w0!r}) exceed "
                f"actuator.max_wheel_speed = {a.max_wheel_speed!r}"
            )
        V = self._view
        self._init_state(x, y, th, v0)
        V["out"][:] = 0.0
        V["out"][OUT.v] = v0
        V["out"][OUT.v_next] = v0
        V["out"][OUT.u2] = w0
        st = V["st"]
        st[ST_HELD] = 0.0
        st[ST_OFFRATE] = 0.0
        st[ST_GATED] = 0.0
        st[ST_TGOOD] = -math.inf
        st[ST_READY] = 1.0
        self.degraded = False

    def _init_state(self, x, y, th, v) -> None:
        """ESO at the measured pose and speed v (bumpless); clock, hold and gate state cleared."""

        V = self._view
        V["cs"][:] = controller_state(InitialCondition(x, y, th, v), self.obs)
        st = V["st"]
        st[ST_TPREV] = -math.inf
        st[ST_THETA] = th
        st[ST_AHEAD] = math.nan
        st[ST_RUN] = 0.0
        st[ST_STOP] = 0.0
        st[ST_GATE_RUN] = 0.0

    def update(self, t, measured_pose) -> Command:
        """One sample: timestamp ``t`` [s] and measured ``(x [m], y [m], theta [rad])`` -> :class:`Command`.

        Raises a :class:`~wmr_adrc.errors.MeasurementError` subclass on bad input under
        the ``"raise"`` policy (state unchanged); returns the held command with
        ``degraded=True`` under ``"hold"``. Never returns a non-finite command. Raises
        :class:`~wmr_adrc.errors.NotResetError` (both policies) before :meth:`reset`.
        """
        try:
            mx, my, mth = _pose(measured_pose)
            tf = _real(t)
        except (TypeError, ValueError, OverflowError) as exc:
            return self._bad_format(t, exc)
        r = rt_update(self._buf, self._table, tf, mx, my, mth)
        if r[0] != 0.0:
            return self._bad(r, tf, mx, my, mth)
        f = int(r[9])
        return Command(
            tf,
            r[2],
            r[3],
            r[4],
            r[5],
            r[6],
            r[7],
            r[8] != 0.0,
            False,
            f & FLAG_OFF_RATE != 0,
            False,
            f & FLAG_GATED != 0,
        )

    def _bad(self, r, t, mx=math.nan, my=math.nan, mth=math.nan) -> Command:
        code = int(r[0])
        if code == RC_NOT_READY:
            raise NotResetError(_NOT_RESET)
        if code == RC_REINIT:  # a real gap, a timed-out hold or a relocalisation: start again from this pose
            self._init_state(mx, my, mth, float(self._view["cs"][0]))
            r = rt_update(self._buf, self._table, t, mx, my, mth)
            if r[0] != 0.0:
                return self._bad(r, t)
            return Command(t, r[2], r[3], r[4], r[5], r[6], r[7], r[8] != 0.0, False, False, False, False, True)
        if r[1] == 0.0:
            raise _ERRORS[code](f"update(t={t!r}): {_MESSAGES[code]}")
        self.degraded = True
        f = int(r[9])
        return Command(t, r[2], r[3], r[4], r[5], r[6], r[7], False, True, False, f & FLAG_STOPPING != 0)

    def _bad_format(self, t, exc) -> Command:
        if self._view["st"][ST_READY] == 0.0:
            raise NotResetError(_NOT_RESET)
        if self.on_bad_input == "raise":
            raise MeasurementShapeError(
                f"update: measured pose must be three real numbers (x, y, theta) and t a real number: {exc}"
            ) from None
        try:
            tf = _real(t)
        except (TypeError, ValueError, OverflowError):
            tf = math.nan  # a hold that does not advance time
        r = rt_update(self._buf, self._table, tf, math.nan, math.nan, math.nan)
        return self._bad(r, tf)

    # ------------------------------------------------------------- read-outs
    @property
    def estimates(self) -> np.ndarray:
        """ESO estimates of the last sample, shape (2, 3): per axis (position, velocity, tau)."""
        out = self._view["out"]
        return np.array([out[OUT.zx_pos : OUT.zx_pos + 3], out[OUT.zy_pos : OUT.zy_pos + 3]])

    @property
    def speed(self) -> float:
        """The dynamic-extension state v [m/s] for the next sample."""
        return float(self._view["cs"][0])

    @property
    def held_samples(self) -> int:
        """Samples answered with a held (or stop-ramp) command since :meth:`reset`."""
        return int(self._view["st"][ST_HELD])

    @property
    def off_rate_samples(self) -> int:
        """Accepted samples whose interval from the previous one was not T (clock policy) since :meth:`reset`."""
        return int(self._view["st"][ST_OFFRATE])

    @property
    def gated_samples(self) -> int:
        """Samples whose measured position the innovation gate rejected since :meth:`reset`."""
        return int(self._view["st"][ST_GATED])

    def reference(self, t: float) -> np.ndarray:
        """The reference row ``[x_d, y_d, x_d', y_d', x_d'', y_d'']`` :meth:`update` uses at t."""
        out = np.zeros(6)
        _reference_at_py(self._table, self.sample_time, float(t), out)
        return out


@njit(cache=True)
def _reference_at_py(table, T, t, out):
    reference_at(table, T, t, out)
