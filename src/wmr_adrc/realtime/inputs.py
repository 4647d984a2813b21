"""Input checks of the real-time controller on the Python side, and the errors its result codes map to.

:func:`as_real` and :func:`as_pose` take the fast path for the common types (float, int,
numpy float64; tuple, list, shape-(3,) array) and refuse anything that is not a real
number or a pose; :data:`ERRORS` / :data:`MESSAGES` name the
:class:`~wmr_adrc.errors.MeasurementError` subclass and message of each refusing
result code of :func:`~wmr_adrc.realtime.sample.rt_update`.
"""

from __future__ import annotations

import math
import numbers
from collections.abc import Sequence
from typing import Any

import numpy as np

from wmr_adrc.errors import (
    ConfigError,
    MeasurementError,
    NonFiniteCommandError,
    NonFiniteMeasurementError,
    StaleTimestampError,
    TimestampJumpError,
)
from wmr_adrc.realtime.sample import RC_AHEAD, RC_COMMAND, RC_MEASUREMENT, RC_TIMESTAMP

_FAST = frozenset((float, int, np.float64))
ERRORS = {
    RC_MEASUREMENT: NonFiniteMeasurementError,
    RC_TIMESTAMP: StaleTimestampError,
    RC_AHEAD: TimestampJumpError,
    RC_COMMAND: NonFiniteCommandError,
}
MESSAGES = {
    RC_MEASUREMENT: "measured pose is not finite or beyond |value| < 1e6",
    RC_COMMAND: "the measurement drives the command to a non-finite value",
}
NOT_RESET = "call reset(pose, v0) before update()"
_NOT_POSES = (str, bytes, bytearray, memoryview)


def as_real(x: Any) -> float:
    """``float(x)`` for a real number; anything else (str, bool, array, complex) raises TypeError."""
    if type(x) in _FAST:
        return float(x)
    if isinstance(x, numbers.Real) and not isinstance(x, bool | np.bool_):
        return float(x)
    raise TypeError(f"not a real number: {x!r}")


def _check_sequence(p: Any, n: int, names: str, prefix: str) -> None:
    """TypeError/ValueError unless ``p`` is a tuple, a list, a shape-(n,) array or another
    ordered sequence (not a string, bytes, mapping or set); the message starts with ``prefix``."""
    tp = type(p)
    if tp is not tuple and tp is not list:
        if tp is np.ndarray:
            if p.shape != (n,):
                raise ValueError(f"{prefix}shape {p.shape}")
        elif not isinstance(p, Sequence) or isinstance(p, _NOT_POSES):
            raise TypeError(f"{prefix}not a sequence {names}: {type(p).__name__}")


def as_pose(p: Any) -> tuple[float, float, float]:
    """``(x, y, theta)`` as floats from a tuple, list, shape-(3,) array or other sequence; else TypeError/ValueError.

    Refused: strings and bytes (a sequence of characters or small integers), mappings
    and sets (unordered: which element is x?), arrays of any other shape.
    """
    if type(p) is tuple and len(p) == 3:  # the common case, a tuple of floats, without the checks' calls
        x, y, th = p
        if type(x) is float and type(y) is float and type(th) is float:
            return x, y, th
    _check_sequence(p, 3, "(x, y, theta)", "")
    x, y, th = p
    return as_real(x), as_real(y), as_real(th)


def as_wheel_speeds(w: Any) -> tuple[float, float]:
    """``(omega_r, omega_l)`` as floats, NaN for no reading (None, or a non-finite entry); else TypeError/ValueError."""
    if w is None:
        return math.nan, math.nan
    _check_sequence(w, 2, "(omega_r, omega_l)", "wheel_speeds: ")
    if len(w) != 2:
        raise ValueError(f"wheel_speeds: {len(w)} values, not (omega_r, omega_l)")
    wr, wl = as_real(w[0]), as_real(w[1])
    return (wr if math.isfinite(wr) else math.nan), (wl if math.isfinite(wl) else math.nan)


def check_option(name: str, value: float | None, *, allow_none: bool = False, allow_zero: bool = False) -> float:
    if value is None and allow_none:
        return math.inf
    try:
        f = as_real(value)
    except TypeError:
        raise ConfigError(f"{name}: must be a real number, got {value!r}") from None
    if not (f > 0.0 or (allow_zero and f == 0.0)) or math.isnan(f):
        raise ConfigError(f"{name}: must be > 0, got {value!r}")
    return f


def time_hint(t: float, ref: float, name: str, t0: float) -> str:
    """A guess at the time-base mistake behind a refused timestamp ``t`` against ``ref`` (called ``name``).

    " (nanoseconds? ...)" when t / ref is within a factor 10 of 1e9 or 1e-9; " (epoch
    seconds? pass t0 to reset())" when t > 1e8 with reset's ``t0 = 0``; else "".
    """
    if math.isfinite(t) and math.isfinite(ref) and ref != 0.0 and t != 0.0:
        ratio = abs(t / ref)
        if 1e8 < ratio < 1e10 or 1e-10 < ratio < 1e-8:
            return f" (nanoseconds? t / {name} = {t / ref:.3g})"
    if t0 == 0.0 and math.isfinite(t) and t > 1e8:
        return " (epoch seconds? pass t0 to reset())"
    return ""


def _previous(t_prev: float) -> str:
    return f"{t_prev!r}" if t_prev > -math.inf else "none since reset"


def input_error(code: int, t: float, t_prev: float, t0: float, max_gap: float) -> MeasurementError:
    """The error a refused sample at ``t`` with result code ``code`` raises (``"raise"`` policy).

    ``t_prev`` is the previous accepted sample's time on the caller's clock (-inf: none
    since reset), ``t0`` reset's start time: timestamp messages give t, the previous t
    and the bound.
    """
    if code == RC_TIMESTAMP:
        what = "is not finite" if not math.isfinite(t) else "does not advance"
        msg = f"timestamp {what}: t must be finite and > the previous sample's t = {_previous(t_prev)}"
        msg += time_hint(t, t_prev, "previous t", t0)
    elif code == RC_AHEAD:
        msg = (
            f"timestamp is {t - t_prev:.6g} s after the previous sample's t = {t_prev!r}, more than "
            f"max_gap = {max_gap:g} s (refused; the clock is not moved){time_hint(t, t_prev, 'previous t', t0)}"
        )
    else:
        msg = MESSAGES[code]
    return ERRORS[code](f"update(t={t!r}): {msg}")
