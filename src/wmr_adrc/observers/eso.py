"""Linear extended state observer (ESO) of one flat channel, (35)-(41), sampled.

Each flat channel (33) is a double integrator ``alpha'' = nu + tau`` whose lumped
disturbance tau is an extra state (35): ``z = [alpha, alpha', tau]``, with

    A = [[0, 1, 0], [0, 0, 1], [0, 0, 0]],  B = [0, 1, 0]^T,  C = [1, 0, 0]   (36)

and the continuous observer (37)-(38) ``z' = A z + B nu + L (y - C z)`` with gains
from the bandwidth w_o (39)-(41): ``L = [3 w_o, 3 w_o^2, w_o^3]``, all observer poles
at ``-w_o``.

The controller is sampled with period T, so the observer runs in discrete time. Every
discrete form is written as one linear recursion, which the compiled kernels implement
once (:func:`observer_estimate`, :func:`observer_update`):

    zhat_k  = P z_k + q y_k                     (estimate used by the controller at t_k)
    z_{k+1} = Phi z_k + g_nu nu_k + g_y y_k     (state carried to the next sample)

Forms (``observer.form``):

``"current"`` (default)
    The model (35) discretised exactly by zero-order hold, ``Ad = exp(A T)``,
    ``Bd = int_0^T exp(A s) ds B``, and a *current* observer (the estimate at t_k
    already uses y_k): prediction ``z_k = Ad zhat_{k-1} + Bd nu_{k-1}``, correction
    ``zhat_k = z_k + Lc (y_k - C z_k)``. Lc puts all eigenvalues of
    ``(I - Lc C) Ad`` at ``beta = exp(-w_o T)``, the exact image of the continuous
    poles, so as T -> 0 it tends to the continuous observer (``Lc / T -> L``).
``"predictive"``
    Same model, estimate from data up to k-1: ``zhat_k = z_k``,
    ``z_{k+1} = Ad z_k + Bd nu_k + Lp (y_k - C z_k)``, eigenvalues of
    ``Ad - Lp C`` at beta.
``"euler"``
    Forward-Euler discretisation of (37): ``z_{k+1} = z_k + T (A z_k + B nu_k + L (y_k - C z_k))``.
    Its eigenvalues are ``1 - w_o T``: unstable for ``w_o T >= 2``, which is refused.

Half-gain tuning (``observer.half_gain``, Herbst and Hempel): for noisy sensors, the
continuous gains are halved, ``L / 2``. Then ``s^n + sum (L_i / 2) s^(n-i)`` =
``((s + w_o)^n + s^n) / 2``, whose roots ``s_k = w_o / (exp(j pi (2k+1)/n) - 1)`` all lie
on ``Re s = -w_o / 2`` (for n = 3: ``-w_o/2`` and ``-w_o/2 +- j w_o sqrt(3)/2``): the
gain on y, hence the high-frequency noise gain of every estimate, is halved (-6 dB)
while the slowest pole moves to w_o / 2 only. Herbst's argument: the halved gains are
the LQR-optimal ones for a prescribed degree of stability. The sampled forms place
their eigenvalues at ``exp(s_k T)``, the exact images of those poles (Euler uses L / 2).

Observer orders other than 3 (a disturbance modelled as a polynomial of higher degree)
use the same recursion with n states; this module designs the paper's n = 3 and the
integrator-chain generalisation.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Protocol

import numpy as np
from numpy.typing import ArrayLike
from scipy.linalg import expm

from wmr_adrc.errors import ConfigError
from wmr_adrc.jit import njit
from wmr_adrc.validation import number

OBSERVER_FORMS = ("current", "predictive", "euler")


class HasOrder(Protocol):
    """What :func:`initial_state` reads of an observer: its number of states."""

    @property
    def order(self) -> int: ...


def chain_matrices(n: int = 3) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """``(A, B, C)`` of (36) for an n-state extended integrator chain (n = 3 is the paper's)."""
    if n < 3:
        raise ConfigError(
            f"observer.order: an extended state observer of a double integrator needs >= 3 states, got {n}"
        )
    A = np.eye(n, k=1)
    B = np.zeros(n)
    B[1] = 1.0
    C = np.zeros(n)
    C[0] = 1.0
    return A, B, C


def continuous_gains(bandwidth: float, n: int = 3) -> np.ndarray:
    """Gains placing all n poles at ``-bandwidth``: (41) ``[3 w, 3 w^2, w^3]`` for n = 3."""
    number("gains.observer_bandwidth", bandwidth, positive=True)
    return np.array([math.comb(n, i + 1) * bandwidth ** (i + 1) for i in range(n)], dtype=float)


def zoh_model(T: float, n: int = 3) -> tuple[np.ndarray, np.ndarray]:
    """Exact zero-order-hold discretisation ``(Ad, Bd)`` of the chain (36) with period T."""
    A, B, _ = chain_matrices(n)
    M = np.zeros((n + 1, n + 1))
    M[:n, :n] = A * T
    M[:n, n] = B * T
    E = expm(M)
    return E[:n, :n], E[:n, n]


def half_gain_poles(bandwidth: float, n: int = 3) -> np.ndarray:
    """Continuous poles of half-gain tuning: roots of ``(s + w_o)^n + s^n``, shape (n,) complex.

    ``s_k = w_o / (exp(j pi (2k + 1) / n) - 1)``, k = 0..n-1, all with real part -w_o / 2.
    """
    number("gains.observer_bandwidth", bandwidth, positive=True)
    phi = np.pi * (2 * np.arange(n) + 1) / n
    return bandwidth / (np.exp(1j * phi) - 1.0)


def ackermann_gain(Ad: np.ndarray, H: np.ndarray, poles: ArrayLike, unobservable: str | None = None) -> np.ndarray:
    """Ackermann's formula: the gain L with ``eig(Ad - L H)`` at ``poles`` (complex, conjugate pairs).

    The one observer-gain design of the package (this module's chain and the internal-model
    observers of :mod:`~wmr_adrc.observers.extended`), run in time-scaled coordinates by its
    callers. ``p(Ad) = prod (Ad - p_i I)`` is formed as a product: expanding it into powers
    of Ad would cancel digits (beta ~ 1 at small T; 2e-4 relative for n = 5 at T = 1 ms).
    ``unobservable``: the ConfigError message when the observability matrix is singular
    (condition number beyond 1e12), followed by that number; None skips the check.
    """
    n = Ad.shape[0]
    O = np.array([H @ np.linalg.matrix_power(Ad, i) for i in range(n)])
    if unobservable is not None:
        cond = np.linalg.cond(O)
        if not np.isfinite(cond) or cond > 1e12:
            raise ConfigError(unobservable.format(cond=cond))
    pA = np.eye(n, dtype=complex)
    for p in np.asarray(poles, dtype=complex):
        pA = pA @ (Ad - p * np.eye(n))
    en = np.zeros(n)
    en[-1] = 1.0
    return np.real(pA) @ np.linalg.solve(O, en)


def _chain_gain_scaled(n: int, beta: float, current: bool, poles=None) -> np.ndarray:
    """Ackermann gain of the n-state chain in time-scaled coordinates ``z~_i = T^i z_i`` (T-free).

    Eigenvalues at ``poles`` (complex, conjugate pairs) if given, else all at ``beta``.
    """
    At = np.array([[1.0 / math.factorial(j - i) if j >= i else 0.0 for j in range(n)] for i in range(n)])
    Ct = np.zeros(n)
    Ct[0] = 1.0
    H = Ct @ At if current else Ct  # current: eig((I - L C) Ad) = eig(Ad - L C Ad)
    return ackermann_gain(At, H, np.full(n, beta) if poles is None else poles)


def current_gain_closed_form(beta: float, T: float) -> np.ndarray:
    """The paper's three-state ESO, current form: its gain ``Lc`` in closed form.

    All three eigenvalues of ``(I - Lc C) Ad`` at ``beta = exp(-w_o T)``, the image of the
    continuous poles -w_o of (39)-(41) (Miklosovic, Radke and Gao; Herbst 2013).
    """
    l1 = 1.0 - beta**3  # corrects the position estimate (37)
    l2 = 1.5 / T * (1.0 - beta) ** 2 * (1.0 + beta)  # the velocity (37)-(38)
    l3 = (1.0 - beta) ** 3 / T**2  # the lumped disturbance tau (35)
    return np.array([l1, l2, l3])


@dataclass(frozen=True)
class DiscreteObserver:
    """A sampled linear observer in the recursion form of this module.

    Attributes
    ----------
    P, Phi : ndarray, shape (n, n)
    q, g_nu, g_y : ndarray, shape (n,)
    tau_out : ndarray, shape (n,)
        ``tau_hat = tau_out @ zhat`` (the lumped-disturbance estimate; ``e_3`` for the LESO).
    form : str
    bandwidth : float
        w_o [rad/s].
    sample_time : float
        T [s].
    gain : ndarray, shape (n,)
        The form's own gain vector (Lc, Lp, or L), for reference.
    """

    P: np.ndarray
    q: np.ndarray
    Phi: np.ndarray
    g_nu: np.ndarray
    g_y: np.ndarray
    tau_out: np.ndarray
    form: str
    bandwidth: float
    sample_time: float
    gain: np.ndarray

    @property
    def order(self) -> int:
        return self.P.shape[0]

    def eigenvalues(self) -> np.ndarray:
        """Eigenvalues of the estimation-error recursion, those of Phi (all at exp(-w_o T)
        for current/predictive; the current form's corrected estimate has the same ones)."""
        return np.linalg.eigvals(self.Phi)


def paper_eso(bandwidth: float, T: float) -> DiscreteObserver:
    """The paper's ESO (35)-(41) sampled in the current form, written out in closed form.

    ``z = [alpha, alpha', tau]`` of one flat channel; the continuous poles -w_o of (39)-(41)
    map to ``beta = exp(-w_o T)``. Prediction by the exact zero-order hold of (36), then
    correction by the measured position y_k.
    """
    beta = math.exp(-bandwidth * T)
    Ad = np.array([[1.0, T, 0.5 * T * T], [0.0, 1.0, T], [0.0, 0.0, 1.0]])  # exp(A T), A of (36)
    Bd = np.array([0.5 * T * T, T, 0.0])  # int_0^T exp(A s) ds B, B of (36): nu enters alpha''
    C = np.array([1.0, 0.0, 0.0])  # y = alpha (36)
    Lc = current_gain_closed_form(beta, T)  # (39)-(41) mapped: eig((I - Lc C) Ad) = {beta}
    P = np.eye(3) - np.outer(Lc, C)  # zhat_k = z_k + Lc (y_k - C z_k)   (37)-(38) corrected
    tau_out = np.array([0.0, 0.0, 1.0])  # tau_hat = z_3 (35)
    # z_{k+1} = Ad zhat_k + Bd nu_k = (Ad P) z_k + Bd nu_k + (Ad Lc) y_k   (37)-(38) predicted
    return DiscreteObserver(P, Lc.copy(), Ad @ P, Bd, Ad @ Lc, tau_out, "current", float(bandwidth), T, Lc)


def design_eso(
    bandwidth: float, sample_time: float, form: str = "current", n: int = 3, half_gain: bool = False
) -> DiscreteObserver:
    """Design the sampled LESO of one flat channel.

    Parameters
    ----------
    bandwidth : float
        Observer bandwidth w_o = Gamma_o [rad/s] (41).
    sample_time : float
        Controller period T [s].
    form : {"current", "predictive", "euler"}
    n : int
        Number of observer states (3 for the paper's ESO (35)).
    half_gain : bool
        Half-gain tuning (module docstring): eigenvalues at ``exp(s_k T)`` of
        :func:`half_gain_poles` (Euler: gains ``L / 2``).
    """
    number("gains.observer_bandwidth", bandwidth, positive=True)
    if not (np.isfinite(sample_time) and sample_time > 0):
        raise ConfigError(f"sample_time: must be > 0, got {sample_time!r}")
    if form not in OBSERVER_FORMS:
        raise ConfigError(f"observer.form: must be one of {', '.join(OBSERVER_FORMS)}, got {form!r}")
    T = float(sample_time)
    A, B, C = chain_matrices(n)
    I = np.eye(n)
    tau_out = np.zeros(n)
    tau_out[2] = 1.0
    if form == "euler":
        wT = bandwidth * T
        if wT >= 2.0:
            raise ConfigError(
                f"observer.form: 'euler' is unstable for observer_bandwidth * sample_time >= 2 "
                f"(got {bandwidth:g} * {T:g} = {wT:g}); use 'current' or lower the bandwidth"
            )
        L = continuous_gains(bandwidth, n) * (0.5 if half_gain else 1.0)
        Phi = I + T * (A - np.outer(L, C))
        return DiscreteObserver(I.copy(), np.zeros(n), Phi, T * B, T * L, tau_out, form, float(bandwidth), T, L)
    if form == "current" and n == 3 and not half_gain:
        return paper_eso(bandwidth, T)
    # the generic recursion: predictive form, half gain, longer chains
    Ad, Bd = zoh_model(T, n)
    beta = math.exp(-bandwidth * T)
    D_inv = np.array([T ** (-i) for i in range(n)])  # z_i = T^-i z~_i
    poles = np.exp(half_gain_poles(bandwidth, n) * T) if half_gain else None
    Lg = D_inv * _chain_gain_scaled(n, beta, current=(form == "current"), poles=poles)
    if form == "current":
        P = I - np.outer(Lg, C)
        return DiscreteObserver(P, Lg.copy(), Ad @ P, Bd, Ad @ Lg, tau_out, form, float(bandwidth), T, Lg)
    Phi = Ad - np.outer(Lg, C)
    return DiscreteObserver(I.copy(), np.zeros(n), Phi, Bd, Lg, tau_out, form, float(bandwidth), T, Lg)


def initial_state(obs: HasOrder, position: float, velocity: float) -> np.ndarray:
    """Initial observer state: measured position, nominal velocity, zero disturbance.

    ``obs``: anything with the observer's ``order`` (a :class:`DiscreteObserver`, or the
    simulator's stacked arrays); the one initial state of every path.

    For the paper's default: ``velocity = v(0) cos(theta(0))`` (x) or ``sin`` (y).
    With y_0 equal to the position, the corrected estimate zhat_0 equals this state.
    """
    z = np.zeros(obs.order)
    z[0] = position
    z[1] = velocity
    return z


# ----------------------------------------------------------------- compiled recursion
# Compiled functions that the kernels call (LLVM inlines them, so a literal n still unrolls:
# the paper kernel's time per sample is the same as with numba's IR inlining, which added
# ~2 s to each kernel's first compile). One compile per observer order n (wmr_adrc.jit:
# ax and off are plain ints, n keeps its literal), not one per constant the callers pass.
@njit(cache=True)
def observer_estimate(
    P: np.ndarray, q: np.ndarray, ax: int, z: np.ndarray, off: int, y: float, out: np.ndarray
) -> None:
    """``out = P[ax] z + q[ax] y`` with ``z = state[off : off + n]``: the estimate at this sample.

    ``P``, ``q`` are stacked per channel (axis 0); indexing in place avoids array views
    in the compiled hot loop. n is ``out``'s length (see :func:`observer_estimate_n`).
    """
    observer_estimate_n(P, q, ax, z, off, y, out, out.shape[0])


@njit(cache=True, literal_args=("n",))
def observer_estimate_n(
    P: np.ndarray, q: np.ndarray, ax: int, z: np.ndarray, off: int, y: float, out: np.ndarray, n: int
) -> None:
    """:func:`observer_estimate` for n states; a literal n (the paper's 3) lets the compiler unroll it."""
    for i in range(n):
        acc = q[ax, i] * y
        for j in range(n):
            acc += P[ax, i, j] * z[off + j]
        out[i] = acc


@njit(cache=True)
def observer_update(
    Phi: np.ndarray,
    g_nu: np.ndarray,
    g_y: np.ndarray,
    ax: int,
    z: np.ndarray,
    off: int,
    nu: float,
    y: float,
    work: np.ndarray,
) -> None:
    """``z <- Phi[ax] z + g_nu[ax] nu + g_y[ax] y`` in place on ``z[off : off + n]``, n = len(work)."""
    observer_update_n(Phi, g_nu, g_y, ax, z, off, nu, y, work, work.shape[0])


@njit(cache=True, literal_args=("n",))
def observer_update_n(
    Phi: np.ndarray,
    g_nu: np.ndarray,
    g_y: np.ndarray,
    ax: int,
    z: np.ndarray,
    off: int,
    nu: float,
    y: float,
    work: np.ndarray,
    n: int,
) -> None:
    """:func:`observer_update` for n states; a literal n lets the compiler unroll it."""
    for i in range(n):
        acc = g_nu[ax, i] * nu + g_y[ax, i] * y
        for j in range(n):
            acc += Phi[ax, i, j] * z[off + j]
        work[i] = acc
    for i in range(n):
        z[off + i] = work[i]


@njit(cache=True, inline="always")
def observer_estimate_any(
    P: np.ndarray, q: np.ndarray, ax: int, z: np.ndarray, off: int, y: float, out: np.ndarray, n: int
) -> None:
    """:func:`observer_estimate_n` for the order n known at run time: the paper's n = 3 on its unrolled copy."""
    if n == 3:
        observer_estimate_n(P, q, ax, z, off, y, out, 3)
    else:
        observer_estimate_n(P, q, ax, z, off, y, out, n)


@njit(cache=True, inline="always")
def observer_update_any(
    Phi: np.ndarray,
    g_nu: np.ndarray,
    g_y: np.ndarray,
    ax: int,
    z: np.ndarray,
    off: int,
    nu: float,
    y: float,
    work: np.ndarray,
    n: int,
) -> None:
    """:func:`observer_update_n` for the order n known at run time (n = 3 unrolled)."""
    if n == 3:
        observer_update_n(Phi, g_nu, g_y, ax, z, off, nu, y, work, 3)
    else:
        observer_update_n(Phi, g_nu, g_y, ax, z, off, nu, y, work, n)
