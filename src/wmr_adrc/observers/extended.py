"""Observers beyond the paper's ESO: higher-order (GPI) and resonant extended states.

The paper's LESO (35) models the lumped disturbance tau of a flat channel as a constant
(``tau' = 0``): it estimates a constant exactly and anything that moves with a lag
(``tau_hat / tau = w_o^3 / (s + w_o)^3`` in continuous time). An *internal-model*
extended state observer instead models tau as the output of an autonomous linear system
whose characteristic polynomial ``p_d(s)`` contains the modes tau is made of:

- ``kind = "gpi"`` (generalised proportional-integral observer): tau is a polynomial in t
  of degree d, ``p_d(s) = s^(d+1)`` (``tau^(d+1) = 0``). d = 0 is the paper's LESO.
- ``kind = "resonant"``: tau is an offset (or a polynomial of degree d) plus sinusoids of
  known frequencies w_k, ``p_d(s) = s^(d+1) prod_k (s^2 + w_k^2)``.

With m = deg p_d the state is ``z = [alpha, alpha', tau, tau', ..., tau^(m-1)]``
(n = m + 2), in which the model is an integrator chain whose last row carries the
coefficients of p_d:

    alpha'' = nu + tau,   tau^(m) = -(a_0 tau + a_1 tau' + ... + a_(m-1) tau^(m-1))

Any estimate error that the disturbance generator can produce decays to zero, so the
estimate of a disturbance in the model's class has zero steady-state error (the
internal-model principle).

Discretisation: exact zero-order hold of this model (``Ad = exp(A T)``), then all n
eigenvalues of the estimation error placed at ``beta = exp(-w_o T)`` (the pole map
``z = exp(s T)`` of n continuous poles at -w_o), in the ``current`` or ``predictive``
form of :mod:`wmr_adrc.observers.eso`. Both steps run in time-scaled coordinates
``z~_i = T^i z_i`` (i = 0, 1, 2, ...), where the chain is T-free and the coefficients of
p_d become ``a_j T^(m-j)``: at T = 1 ms the unscaled observability matrix has a condition
number beyond 1e20, the scaled one stays O(1)-O(1e3).

The result is a :class:`~wmr_adrc.observers.eso.DiscreteObserver`: the same recursion
``(P, q, Phi, g_nu, g_y, tau_out)`` with n states that the compiled laws run, so FBADRC
uses these observers unchanged.
"""

from __future__ import annotations

import dataclasses
import functools
import math
from collections.abc import Sequence
from typing import Protocol

import numpy as np
from scipy.linalg import expm

from wmr_adrc.errors import ConfigError
from wmr_adrc.observers.eso import DiscreteObserver, ackermann_gain, design_eso
from wmr_adrc.validation import number

_UNOBSERVABLE = (
    "observer.frequency: the disturbance model is not observable at this sample time "
    "(condition number {cond:.3g}); a resonant frequency w with w * sample_time near a multiple of pi?"
)

#: ``[observer] kind`` values.
OBSERVER_KINDS = ("leso", "gpi", "resonant")


def disturbance_polynomial(degree: int = 0, frequencies: Sequence[float] = ()) -> np.ndarray:
    """Monic ``p_d(s) = s^(degree+1) prod_k (s^2 + w_k^2)``, coefficients in descending powers.

    Parameters
    ----------
    degree : int
        Degree of the polynomial part of the disturbance model (0: a constant).
    frequencies : sequence of float
        Resonant frequencies w_k [rad/s] (> 0, distinct).
    """
    p: np.ndarray = np.zeros(degree + 2)
    p[0] = 1.0  # s^(degree+1)
    for w in frequencies:
        p = np.polymul(p, [1.0, 0.0, w * w])
    return p


def internal_model_matrices(
    degree: int = 0, frequencies: Sequence[float] = ()
) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
    """Continuous model ``(A, B, C, tau_out)`` of a flat channel with the disturbance model.

    Returns
    -------
    A : ndarray, shape (n, n)
    B, C, tau_out : ndarray, shape (n,)
        nu enters alpha' (B = e_1), y = alpha (C = e_0), tau = z_2 (tau_out = e_2).
    """
    p = disturbance_polynomial(degree, frequencies)
    m = p.size - 1
    n = m + 2
    A = np.eye(n, k=1)
    A[n - 1, 2:] = -p[::-1][:m]  # tau^(m) = -sum_j a_j tau^(j)
    B = np.zeros(n)
    B[1] = 1.0
    C = np.zeros(n)
    C[0] = 1.0
    tau_out = np.zeros(n)
    tau_out[2] = 1.0
    return A, B, C, tau_out


def _scaled_zoh(degree: int, frequencies, T: float):
    """ZOH of the model in scaled coordinates ``z~ = D z``, ``D = diag(T^i)``: ``(Ad~, Bd~)``."""
    A, B, _, _ = internal_model_matrices(degree, frequencies)
    n = A.shape[0]
    Ds = np.array([T**i for i in range(n)])
    # z~' over normalised time s = t / T:  dz~/ds = (T D A D^-1) z~ + (T D B) nu
    As = (Ds[:, None] * A / Ds[None, :]) * T
    Bs = Ds * B * T
    M = np.zeros((n + 1, n + 1))
    M[:n, :n] = As
    M[:n, n] = Bs
    E = expm(M)
    return E[:n, :n], E[:n, n], Ds


def design_internal_model(
    bandwidth: float, sample_time: float, form: str = "current", degree: int = 0, frequencies: Sequence[float] = ()
) -> DiscreteObserver:
    """Sampled internal-model ESO: exact ZOH of the model, all poles at exp(-w_o T).

    Parameters
    ----------
    bandwidth : float
        w_o [rad/s]; the n estimation-error eigenvalues are ``exp(-w_o T)``.
    sample_time : float
        T [s].
    form : {"current", "predictive"}
        As in :func:`wmr_adrc.observers.eso.design_eso` (euler is refused: it has no
        exact pole map).
    degree : int
        Polynomial degree of the disturbance model.
    frequencies : sequence of float
        Resonant frequencies [rad/s].

    Returns
    -------
    DiscreteObserver
        With ``n = degree + 3 + 2 len(frequencies)`` states.
    """
    number("gains.observer_bandwidth", bandwidth, positive=True)
    if not (np.isfinite(sample_time) and sample_time > 0):
        raise ConfigError(f"sample_time: must be > 0, got {sample_time!r}")
    if form not in ("current", "predictive"):
        raise ConfigError(f"observer.form: kinds gpi and resonant take 'current' or 'predictive', got {form!r}")
    T = float(sample_time)
    Ads, Bds, Ds = _scaled_zoh(degree, frequencies, T)
    n = Ads.shape[0]
    e0 = np.zeros(n)
    e0[0] = 1.0
    current = form == "current"
    Ls = ackermann_gain(Ads, e0 @ Ads if current else e0, np.full(n, math.exp(-bandwidth * T)), _UNOBSERVABLE)
    # back to unscaled coordinates z = D^-1 z~
    Ad = Ads * Ds[None, :] / Ds[:, None]
    Bd = Bds / Ds
    L = Ls / Ds
    _, _, C, tau_out = internal_model_matrices(degree, frequencies)
    I = np.eye(n)
    if current:
        P = I - np.outer(L, C)
        return DiscreteObserver(P, L.copy(), Ad @ P, Bd, Ad @ L, tau_out, form, float(bandwidth), T, L)
    return DiscreteObserver(
        I.copy(), np.zeros(n), Ad - np.outer(L, C), Bd, L.copy(), tau_out, form, float(bandwidth), T, L
    )


def design_observer(
    kind: str,
    bandwidth: float,
    sample_time: float,
    form: str = "current",
    degree: int = 0,
    frequencies: Sequence[float] = (),
    half_gain: bool = False,
) -> DiscreteObserver:
    """The observer of ``[observer] kind``: the paper's LESO, a GPI observer or a resonant ESO.

    ``leso`` is the paper's ESO of :func:`~wmr_adrc.observers.eso.design_eso` (unchanged);
    ``gpi`` and ``resonant`` are :func:`design_internal_model` (``gpi`` with ``form =
    "euler"`` is design_eso's Euler chain with ``n = 3 + degree``). design_eso's gain
    expands ``(Ad - beta I)^n`` into powers of Ad, which loses digits as n grows (at
    T = 1 ms: 2e-10 relative for n = 3, 3e-8 for n = 4, 2e-4 for n = 5);
    design_internal_model forms the product and stays at 1e-14.
    """
    if kind not in OBSERVER_KINDS:
        raise ConfigError(f"observer.kind: must be one of {', '.join(OBSERVER_KINDS)}, got {kind!r}")
    if not isinstance(degree, int) or isinstance(degree, bool) or degree < 0 or degree > 4:
        raise ConfigError(f"observer.degree: must be an integer in 0..4, got {degree!r}")
    freqs = tuple(float(w) for w in frequencies)
    if half_gain and kind != "leso":
        raise ConfigError(f"observer.half_gain: only for kind 'leso', got kind {kind!r}")
    if kind == "leso":
        if degree != 0 or freqs:
            raise ConfigError("observer.kind: 'leso' takes no degree or frequency (use 'gpi' or 'resonant')")
        return design_eso(bandwidth, sample_time, form, 3, half_gain=half_gain)
    if kind == "gpi":
        if degree < 1:
            raise ConfigError(f"observer.degree: kind 'gpi' needs degree >= 1, got {degree}")
        if freqs:
            raise ConfigError("observer.frequency: only for kind 'resonant'")
        if form == "euler":
            return design_eso(bandwidth, sample_time, form, 3 + degree)
        return design_internal_model(bandwidth, sample_time, form, degree)
    if not freqs:
        raise ConfigError("observer.frequency: kind 'resonant' needs at least one frequency [rad/s]")
    if any(not (math.isfinite(w) and w > 0) for w in freqs) or len(set(freqs)) != len(freqs):
        raise ConfigError(f"observer.frequency: must be distinct positive numbers [rad/s], got {list(freqs)!r}")
    if any(w * sample_time >= math.pi for w in freqs):
        raise ConfigError(f"observer.frequency: must be below the Nyquist frequency pi / sample_time, got {freqs!r}")
    return design_internal_model(bandwidth, sample_time, form, degree, freqs)


@functools.lru_cache(maxsize=1024)
def _designed(kind, bandwidth, sample_time, form, degree, frequency, half_gain) -> DiscreteObserver:
    obs = design_observer(kind, bandwidth, sample_time, form, degree, frequency, half_gain)
    for f in dataclasses.fields(obs):  # shared by every caller: make it immutable
        a = getattr(obs, f.name)
        if isinstance(a, np.ndarray):
            a.setflags(write=False)
    return obs


class ObserverSpecLike(Protocol):
    """What :func:`observer_for` reads of a scenario's ``[observer]`` section (settings sit above this layer)."""

    @property
    def kind(self) -> str: ...
    @property
    def form(self) -> str: ...
    @property
    def degree(self) -> int | None: ...  # None: the kind's default, filled in on construction
    @property
    def frequency(self) -> Sequence[float]: ...
    @property
    def half_gain(self) -> bool: ...


def observer_for(spec: ObserverSpecLike, bandwidth: float, sample_time: float) -> DiscreteObserver:
    """The observer of a scenario's :class:`~wmr_adrc.scenario.config.ObserverSpec`.

    Memoised (a design takes milliseconds, a study loads 1e5 variants): the returned
    object's arrays are read-only.
    """
    return _designed(
        spec.kind,
        float(bandwidth),
        float(sample_time),
        spec.form,
        spec.degree,
        tuple(spec.frequency),
        bool(spec.half_gain),
    )


__all__ = [
    "OBSERVER_KINDS",
    "design_internal_model",
    "design_observer",
    "disturbance_polynomial",
    "internal_model_matrices",
    "observer_for",
]
