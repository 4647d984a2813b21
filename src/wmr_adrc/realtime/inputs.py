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
    RC_TIMESTAMP: "timestamp is not finite or does not advance",
    RC_AHEAD: "timestamp is more than max_gap ahead of the previous sample (refused; the clock is not moved)",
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


def input_error(code: int, t: object) -> MeasurementError:
    """The error a refused sample at ``t`` with result code ``code`` raises (``"raise"`` policy)."""
    return ERRORS[code](f"update(t={t!r}): {MESSAGES[code]}")
