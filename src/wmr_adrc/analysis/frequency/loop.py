"""The loop model of one flat channel: the sampled closed loop of FBADRC as a ``control.StateSpace``.

The model is described in :mod:`wmr_adrc.analysis.frequency`; :func:`channel_loop` builds
its matrices from an observer's own recursion and the gains (22), (45)-(46).
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field

import control
import numpy as np
from scipy.linalg import solve_discrete_lyapunov

from wmr_adrc.controllers.laws import tracking_gains
from wmr_adrc.errors import ConfigError
from wmr_adrc.observers.eso import DiscreteObserver
from wmr_adrc.observers.extended import observer_for
from wmr_adrc.settings import Scenario

#: inputs and outputs of :attr:`ChannelLoop.system`
CHANNEL_INPUTS = ("dp", "dw", "noise")
CHANNEL_OUTPUTS = ("error", "nu", "tau_hat", "pos_hat", "vel_hat")


@dataclass(frozen=True)
class ChannelLoop:
    """The sampled closed loop of one flat channel under FBADRC.

    Attributes
    ----------
    system : control.StateSpace
        Discrete (``dt = T``), states ``[p, w, z (n)]``, inputs :data:`CHANNEL_INPUTS`
        (increments of p and w over a sample, measurement noise [m]), outputs
        :data:`CHANNEL_OUTPUTS` (position error [m], command nu [m/s^2], tau_hat
        [m/s^2], position and velocity estimates).
    observer : DiscreteObserver
    controller_bandwidth : float
        gamma_c [rad/s] of (22).
    damping : float
        xi of (22).
    """

    system: control.StateSpace = field(repr=False)
    observer: DiscreteObserver = field(repr=False)
    controller_bandwidth: float
    damping: float

    @property
    def sample_time(self) -> float:
        return self.observer.sample_time

    @property
    def spectral_radius(self) -> float:
        """max |eigenvalue| of the closed loop (< 1: stable)."""
        return float(np.max(np.abs(np.linalg.eigvals(self.system.A))))

    @property
    def stable(self) -> bool:
        return self.spectral_radius < 1.0

    def noise_gains(self) -> dict:
        """RMS of each output per unit RMS of white measurement noise (H2 norms, per sample).

        ``noise_gains()["nu"]`` [1/s^2] is the *noise gain* used throughout: the command's
        standard deviation is ``noise_gain * sigma`` for noise of standard deviation sigma [m].
        """
        if not self.stable:
            return {k: math.inf for k in CHANNEL_OUTPUTS}
        A, B, C, D = (np.asarray(M) for M in (self.system.A, self.system.B, self.system.C, self.system.D))
        # scale the states by powers of T (p, w T, z_i T^i) and solve through the bilinear
        # map: the eigenvalues sit close to 1 and the raw states span ~T^-n
        T = self.sample_time
        sc = np.array([1.0, T] + [T**i for i in range(self.observer.order)])
        A = sc[:, None] * A / sc[None, :]
        b = (sc * B[:, 2])[:, None]
        C = C / sc[None, :]
        W = solve_discrete_lyapunov(A, b @ b.T, method="bilinear")
        var = np.einsum("ij,jk,ik->i", C, W, C) + D[:, 2] ** 2
        return {k: float(np.sqrt(max(v, 0.0))) for k, v in zip(CHANNEL_OUTPUTS, var)}


def channel_loop(observer: DiscreteObserver, controller_bandwidth: float, damping: float = 1.0) -> ChannelLoop:
    """Build the sampled closed loop of one channel (see the module docstring).

    Parameters
    ----------
    observer : DiscreteObserver
        Any observer of :mod:`wmr_adrc.observers` (its recursion is used as is).
    controller_bandwidth : float
        gamma_c [rad/s]: lambda_1 = gamma_c^2, lambda_2 = 2 xi gamma_c (22).
    damping : float
        xi.
    """
    if not (np.isfinite(controller_bandwidth) and controller_bandwidth > 0):
        raise ConfigError(f"gains.controller_bandwidth: must be > 0, got {controller_bandwidth!r}")
    T = observer.sample_time
    n = observer.order
    lam1, lam2 = tracking_gains(controller_bandwidth, damping)  # (22)
    K = np.asarray(observer.tau_out, dtype=float).copy()
    K[0] += lam1
    K[1] += lam2  # nu = -K zhat                                    (45)-(46)
    Ad = np.array([[1.0, T], [0.0, 1.0]])
    Bd = np.array([0.5 * T * T, T])
    P, q, Phi, g_nu, g_y = observer.P, observer.q, observer.Phi, observer.g_nu, observer.g_y
    KP = K @ P
    Kq = float(K @ q)
    Cp = np.array([1.0, 0.0])
    A = np.zeros((2 + n, 2 + n))
    A[:2, :2] = Ad - Kq * np.outer(Bd, Cp)
    A[:2, 2:] = -np.outer(Bd, KP)
    A[2:, :2] = np.outer(g_y - Kq * g_nu, Cp)
    A[2:, 2:] = Phi - np.outer(g_nu, KP)
    B = np.zeros((2 + n, 3))
    B[0, 0] = 1.0
    B[1, 1] = 1.0
    B[:2, 2] = -Kq * Bd
    B[2:, 2] = g_y - Kq * g_nu
    C = np.zeros((5, 2 + n))
    D = np.zeros((5, 3))
    C[0, 0] = -1.0  # e = p_d - p with p_d = 0
    C[1, 0], C[1, 2:], D[1, 2] = -Kq, -KP, -Kq  # nu
    zc = np.column_stack([q, P])  # zhat = P z + q (p + n)
    C[2, 0], C[2, 2:], D[2, 2] = observer.tau_out @ q, observer.tau_out @ P, observer.tau_out @ q
    for row, i in ((3, 0), (4, 1)):
        C[row, 0], C[row, 2:], D[row, 2] = zc[i, 0], zc[i, 1:], q[i]
    sys = control.ss(A, B, C, D, dt=T, inputs=list(CHANNEL_INPUTS), outputs=list(CHANNEL_OUTPUTS))
    return ChannelLoop(sys, observer, float(controller_bandwidth), float(damping))


def loop_from_scenario(
    scenario: Scenario,
    *,
    controller_bandwidth: float | None = None,
    observer_bandwidth: float | None = None,
    observer: DiscreteObserver | None = None,
) -> ChannelLoop:
    """The channel loop of a scenario's FBADRC (its gains, sample time and observer)."""
    g = scenario.gains
    if observer is None:
        wo = g.observer_bandwidth if observer_bandwidth is None else observer_bandwidth
        observer = observer_for(scenario.observer, wo, scenario.period)
    gc = g.controller_bandwidth if controller_bandwidth is None else controller_bandwidth
    return channel_loop(observer, gc, g.damping)
