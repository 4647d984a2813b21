"""Closed-loop error dynamics of one flat channel under FBADRC, (54)-(55)."""

from __future__ import annotations

import numpy as np

from wmr_adrc.controllers.laws import tracking_gains
from wmr_adrc.observers.eso import chain_matrices, continuous_gains


def closed_loop_matrix(controller_bandwidth: float, observer_bandwidth: float, damping: float = 1.0) -> np.ndarray:
    """The 5x5 system matrix of (54): ``[[A1 - B1 lambda, -[B1 lambda, B1]], [0, A - L C]]``.

    State ``[e_r (2), e_hat (3)]``: tracking error (48) and observer error (42).
    """
    lam = np.array(tracking_gains(controller_bandwidth, damping))  # (22)
    A1 = np.array([[0.0, 1.0], [0.0, 0.0]])
    B1 = np.array([[0.0], [1.0]])
    A, _, C = chain_matrices(3)
    L = continuous_gains(observer_bandwidth, 3)  # (41)
    M = np.zeros((5, 5))
    M[:2, :2] = A1 - B1 @ lam[None, :]
    M[:2, 2:] = -np.hstack([B1 @ lam[None, :], B1])
    M[2:, 2:] = A - np.outer(L, C)  # (42)
    return M


def closed_loop_eigenvalues(
    controller_bandwidth: float, observer_bandwidth: float, damping: float = 1.0, axes: int = 2
) -> np.ndarray:
    """Eigenvalues of the error dynamics (54)-(55), ``axes`` channels (x then y).

    With damping 1 they are ``-gamma_c`` (double) and ``-Gamma_o`` (triple) per axis. The
    matrix is block triangular (54), so they are the roots of each diagonal block's
    characteristic polynomial. Multiple roots are numerically sensitive: a triple root
    comes out within about ``eps**(1/3) * Gamma_o`` (~1e-5 relative) of its true value;
    :func:`closed_loop_matrix` with ``numpy.poly`` gives the exact polynomial.
    """
    M = closed_loop_matrix(controller_bandwidth, observer_bandwidth, damping)
    ev = np.concatenate([np.roots(np.poly(M[:2, :2])), np.roots(np.poly(M[2:, 2:]))])
    return np.tile(np.sort_complex(ev.astype(np.complex128)), axes)  # complex for the sort (mypy, numpy 2.4)
