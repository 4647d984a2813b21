"""Frequency responses of a channel loop: the exact sampled disturbance entry, the curves, the continuous reference."""

from __future__ import annotations

import math
from dataclasses import dataclass

import control
import numpy as np
from numpy.typing import ArrayLike

from wmr_adrc.analysis.frequency.loop import CHANNEL_OUTPUTS, ChannelLoop
from wmr_adrc.errors import ConfigError
from wmr_adrc.observers.eso import chain_matrices, continuous_gains

ENTRY = {"velocity": np.array([1.0, 0.0]), "acceleration": np.array([0.0, 1.0])}


def sample_entry(omega: ArrayLike, T: float, entry: str = "acceleration") -> np.ndarray:
    """``Gamma(w) = int_0^T exp(A (T - s)) b e^{j w s} ds``, shape (2, len(omega)), complex.

    The exact increment of the plant state over one sample for the input ``e^{j w t}``.
    For the double integrator, with ``x = j w T``: ``int_0^T e^{j w s} ds = T sum x^k/(k+1)!``
    and ``int_0^T (T - s) e^{j w s} ds = T^2 sum x^k/(k+2)!`` (power series: the closed
    forms cancel most of their digits when w T is small). Valid for ``|w T| <= 10``.
    """
    if entry not in ENTRY:
        raise ConfigError(f"entry: must be one of {', '.join(ENTRY)}, got {entry!r}")
    om = np.atleast_1d(np.asarray(omega, dtype=float))
    if np.any(np.abs(om) * T > 10.0):
        raise ConfigError(f"omega: the sampled response is for |omega| * T <= 10, got max {np.max(np.abs(om)):g} rad/s")
    x = 1j * om * T
    k = np.arange(40)
    xk = x[None, :] ** k[:, None]
    fact = np.array([math.factorial(i) for i in range(42)], dtype=float)
    i1 = T * np.sum(xk / fact[k + 1, None], axis=0)  # int_0^T e^{jws} ds
    i2 = T * T * np.sum(xk / fact[k + 2, None], axis=0)  # int_0^T (T - s) e^{jws} ds
    if entry == "velocity":
        return np.vstack([i1, np.zeros_like(i1)])
    return np.vstack([i2, i1])


@dataclass(frozen=True)
class ChannelResponse:
    """Complex frequency responses of one channel loop.

    Attributes
    ----------
    omega : ndarray, shape (m,)   frequencies [rad/s]
    curves : dict of str -> ndarray, shape (m,), complex
        ``tau_hat/tau``, ``estimate_error/tau``, ``error/tau`` [m per m/s^2],
        ``error/wind`` [m per m/s], ``nu/tau``, ``nu/noise`` [1/s^2 per ... m],
        ``error/noise``.
    """

    omega: np.ndarray
    curves: dict

    def magnitude(self, name: str) -> np.ndarray:
        return np.abs(self.curves[name])

    def phase_deg(self, name: str) -> np.ndarray:
        """Unwrapped phase [deg]."""
        return np.degrees(np.unwrap(np.angle(self.curves[name])))

    def rows(self) -> tuple[list[str], list[list[float]]]:
        """(header, rows) for CSV: omega, then |.| and phase [deg] of each curve."""
        names = list(self.curves)
        head = ["omega"] + [f"{c}{k}" for k in names for c in ("mag:", "phase_deg:")]
        cols = [self.omega] + [x for k in names for x in (self.magnitude(k), self.phase_deg(k))]
        return head, np.column_stack(cols).tolist()


def _fresp(sys, omega) -> np.ndarray:
    """``H(e^{j w T})`` (python-control's evaluation of the discrete system), shape (outputs, inputs, m).

    Evaluated point by point rather than through ``control.frequency_response``, which
    reads a two-element frequency list as limits of a grid and sorts the frequencies.
    """
    z = np.exp(1j * np.asarray(omega, dtype=float) * sys.dt)
    return np.asarray(sys(z, squeeze=False, warn_infinite=False)).reshape(sys.noutputs, sys.ninputs, z.size)


def channel_response(loop: ChannelLoop, omega: ArrayLike) -> ChannelResponse:
    """Frequency responses of the sampled loop at ``omega`` [rad/s] (below pi / T)."""
    om = np.atleast_1d(np.asarray(omega, dtype=float))
    T = loop.sample_time
    H = _fresp(loop.system, om)
    Ga = sample_entry(om, T, "acceleration")
    Gv = sample_entry(om, T, "velocity")
    acc = np.einsum("oim,im->om", H[:, :2, :], Ga)  # per unit tau = e^{jwt}
    vel = np.einsum("oim,im->om", H[:, :2, :], Gv)  # per unit Delta = e^{jwt}
    o = {k: i for i, k in enumerate(CHANNEL_OUTPUTS)}
    curves = {
        "tau_hat/tau": acc[o["tau_hat"]],
        "estimate_error/tau": acc[o["tau_hat"]] - 1.0,
        "error/tau": acc[o["error"]],
        "error/wind": vel[o["error"]],
        "nu/tau": acc[o["nu"]],
        "nu/noise": H[o["nu"], 2, :],
        "error/noise": H[o["error"], 2, :],
    }
    return ChannelResponse(om, curves)


def default_omega(T: float, lo: float = 0.05, n: int = 400) -> np.ndarray:
    """Log-spaced frequencies from ``lo`` to 0.9 of the Nyquist frequency pi / T [rad/s]."""
    return np.logspace(math.log10(lo), math.log10(0.9 * math.pi / T), n)


def continuous_estimate_system(bandwidth: float, n: int = 3) -> control.StateSpace:
    """Continuous LESO (37)-(41) on the double integrator (33), input tau, output tau_hat.

    The observer knows nu, so tau_hat/tau does not depend on the controller; for n = 3
    it is ``w_o^3 / (s + w_o)^3``.
    """
    A, B, C = chain_matrices(n)
    L = continuous_gains(bandwidth, n)
    # states [p, w, z]: p' = w, w' = tau (nu = 0), z' = A z + L (p - z_1)
    M = np.zeros((2 + n, 2 + n))
    M[0, 1] = 1.0
    M[2:, 0] = L
    M[2:, 2:] = A - np.outer(L, C)
    Bc = np.zeros((2 + n, 1))
    Bc[1, 0] = 1.0
    Cc = np.zeros((1, 2 + n))
    Cc[0, 4] = 1.0
    return control.ss(M, Bc, Cc, np.zeros((1, 1)), inputs=["tau"], outputs=["tau_hat"])
