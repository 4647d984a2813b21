"""Composable time signals for the external disturbances Delta_x(t), Delta_y(t) of (24).

A signal is ``offset + slope * t + sum_k amplitude_k * sin(frequency_k * t + phase_k)``.
The wind (60) is ``Signal(offset=1.5, sinusoids=[(2.5, 4.0, 0.0)])``.

Compiled code sees a signal as a packed float64 array
``[offset, slope, n, a_1, f_1, p_1, ..., a_n, f_n, p_n]``: the header :data:`SIG`, then n
sinusoids of layout :data:`SIN` (sinusoid k's field f at ``len(SIG) + len(SIN) k + f``;
the count n is an integer, exact in the float vector).
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field

import numpy as np
from numpy.typing import ArrayLike

from wmr_adrc.errors import ConfigError
from wmr_adrc.jit import layout, njit
from wmr_adrc.validation import number

#: Header of a packed signal, then ``count`` sinusoids of layout SIN.
SIG = layout("SIG", "offset slope count")
SIN = layout("SIN", "amplitude frequency phase")


@njit(cache=True, error_model="numpy")
def sinusoid(sig: np.ndarray, k: int) -> tuple[float, float, float]:
    """``(amplitude, frequency, phase)`` of sinusoid k of a packed signal."""
    j = len(SIG) + len(SIN) * k
    return sig[j + SIN.amplitude], sig[j + SIN.frequency], sig[j + SIN.phase]


@njit(cache=True, inline="always")
def signal_value(sig: np.ndarray, t: float) -> float:
    """Value of a packed signal at time t."""
    out = sig[SIG.offset] + sig[SIG.slope] * t
    for k in range(int(sig[SIG.count])):
        a, f, p = sinusoid(sig, k)
        out += a * np.sin(f * t + p)
    return out


@njit(cache=True, inline="always")
def signal_rate(sig: np.ndarray, t: float) -> float:
    """Time derivative of a packed signal at time t."""
    out = sig[SIG.slope]
    for k in range(int(sig[SIG.count])):
        a, f, p = sinusoid(sig, k)
        out += a * f * np.cos(f * t + p)
    return out


# ---- disturbance table (the signals as the compiled kernel reads them)
# The disturbances are functions of time only, evaluated at the same times in every
# run: sample starts t_k = k T and the RK4 stage times t_k + j dt + {dt/2, dt}. Their
# sines (and the cosines at t_k, for the rates) are tabulated once per distinct set of
# (frequency, phase), shape (rows, N, dt_width(n_sub)), rows = the x sinusoids then the
# y sinusoids, and shared by every run that differs only in amplitudes, offsets, slopes,
# slip, gains, initial state... The table holds exactly the values signal_value /
# signal_rate compute (same expressions, same times), so the results are bit for bit
# those of evaluating the signals in the loop, without the sin() calls there.
#: Disturbance table columns: ``DT`` at the sample start t_k, then per plant substep j the
#: sines at the RK4 stage times: ``dt_stage(j)`` at t_k + j dt + dt/2, ``dt_stage(j) + 1``
#: at t_k + j dt + dt.
DT = layout(
    "DT",
    """
    sin0    # sin(f t_k + p)
    cos0    # cos(f t_k + p)
""",
)


@njit(cache=True, inline="always")
def dt_stage(j: int) -> int:
    """Column of substep j's mid-step sine (its end-of-step sine is the next column)."""
    return len(DT) + 2 * j


def dt_width(n_sub: int) -> int:
    """Columns of the disturbance table for ``n_sub`` plant steps per controller sample."""
    return dt_stage(int(n_sub))


@njit(cache=True, nogil=True)
def fill_disturbance_table(
    sigx: np.ndarray, sigy: np.ndarray, N: int, n_sub: int, dt: float, T: float, tab: np.ndarray
) -> None:
    """Fill ``tab`` (float64[nx + ny, >= N, >= dt_width(n_sub)]) for the packed signals."""
    nx = int(sigx[SIG.count])
    ny = int(sigy[SIG.count])
    hh = 0.5 * dt
    for r in range(nx + ny):
        if r < nx:
            _, f, p = sinusoid(sigx, r)
        else:
            _, f, p = sinusoid(sigy, r - nx)
        for k in range(N):
            t = k * T
            tab[r, k, DT.sin0] = np.sin(f * t + p)
            tab[r, k, DT.cos0] = np.cos(f * t + p)
            for j in range(n_sub):
                tj = t + j * dt
                tab[r, k, dt_stage(j)] = np.sin(f * (tj + hh) + p)
                tab[r, k, dt_stage(j) + 1] = np.sin(f * (tj + dt) + p)


def disturbance_table(sigx: np.ndarray, sigy: np.ndarray, N: int, n_sub: int, dt: float, T: float) -> np.ndarray:
    """The disturbance table of one run (see :func:`fill_disturbance_table`)."""
    tab = np.empty((int(sigx[SIG.count]) + int(sigy[SIG.count]), int(N), dt_width(n_sub)))
    fill_disturbance_table(sigx, sigy, int(N), int(n_sub), float(dt), float(T), tab)
    return tab


@njit(cache=True, inline="always")
def table_value(sig: np.ndarray, tab: np.ndarray, row0: int, k: int, col: int, t: float) -> float:
    """signal_value(sig, t) with the sines read from ``tab[row0 + i, k, col]``."""
    out = sig[SIG.offset] + sig[SIG.slope] * t
    for i in range(int(sig[SIG.count])):
        a, _, _ = sinusoid(sig, i)
        out += a * tab[row0 + i, k, col]
    return out


@njit(cache=True, inline="always")
def table_rate(sig: np.ndarray, tab: np.ndarray, row0: int, k: int) -> float:
    """signal_rate(sig, t_k) with the cosines read from the table."""
    out = sig[SIG.slope]
    for i in range(int(sig[SIG.count])):
        a, f, _ = sinusoid(sig, i)
        out += a * f * tab[row0 + i, k, DT.cos0]
    return out


#: a signal's sinusoid keys, as in a ``[disturbance.x]`` table and Signal's keywords
SINUSOID_KEYS = ("amplitude", "frequency", "phase")


def sinusoids_of(
    key: str, amplitude: ArrayLike = 0.0, frequency: ArrayLike = 0.0, phase: ArrayLike = 0.0
) -> tuple[tuple[float, float, float], ...]:
    """``(amplitude, frequency, phase)`` triples from the three keys, each a number or a list.

    A lone number goes with every element of the other lists; lists must have equal
    lengths; zero-amplitude sinusoids are dropped. ConfigError naming ``key.<name>``.
    """
    parts = []
    for k, v in zip(SINUSOID_KEYS, (amplitude, frequency, phase), strict=True):
        if isinstance(v, list | tuple | np.ndarray):
            parts.append([number(f"{key}.{k}[{i}]", x) for i, x in enumerate(v)])
        else:
            parts.append([number(f"{key}.{k}", v)])
    n = max(map(len, parts))
    for j, p in enumerate(parts):
        if len(p) == 1 and n > 1:  # a lone number goes with every element of the other lists
            parts[j] = p * n
        elif len(p) != n:
            raise ConfigError(f"{key}.{SINUSOID_KEYS[j]}: has {len(p)} values, the other sinusoid lists have {n}")
    return tuple(s for s in zip(*parts, strict=True) if s[0] != 0.0)


@dataclass(frozen=True, init=False)
class Signal:
    """``offset + slope t + sum amplitude sin(frequency t + phase)``.

    Parameters
    ----------
    offset : float
        Constant part [m/s].
    slope : float
        Linear drift [m/s^2] (a ramp disturbance).
    sinusoids : tuple of (amplitude [m/s], frequency [rad/s], phase [rad])
    amplitude, frequency, phase : float or list of float, keyword only
        The ``[disturbance.x]`` keys: the sinusoids as three numbers or equal-length
        lists (a lone number goes with every element of the others), instead of
        ``sinusoids``. ``phase`` is in radians, as in the TOML table.

    Examples
    --------
    >>> Signal(offset=1.5, amplitude=2.5, frequency=4.0) == Signal(offset=1.5, sinusoids=[(2.5, 4.0, 0.0)])
    True
    """

    offset: float = 0.0
    slope: float = 0.0
    sinusoids: tuple[tuple[float, float, float], ...] = field(default_factory=tuple)

    def __init__(
        self,
        offset: float = 0.0,
        slope: float = 0.0,
        sinusoids=(),
        *,
        amplitude=None,
        frequency=None,
        phase=None,
        **unknown,
    ):
        for k in unknown:
            allowed = ", ".join(("offset", "slope", "sinusoids", *SINUSOID_KEYS))
            raise ConfigError(f"disturbance.{k}: unknown key (allowed: {allowed})")
        given = {k: v for k, v in zip(SINUSOID_KEYS, (amplitude, frequency, phase), strict=True) if v is not None}
        if given:
            if len(sinusoids):
                raise ConfigError(
                    f"disturbance: give sinusoids or {', '.join(given)}, not both (they are the same sinusoids)"
                )
            sinusoids = sinusoids_of("disturbance", **given)
        object.__setattr__(self, "offset", offset)
        object.__setattr__(self, "slope", slope)
        object.__setattr__(self, "sinusoids", sinusoids)
        self.__post_init__()

    def __post_init__(self):
        vals = [self.offset, self.slope]
        try:
            for s in self.sinusoids:
                if len(s) != 3:
                    break
                vals += s
            else:
                vals = list(map(float, vals))
        except (TypeError, ValueError):
            raise ConfigError("disturbance: all values must be numbers") from None
        if len(vals) != 2 + 3 * len(self.sinusoids):
            raise ConfigError("disturbance: each sinusoid is (amplitude, frequency, phase)")
        if not all(map(math.isfinite, vals)):
            raise ConfigError("disturbance: all values must be finite")
        object.__setattr__(self, "offset", vals[0])
        object.__setattr__(self, "slope", vals[1])
        object.__setattr__(self, "sinusoids", tuple(zip(vals[2::3], vals[3::3], vals[4::3], strict=True)))

    def pack(self) -> np.ndarray:
        """Packed float64 array for the compiled kernels."""
        out = np.zeros(len(SIG) + len(SIN) * len(self.sinusoids))
        out[SIG.offset] = self.offset
        out[SIG.slope] = self.slope
        out[SIG.count] = len(self.sinusoids)
        for k, (a, f, p) in enumerate(self.sinusoids):
            j = len(SIG) + len(SIN) * k
            out[j + SIN.amplitude], out[j + SIN.frequency], out[j + SIN.phase] = a, f, p
        return out

    def __call__(self, t):
        """Value at times t (scalar or array)."""
        return _vec(signal_value, self.pack(), t)

    def rate(self, t: ArrayLike) -> np.ndarray:
        """Time derivative at times t."""
        return _vec(signal_rate, self.pack(), t)


def _vec(fn, sig, t):
    tt = np.asarray(t, dtype=float)
    out = np.array([fn(sig, float(x)) for x in tt.ravel()]).reshape(tt.shape)
    return float(out) if out.ndim == 0 else out


#: The wind of Section 5, eq. (60): 1.5 + 2.5 sin(4 t) [m/s] on both axes.
WIND_60 = Signal(offset=1.5, sinusoids=((2.5, 4.0, 0.0),))
