"""Composable time signals for the external disturbances Delta_x(t), Delta_y(t) of (24).

A signal is ``offset + slope * t + sum_k amplitude_k * sin(frequency_k * t + phase_k)``.
The wind (60) is ``Signal(offset=1.5, sinusoids=[(2.5, 4.0, 0.0)])``.

Compiled code sees a signal as a packed float64 array
``[offset, slope, n, a_1, f_1, p_1, ..., a_n, f_n, p_n]``.
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np

from wmr_adrc.errors import ConfigError
from wmr_adrc.jit import njit


@njit(cache=True, inline="always")
def signal_value(sig, t):
    """Value of a packed signal at time t."""
    out = sig[0] + sig[1] * t
    n = int(sig[2])
    for k in range(n):
        j = 3 + 3 * k
        out += sig[j] * np.sin(sig[j + 1] * t + sig[j + 2])
    return out


@njit(cache=True, inline="always")
def signal_rate(sig, t):
    """Time derivative of a packed signal at time t."""
    out = sig[1]
    n = int(sig[2])
    for k in range(n):
        j = 3 + 3 * k
        out += sig[j] * sig[j + 1] * np.cos(sig[j + 1] * t + sig[j + 2])
    return out


@dataclass(frozen=True)
class Signal:
    """``offset + slope t + sum amplitude sin(frequency t + phase)``.

    Parameters
    ----------
    offset : float
        Constant part [m/s].
    slope : float
        Linear drift [m/s^2] (a ramp disturbance).
    sinusoids : tuple of (amplitude [m/s], frequency [rad/s], phase [rad])
    """

    offset: float = 0.0
    slope: float = 0.0
    sinusoids: tuple[tuple[float, float, float], ...] = field(default_factory=tuple)

    def __post_init__(self):
        vals = [self.offset, self.slope] + [x for s in self.sinusoids for x in s]
        if not all(np.isfinite(vals)):
            raise ConfigError("disturbance: all values must be finite")
        if any(len(s) != 3 for s in self.sinusoids):
            raise ConfigError("disturbance: each sinusoid is (amplitude, frequency, phase)")
        object.__setattr__(self, "sinusoids", tuple(tuple(float(x) for x in s) for s in self.sinusoids))

    def pack(self) -> np.ndarray:
        """Packed float64 array for the compiled kernels."""
        out = [float(self.offset), float(self.slope), float(len(self.sinusoids))]
        for s in self.sinusoids:
            out.extend(s)
        return np.asarray(out, dtype=np.float64)

    def __call__(self, t):
        """Value at times t (scalar or array)."""
        return _vec(signal_value, self.pack(), t)

    def rate(self, t):
        """Time derivative at times t."""
        return _vec(signal_rate, self.pack(), t)


def _vec(fn, sig, t):
    tt = np.asarray(t, dtype=float)
    out = np.array([fn(sig, float(x)) for x in tt.ravel()]).reshape(tt.shape)
    return float(out) if out.ndim == 0 else out


#: The wind of Section 5, eq. (60): 1.5 + 2.5 sin(4 t) [m/s] on both axes.
WIND_60 = Signal(offset=1.5, sinusoids=((2.5, 4.0, 0.0),))
