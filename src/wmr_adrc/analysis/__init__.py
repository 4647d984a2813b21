"""Analysis: the closed-loop stability of (54)-(55), frequency analysis."""

from wmr_adrc.analysis.stability import closed_loop_eigenvalues, closed_loop_matrix

__all__ = [
    "closed_loop_eigenvalues",
    "closed_loop_matrix",
]
