"""The real-time controller object: ``reset(pose, v0)``, then ``update(t, pose) -> Command``.

One compiled entry point, :func:`~wmr_adrc.realtime.sample.rt_update`, does a whole
sample: input checks, the clock policy, the innovation gate, reference at t,
:func:`~wmr_adrc.controllers.laws.controller_step` (law, regularised B_r^-1, actuator
stage, ESO) and the bad-input policy. Its state lives in ONE float64 buffer
(:mod:`wmr_adrc.realtime.buffer`); the Python-side input checks and the errors are in
:mod:`wmr_adrc.realtime.inputs`, the :class:`~wmr_adrc.realtime.command.Command` type
in :mod:`wmr_adrc.realtime.command`. This module holds the policies (below) and the
object.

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
from collections.abc import Sequence

import numpy as np

from wmr_adrc.controllers.laws import CP, OUT, OUT_SIZE, command_within_limits
from wmr_adrc.errors import ConfigError, MeasurementShapeError, NonFiniteMeasurementError, NotResetError
from wmr_adrc.realtime.buffer import (
    BUFFER_PARTS,
    H_N,
    H_SIZE,
    ST_AHEAD,
    ST_GATE,
    ST_GATE_RUN,
    ST_GATED,
    ST_HELD,
    ST_HOLD,
    ST_HOLD_TIMEOUT,
    ST_MAX_GAP,
    ST_OFFRATE,
    ST_RATE_TOL,
    ST_READY,
    ST_RUN,
    ST_SIZE,
    ST_STOP,
    ST_STOP_ACC,
    ST_TGOOD,
    ST_THETA,
    ST_TPREV,
)
from wmr_adrc.realtime.command import Command
from wmr_adrc.realtime.inputs import NOT_RESET, as_pose, as_real, as_wheel_speeds, check_option, input_error
from wmr_adrc.realtime.sample import (
    FLAG_GATED,
    FLAG_OFF_RATE,
    FLAG_STOPPING,
    MEASUREMENT_LIMIT,
    RC_NOT_READY,
    RC_REINIT,
    reference_at_py,
    reference_table,
    rt_update,
)
from wmr_adrc.settings import ControllerSettings, Scenario
from wmr_adrc.simulation.setup import (
    InitialCondition,
    check_start_speed,
    controller_params,
    controller_state,
    observers,
)

BAD_INPUT_POLICIES = ("raise", "hold")

#: default bound on a hold [s] before the command ramps to a stop
HOLD_TIMEOUT = 0.2
#: default largest interval between samples [s] taken as the same run (beyond: refused, or re-init)
MAX_GAP = 0.5
#: default relative tolerance on the interval between samples before it is flagged off_rate
RATE_TOLERANCE = 0.5


def _with_observer(settings, form, half_gain):
    """The settings with ``observer.form`` / ``observer.half_gain`` overridden (validated again)."""
    changes = {k: v for k, v in (("form", form), ("half_gain", half_gain)) if v is not None}
    return dataclasses.replace(settings, observer=dataclasses.replace(settings.observer, **changes))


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
        hold_timeout = check_option("hold_timeout", hold_timeout, allow_zero=True)
        max_gap = check_option("max_gap", max_gap)
        rate_tolerance = check_option("rate_tolerance", rate_tolerance)
        gate = check_option("gate", gate, allow_none=True)
        stop_acc = check_option("stop_wheel_accel", stop_wheel_accel, allow_none=True)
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
    def reset(self, pose: Sequence[float], v0: float, w0: float = 0.0) -> None:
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
            x, y, th = as_pose(pose)
            v0, w0 = as_real(v0), as_real(w0)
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
        V["out"][OUT.have_pose] = 0.0  # no slip check across a re-initialisation
        st = V["st"]
        st[ST_TPREV] = -math.inf
        st[ST_THETA] = th
        st[ST_AHEAD] = math.nan
        st[ST_RUN] = 0.0
        st[ST_STOP] = 0.0
        st[ST_GATE_RUN] = 0.0

    def update(self, t: float, measured_pose: Sequence[float], wheel_speeds: Sequence[float] | None = None) -> Command:
        """One sample: timestamp ``t`` [s] and measured ``(x [m], y [m], theta [rad])`` -> :class:`Command`.

        ``wheel_speeds``: optional encoder reading ``(omega_r, omega_l)`` [rad/s], each
        wheel's mean speed over the sample that just ended (counts / T); a NaN (or
        non-finite) entry means no reading this sample. With it FBTC and FSMC take their
        nominal velocity from odometry ``r (omega_r + omega_l) / 2`` and the slip
        detection compares the measured motion with the wheels' (see docs/realtime.md).

        Raises a :class:`~wmr_adrc.errors.MeasurementError` subclass on bad input under
        the ``"raise"`` policy (state unchanged); returns the held command with
        ``degraded=True`` under ``"hold"``. Never returns a non-finite command. Raises
        :class:`~wmr_adrc.errors.NotResetError` (both policies) before :meth:`reset`.
        """
        try:
            mx, my, mth = as_pose(measured_pose)
            tf = t if type(t) is float else as_real(t)  # a float passes as it is (as_real's fast path, inlined)
            wr, wl = (math.nan, math.nan) if wheel_speeds is None else as_wheel_speeds(wheel_speeds)
        except (TypeError, ValueError, OverflowError) as exc:
            return self._bad_format(t, exc)
        r = rt_update(self._buf, self._table, tf, mx, my, mth, wr, wl)
        if r[0] != 0.0:
            return self._bad(r, tf, mx, my, mth, wr, wl)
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
            False,
            r[10] != 0.0,
        )

    def _bad(self, r, t, mx=math.nan, my=math.nan, mth=math.nan, wr=math.nan, wl=math.nan) -> Command:
        code = int(r[0])
        if code == RC_NOT_READY:
            raise NotResetError(NOT_RESET)
        if code == RC_REINIT:  # a real gap, a timed-out hold or a relocalisation: start again from this pose
            self._init_state(mx, my, mth, float(self._view["cs"][0]))
            r = rt_update(self._buf, self._table, t, mx, my, mth, wr, wl)
            if r[0] != 0.0:
                return self._bad(r, t)
            return Command(
                t, r[2], r[3], r[4], r[5], r[6], r[7], r[8] != 0.0, False, False, False, False, True, r[10] != 0.0
            )
        if r[1] == 0.0:
            raise input_error(code, t)
        self.degraded = True
        f = int(r[9])
        return Command(t, r[2], r[3], r[4], r[5], r[6], r[7], False, True, False, f & FLAG_STOPPING != 0)

    def _bad_format(self, t, exc) -> Command:
        if self._view["st"][ST_READY] == 0.0:
            raise NotResetError(NOT_RESET)
        if self.on_bad_input == "raise":
            raise MeasurementShapeError(
                f"update: measured pose must be three real numbers (x, y, theta) and t a real number: {exc}"
            ) from None
        try:
            tf = as_real(t)
        except (TypeError, ValueError, OverflowError):
            tf = math.nan  # a hold that does not advance time
        r = rt_update(self._buf, self._table, tf, math.nan, math.nan, math.nan, math.nan, math.nan)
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
        reference_at_py(self._table, self.sample_time, float(t), out)
        return out
