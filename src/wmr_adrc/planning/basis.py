"""The spline parametrisation shared by the NLP, the initial guess and the checks.

Normalised time ``tau = t / T`` on ``[0, 1]``; the NLP variables are the interior control
points and the two boundary speeds (:func:`assemble`); collocation points sit in a fixed
number of slots per knot interval (:func:`place_slots`); integrals use Gauss-Legendre
quadrature on each knot interval (:func:`gauss`).
"""

from __future__ import annotations

import functools
import math

import numpy as np

from wmr_adrc.planning.problem import PlanningProblem

__all__ = ["assemble", "end_weights", "gauss", "interval_of", "place_slots"]


# a cache of the Legendre nodes per order (a pure function of nq; bounded, process-wide)
@functools.lru_cache(maxsize=16)
def _leggauss(nq: int) -> tuple[np.ndarray, np.ndarray]:
    return np.polynomial.legendre.leggauss(nq)


def gauss(breaks: np.ndarray, nq: int) -> tuple[np.ndarray, np.ndarray]:
    """Gauss-Legendre nodes and weights with ``nq`` points on each interval of ``breaks``."""
    g, w = _leggauss(nq)
    a, b = breaks[:-1, None], breaks[1:, None]
    return (0.5 * (b - a) * g + 0.5 * (a + b)).ravel(), (0.5 * (b - a) * w).ravel()


def interval_of(tau: np.ndarray, nint: int) -> np.ndarray:
    """Index of the knot interval of each normalised time (tau = 1 belongs to the last)."""
    return np.minimum((np.asarray(tau) * nint).astype(int), nint - 1)


def place_slots(
    tau: np.ndarray, nint: int, per: int, old: tuple[np.ndarray, np.ndarray] | None = None
) -> tuple[np.ndarray, np.ndarray] | None:
    """Place normalised times into per-interval collocation slots.

    Returns ``(slot_tau, mask)``, shape (nint, per), or None if an interval overflows.
    With ``old = (slot_tau, mask)``, existing slots keep their place (so the previous
    multipliers still belong to their constraints) and only new times are appended.
    """
    if old is None:
        slot_tau = np.tile((np.arange(nint)[:, None] + 0.5) / nint, (1, per))  # unused: a valid point
        mask = np.zeros((nint, per), dtype=bool)
    else:
        slot_tau, mask = old[0].copy(), old[1].copy()
        if slot_tau.shape[1] < per:
            pad = per - slot_tau.shape[1]
            slot_tau = np.hstack([slot_tau, np.tile((np.arange(nint)[:, None] + 0.5) / nint, (1, pad))])
            mask = np.hstack([mask, np.zeros((nint, pad), dtype=bool)])
    tau = np.unique(tau)
    cells = interval_of(tau, nint)
    for l in np.unique(cells):
        new = np.setdiff1d(tau[cells == l], slot_tau[l][mask[l]])
        free = np.flatnonzero(~mask[l])
        if new.size > free.size:
            return None
        slot_tau[l, free[: new.size]] = new
        mask[l, free[: new.size]] = True
    return slot_tau, mask


def end_weights(knots_tau: np.ndarray, k: int) -> tuple[float, float]:
    """End derivative weights of a clamped spline: ``c'(0) = d0 (c_1 - c_0)``, ``c'(1) = d1 (c_n - c_{n-1})``."""
    return k / (knots_tau[k + 1] - knots_tau[1]), k / (knots_tau[-2] - knots_tau[-k - 2])


def assemble(z: np.ndarray, problem: PlanningProblem, knots_tau: np.ndarray, k: int) -> np.ndarray:
    """Control points (2, n) from the NLP variables ``[c_x interior, c_y interior, s_0, s_1]``.

    The two first and two last control points are fixed by the boundary conditions, so
    these hold to rounding: ``c_0 = p_0``, ``c_1 = p_0 + T s_0 (cos th_0, sin th_0) / d0``
    (the velocity of a clamped spline at 0 is ``d0 (c_1 - c_0) / T``), likewise at T.
    """
    n = knots_tau.size - k - 1
    m = n - 4
    s0, s1 = float(z[2 * m]), float(z[2 * m + 1])
    T = problem.duration
    d0, d1 = end_weights(knots_tau, k)
    (x0, y0, th0), (x1, y1, th1) = problem.start, problem.goal
    c = np.empty((2, n))
    c[:, 2:-2] = np.asarray(z[: 2 * m]).reshape(2, m)
    c[:, 0] = (x0, y0)
    c[:, 1] = (x0 + T * s0 * math.cos(th0) / d0, y0 + T * s0 * math.sin(th0) / d0)
    c[:, -1] = (x1, y1)
    c[:, -2] = (x1 - T * s1 * math.cos(th1) / d1, y1 - T * s1 * math.sin(th1) / d1)
    return c
