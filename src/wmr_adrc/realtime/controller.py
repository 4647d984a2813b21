"""The real-time controller object: ``reset(pose, v0)``, then ``update(t, pose) -> Command``.

One compiled entry point, :func:`rt_update`, does a whole sample: input checks,
reference at t, :func:`~wmr_adrc.controllers.laws.controller_step` (law, regularised
B_r^-1, actuator stage, ESO) and the bad-input policy. Its state lives in ONE float64
buffer (header of offsets, then cp, cs, observer recursion, scratch, output, policy
state), so a call from Python passes two arrays and four floats: numba's per-argument
dispatch cost is what dominates a few-microsecond call.

Bad input (``on_bad_input``):

``"raise"`` (default)
    a :class:`~wmr_adrc.errors.MeasurementError` subclass is raised and the controller
    state is left exactly as it was: :class:`~wmr_adrc.errors.NonFiniteMeasurementError`,
    :class:`~wmr_adrc.errors.StaleTimestampError`,
    :class:`~wmr_adrc.errors.MeasurementShapeError`,
    :class:`~wmr_adrc.errors.NonFiniteCommandError`.
``"hold"``
    the last safe command is returned with ``degraded=True``: the speed v is held
    (``accel = 0``), w is held; the controller is flagged (:attr:`RealtimeController.degraded`).
    If time advanced (a bad pose with a good timestamp) the ESO is propagated open loop
    with the held command (its innovation set to zero, ``y = C z``), so the estimates do
    not go stale; a timestamp that does not advance changes no state. A held command
    stays within the actuator limits (it is the end point of the previous limited one).

Never returns NaN or inf: a measurement that would make the command non-finite rolls
the state back and is treated as bad input.
"""

from __future__ import annotations

import dataclasses
import math
import numbers
from typing import NamedTuple

import numpy as np

from wmr_adrc.controllers.laws import (
    CP_B,
    CP_R,
    CP_SIZE,
    CP_T,
    OUT_SAT,
    OUT_SIZE,
    OUT_U1,
    OUT_U2,
    OUT_V,
    OUT_VNEXT,
    OUT_ZX,
    OUT_ZY,
    controller_step,
)
from wmr_adrc.errors import (
    ConfigError,
    MeasurementShapeError,
    NonFiniteCommandError,
    NonFiniteMeasurementError,
    StaleTimestampError,
)
from wmr_adrc.flatness.transform import apply_decoupling_cs
from wmr_adrc.jit import njit
from wmr_adrc.observers.eso import observer_update

BAD_INPUT_POLICIES = ("raise", "hold")

#: measured |x|, |y| [m] or |theta| [rad] at or beyond this is treated like a non-finite value
MEASUREMENT_LIMIT = 1.0e6

# result codes of rt_update
RC_OK, RC_MEASUREMENT, RC_TIMESTAMP, RC_NOT_READY, RC_COMMAND = 0, 1, 2, 3, 4

# buffer header: offsets of the parts (stored as floats)
H_N, H_CP, H_CS, H_P, H_Q, H_PHI, H_GNU, H_GY, H_TAU, H_ZH, H_WORK, H_OUT, H_ST, H_BACK, H_REF = range(15)
H_SIZE = 16
# policy / loop state
ST_TPREV, ST_READY, ST_HOLD, ST_THETA, ST_HELD = range(5)
ST_SIZE = 8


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
    degraded : bool    bad input: this is the held last safe command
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
def _result(code, held, cp, out):
    v = out[OUT_V]
    w = out[OUT_U2]
    r = cp[CP_R]
    b = cp[CP_B]
    return (float(code), held, v, w, (v + b * w) / r, (v - b * w) / r, out[OUT_U1], out[OUT_VNEXT], out[OUT_SAT])


@njit(cache=True)
def rt_update(buf, table, t, mx, my, mth):
    """One real-time sample on the packed state ``buf``. Returns a tuple of 9 floats.

    ``(code, held, v, w, omega_r, omega_l, u1, v_next, saturated)``; code 0 is a normal
    sample, otherwise the RC_* reason (with ``held = 1`` under the hold policy, or the
    state untouched under the raise policy).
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
        return _result(RC_NOT_READY, 0.0, cp, out)
    hold = st[ST_HOLD] != 0.0
    code = RC_OK
    if not (t > st[ST_TPREV] and abs(t) < np.inf):  # also refuses NaN
        code = RC_TIMESTAMP
    elif not (abs(mx) < MEASUREMENT_LIMIT and abs(my) < MEASUREMENT_LIMIT and abs(mth) < MEASUREMENT_LIMIT):
        code = RC_MEASUREMENT
    if code == RC_OK:
        ncs = 1 + 2 * n
        for i in range(ncs):
            back[i] = cs[i]
        for i in range(OUT_SIZE):
            back[ncs + i] = out[i]
        reference_at(table, cp[CP_T], t, ref)
        controller_step(cp, cs, mx, my, mth, ref, P, q, Phi, gnu, gy, tau, zh, work, out)
        ok = np.isfinite(out[OUT_U1]) and np.isfinite(out[OUT_U2]) and np.isfinite(out[OUT_V])
        for i in range(ncs):
            ok = ok and np.isfinite(cs[i])
        for i in range(OUT_ZX, OUT_ZY + 3):
            ok = ok and np.isfinite(out[i])
        if ok:
            st[ST_TPREV] = t
            st[ST_THETA] = mth
            return _result(RC_OK, 0.0, cp, out)
        for i in range(ncs):  # roll back: this sample never happened
            cs[i] = back[i]
        for i in range(OUT_SIZE):
            out[i] = back[ncs + i]
        code = RC_COMMAND
    if not hold:
        return _result(code, 0.0, cp, out)
    # ---- hold the last safe command: v held (u1 = 0), w held
    v = cs[0]
    w = out[OUT_U2]
    if code != RC_TIMESTAMP:
        # time advanced: propagate the ESO open loop with the held command, y = C z
        c = np.cos(st[ST_THETA])
        s = np.sin(st[ST_THETA])
        a1, a2 = apply_decoupling_cs(c, s, v, 0.0, w)
        observer_update(Phi, gnu, gy, 0, cs, 1, a1, cs[1], work)
        observer_update(Phi, gnu, gy, 1, cs, 1 + n, a2, cs[1 + n], work)
        st[ST_TPREV] = t
    out[OUT_V] = v
    out[OUT_VNEXT] = v
    out[OUT_U1] = 0.0
    out[OUT_SAT] = 0.0
    st[ST_HELD] += 1.0
    return _result(code, 1.0, cp, out)


# ----------------------------------------------------------------- Python object
def reference_table(scenario) -> np.ndarray:
    """Reference at every controller sample, shape (N, 8): x, y and derivatives to order 3."""
    t = np.arange(scenario.n_samples) * scenario.sample_time
    d = scenario.reference.derivatives(t, 3)  # (4, 2, N)
    return np.ascontiguousarray(d.transpose(2, 0, 1).reshape(t.size, 8))


def _with_observer(scenario, form, half_gain):
    """The scenario with ``observer.form`` / ``observer.half_gain`` overridden (validated again)."""
    changes = {k: v for k, v in (("form", form), ("half_gain", half_gain)) if v is not None}
    return scenario.replace(observer=dataclasses.replace(scenario.observer, **changes))


_FAST = frozenset((float, int, np.float64))
_ERRORS = {
    RC_MEASUREMENT: NonFiniteMeasurementError,
    RC_TIMESTAMP: StaleTimestampError,
    RC_COMMAND: NonFiniteCommandError,
}
_MESSAGES = {
    RC_MEASUREMENT: "measured pose is not finite or beyond |value| < 1e6",
    RC_TIMESTAMP: "timestamp is not finite or does not advance",
    RC_COMMAND: "the measurement drives the command to a non-finite value",
}


def _real(x) -> float:
    """``float(x)`` for a real number; anything else (str, bool, array, complex) raises TypeError."""
    if type(x) in _FAST:
        return float(x)
    if isinstance(x, numbers.Real) and not isinstance(x, bool | np.bool_):
        return float(x)
    raise TypeError(f"not a real number: {x!r}")


class RealtimeController:
    """A tracking controller for a real loop: ``reset(pose, v0)``, then ``update(t, pose)``.

    Parameters
    ----------
    scenario : Scenario
        Gains, sample time, observer, actuator limits, robot geometry and reference:
        the same configuration the simulator runs.
    controller : {"fbadrc", "fsmc", "fbtc"}
    form : {"current", "predictive", "euler"}, optional
        Overrides ``observer.form`` (Euler is refused where observer_bandwidth *
        sample_time >= 2).
    half_gain : bool, optional
        Overrides ``observer.half_gain``.
    on_bad_input : {"raise", "hold"}
        Policy for a non-finite, implausible or wrongly shaped measurement or a
        timestamp that does not advance (module docstring).

    Notes
    -----
    ``update`` must be called once per ``scenario.sample_time``: the ESO and the speed
    integrator are discretised for that period. ``t`` is simulated or robot time (never
    read from a wall clock here); it selects the reference and must increase.

    Examples
    --------
    >>> from wmr_adrc.scenario import load_scenario
    >>> ctl = RealtimeController(load_scenario("paper"), "fbadrc")
    >>> ctl.reset((1.0, 1.0, 0.785), 0.6)
    >>> cmd = ctl.update(0.0, (1.0, 1.0, 0.785))
    >>> bool(abs(cmd.v - 0.6) < 1e-12)
    True
    """

    def __init__(self, scenario, controller: str = "fbadrc", *, form: str | None = None,
                 half_gain: bool | None = None, on_bad_input: str = "raise"):  # fmt: skip
        from wmr_adrc.simulation.setup import controller_params, observers

        if on_bad_input not in BAD_INPUT_POLICIES:
            raise ConfigError(f"on_bad_input: must be one of {', '.join(BAD_INPUT_POLICIES)}, got {on_bad_input!r}")
        if form is not None or half_gain is not None:
            scenario = _with_observer(scenario, form, half_gain)
        self.scenario = scenario
        self.controller = controller
        self.on_bad_input = on_bad_input
        self.sample_time = scenario.sample_time
        cp = controller_params(scenario, controller)
        self.obs = observers(scenario)
        n = self.obs.order
        parts = [("cp", cp), ("cs", np.zeros(1 + 2 * n))]
        parts += list(zip(("P", "q", "Phi", "gnu", "gy", "tau"), (a.ravel() for a in self.obs.as_tuple())))
        parts += [("zh", np.zeros(n)), ("work", np.zeros(n)), ("out", np.zeros(OUT_SIZE)), ("st", np.zeros(ST_SIZE)),
                  ("back", np.zeros(1 + 2 * n + OUT_SIZE)), ("ref", np.zeros(6))]  # fmt: skip
        heads = (H_CP, H_CS, H_P, H_Q, H_PHI, H_GNU, H_GY, H_TAU, H_ZH, H_WORK, H_OUT, H_ST, H_BACK, H_REF)
        size = H_SIZE + sum(a.size for _, a in parts)
        self._buf = buf = np.zeros(size)
        buf[H_N] = n
        off = H_SIZE
        self._view = {}
        for h, (name, a) in zip(heads, parts):
            buf[h] = off
            buf[off : off + a.size] = a
            self._view[name] = buf[off : off + a.size]
            off += a.size
        self._view["st"][ST_HOLD] = 1.0 if on_bad_input == "hold" else 0.0
        self._table = reference_table(scenario)
        self._t_last = math.nan
        self.degraded = False
        self._last = None

    # ------------------------------------------------------------- lifecycle
    def reset(self, pose, v0: float, w0: float = 0.0) -> None:
        """Start at the measured ``pose = (x [m], y [m], theta [rad])``, moving at ``v0`` [m/s], ``w0`` [rad/s].

        Bumpless start: the ESO starts at the measured position, the velocity
        ``v0 (cos theta, sin theta)`` and zero disturbance; the speed integrator (13) at
        v0; the actuator stage's rate limit from the command ``(v0, w0)`` already applied.
        Clears :attr:`degraded`.
        """
        from wmr_adrc.simulation.setup import InitialCondition, check_start_speed, controller_state

        try:
            x, y, th = (_real(a) for a in pose)
            v0, w0 = _real(v0), _real(w0)
        except (TypeError, ValueError, OverflowError) as exc:
            raise MeasurementShapeError(f"reset: pose must be three real numbers (x, y, theta): {exc}") from None
        if not all(math.isfinite(a) and abs(a) < MEASUREMENT_LIMIT for a in (x, y, th, v0, w0)):
            raise NonFiniteMeasurementError("reset: pose, v0 and w0 must be finite and |value| < 1e6")
        check_start_speed(self.scenario, v0, "reset: v0")
        a = self.scenario.actuator
        rb = self.scenario.robot
        w_bound = math.inf if a.max_w is None else a.max_w
        if a.max_wheel_speed is not None:
            w_bound = min(w_bound, (a.max_wheel_speed * rb.wheel_radius - abs(v0)) / rb.half_track)
        if abs(w0) > w_bound:
            raise ConfigError(f"reset: w0: |w0| = {abs(w0):g} rad/s exceeds the actuator limit {w_bound:g} at v0")
        V = self._view
        V["cs"][:] = controller_state(InitialCondition(x, y, th, v0), self.obs)
        V["out"][:] = 0.0
        V["out"][OUT_V] = v0
        V["out"][OUT_VNEXT] = v0
        V["out"][OUT_U2] = w0
        st = V["st"]
        st[ST_TPREV] = -math.inf
        st[ST_THETA] = th
        st[ST_HELD] = 0.0
        st[ST_READY] = 1.0
        self.degraded = False
        self._last = None

    def update(self, t, measured_pose) -> Command:
        """One sample: timestamp ``t`` [s] and measured ``(x [m], y [m], theta [rad])`` -> :class:`Command`.

        Raises a :class:`~wmr_adrc.errors.MeasurementError` subclass on bad input under
        the ``"raise"`` policy (state unchanged); returns the held command with
        ``degraded=True`` under ``"hold"``. Never returns a non-finite command.
        """
        try:
            if type(measured_pose) is np.ndarray and measured_pose.shape != (3,):
                raise ValueError(f"shape {measured_pose.shape}")
            mx, my, mth = measured_pose
            tf = _real(t)
            r = rt_update(self._buf, self._table, tf, _real(mx), _real(my), _real(mth))
        except (TypeError, ValueError, OverflowError) as exc:
            return self._bad_format(t, exc)
        if r[0] != 0.0:
            return self._bad(r, tf)
        return Command(tf, r[2], r[3], r[4], r[5], r[6], r[7], r[8] != 0.0, False)

    def _bad(self, r, t) -> Command:
        code = int(r[0])
        if code == RC_NOT_READY:
            raise RuntimeError("call reset(pose, v0) before update()")
        if r[1] == 0.0:
            raise _ERRORS[code](f"update(t={t!r}): {_MESSAGES[code]}")
        self.degraded = True
        return Command(t, r[2], r[3], r[4], r[5], r[6], r[7], False, True)

    def _bad_format(self, t, exc) -> Command:
        if self._view["st"][ST_READY] == 0.0:
            raise RuntimeError("call reset(pose, v0) before update()")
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
        return np.array([out[OUT_ZX : OUT_ZX + 3], out[OUT_ZY : OUT_ZY + 3]])

    @property
    def speed(self) -> float:
        """The dynamic-extension state v [m/s] for the next sample."""
        return float(self._view["cs"][0])

    @property
    def held_samples(self) -> int:
        """Samples answered with a held command since :meth:`reset`."""
        return int(self._view["st"][ST_HELD])

    def reference(self, t: float) -> np.ndarray:
        """The reference row ``[x_d, y_d, x_d', y_d', x_d'', y_d'']`` :meth:`update` uses at t."""
        out = np.zeros(6)
        _reference_at_py(self._table, self.sample_time, float(t), out)
        return out


@njit(cache=True)
def _reference_at_py(table, T, t, out):
    reference_at(table, T, t, out)
