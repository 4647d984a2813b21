"""Figures without pyplot: no global matplotlib state (backend, current figure) is touched.

A :class:`matplotlib.figure.Figure` made directly renders to files with the Agg canvas
and shows in Jupyter; nothing needs closing, and a user's own backend stays as it was.
"""

from __future__ import annotations

from typing import TYPE_CHECKING, Any

if TYPE_CHECKING:
    from matplotlib.figure import Figure


def figure(figsize: tuple[float, float], **kwargs: Any) -> Figure:
    """A constrained-layout figure of ``figsize`` [in]."""
    from matplotlib.figure import Figure  # matplotlib loads on the first figure, not with the package

    return Figure(figsize=figsize, layout="constrained", **kwargs)


def subplots(rows: int, cols: int, figsize: tuple[float, float], **kwargs: Any) -> tuple[Figure, Any]:
    """``(fig, axes)`` as ``pyplot.subplots`` returns them, on a pyplot-free figure."""
    fig = figure(figsize)
    return fig, fig.subplots(rows, cols, **kwargs)
