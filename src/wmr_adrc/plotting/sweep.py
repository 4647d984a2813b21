"""Figures of a parameter study (matplotlib, without pyplot). They read the results table; they never simulate.

- :func:`plot_heatmaps`: per controller, a chosen metric over two varied parameters
  (median over the runs of each cell; cells where runs failed are marked with their
  success rate, cells where all failed are hatched).
- :func:`plot_distribution`: the distribution of a metric per controller (box plot of
  the successful runs) and the success rate per controller.
"""

from __future__ import annotations

from collections.abc import Sequence
from pathlib import Path
from typing import TYPE_CHECKING, Any

import numpy as np

from wmr_adrc.plotting.canvas import subplots
from wmr_adrc.plotting.figures import COLORS, LABELS

if TYPE_CHECKING:
    import pyarrow as pa
    from matplotlib.figure import Figure

#: a parameter with more distinct values than this is binned (random sampling)
MAX_LEVELS = 25
BINS = 12


def _col(table, name):
    return np.asarray(table.column(name).to_numpy(zero_copy_only=False))


def _labels(values) -> list[str]:
    """Shortest ``%g`` labels (3 to 12 significant digits) that tell the values apart."""
    for digits in range(3, 13):
        out = [f"{v:.{digits}g}" for v in values]
        if len(set(out)) == len(out):
            return out
    return out


def _ticks(axis, centres: np.ndarray, binned: bool, extent, values: np.ndarray | None = None) -> None:
    """Ticks at the cell centres (at most as many as fit: no overlapping labels, no offset text).

    A grid parameter gets its own ``values`` as tick labels at the cells' positions
    (thinned evenly when there are many); a binned (random) one gets a few round
    positions inside its range.
    """
    pos = np.asarray(centres, dtype=float)
    if binned:
        from matplotlib.ticker import MaxNLocator

        pos = np.array([t for t in MaxNLocator(5).tick_values(*extent) if extent[0] <= t <= extent[1]])
        values = None
    labels = _labels(pos if values is None else np.asarray(values, dtype=float))
    room = max(2, min(8, 44 // max(len(s) for s in labels)))  # about 44 characters across an axis
    step = int(np.ceil(pos.size / room))
    keep = np.arange(0, pos.size, step)
    axis.set_ticks(pos[keep], [labels[i] for i in keep])
    axis.set_ticks([], minor=True)


def _levels(x: np.ndarray):
    """Cell index of every value and the cell centres (distinct values, or bins for many)."""
    u = np.unique(x)
    if u.size <= MAX_LEVELS:
        return np.searchsorted(u, x), u
    edges = np.linspace(x.min(), x.max(), BINS + 1)
    idx = np.clip(np.searchsorted(edges, x, side="right") - 1, 0, BINS - 1)
    return idx, 0.5 * (edges[:-1] + edges[1:])


def plot_heatmaps(
    table: pa.Table,
    xparam: str,
    yparam: str,
    metric: str = "rmse_after",
    controllers: Sequence[str] | None = None,
    title: str = "",
) -> Figure:
    """Per controller: median ``metric`` over the (xparam, yparam) cells. Returns the Figure.

    ``title``: said first in the figure's title (a facet: ``"path = circle, settings = paper"``).
    A grid parameter's values get cells of equal width, in order (0.05, 0.1, 0.2, 0.5, 1
    as five equal columns); a random one is binned on its own scale. The colour scale is
    logarithmic when the medians span more than a factor of 100; a grid of at most 10 x 10
    cells shows each median in its cell.
    """
    from matplotlib.colors import LogNorm, Normalize
    from matplotlib.patches import Rectangle

    ctrl = _col(table, "controller").astype(object)
    names = list(controllers) if controllers else list(dict.fromkeys(ctrl))
    x = _col(table, xparam).astype(float)
    y = _col(table, yparam).astype(float)
    val = _col(table, metric).astype(float)
    ok = _col(table, "status").astype(object) == "ok"
    ix, xc = _levels(x)
    iy, yc = _levels(y)
    grids = []
    for c in names:
        sel = ctrl == c
        med = np.full((yc.size, xc.size), np.nan)
        rate = np.full((yc.size, xc.size), np.nan)
        for j in range(yc.size):
            for i in range(xc.size):
                cell = sel & (ix == i) & (iy == j)
                if cell.any():
                    good = cell & ok & np.isfinite(val)
                    rate[j, i] = good.sum() / cell.sum()
                    if good.any():
                        med[j, i] = np.median(val[good])
        grids.append((med, rate))
    finite = np.concatenate([g[0][np.isfinite(g[0])] for g in grids] + [np.zeros(0)])
    vmin, vmax = (float(finite.min()), float(finite.max())) if finite.size else (0.0, 1.0)
    norm = LogNorm(vmin, vmax) if vmin > 0 and vmax > 100 * vmin else Normalize(vmin, vmax)
    bx, by = np.unique(x).size > MAX_LEVELS, np.unique(y).size > MAX_LEVELS
    xp = xc if bx else np.arange(xc.size, dtype=float)  # a grid: one equal cell per value
    yp = yc if by else np.arange(yc.size, dtype=float)
    values_in_cells = not (bx or by) and xc.size <= 10 and yc.size <= 10
    fig, axes = subplots(1, len(names), (4.2 * len(names) + 1.0, 3.8), squeeze=False)
    im = None
    for ax, c, (med, rate) in zip(axes[0], names, grids):
        ext = _extent(xp), _extent(yp)
        ax.add_patch(
            Rectangle(
                (ext[0][0], ext[1][0]),
                ext[0][1] - ext[0][0],
                ext[1][1] - ext[1][0],
                hatch="xx",
                fill=False,
                ec="0.6",
                lw=0,
                zorder=0,
            )
        )
        im = ax.imshow(
            med,
            origin="lower",
            aspect="auto",
            extent=(*ext[0], *ext[1]),
            norm=norm,
            cmap="viridis",
            interpolation="nearest",
            zorder=1,
        )
        for j in range(yc.size):
            for i in range(xc.size):
                text = f"{med[j, i]:.2g}" if values_in_cells and np.isfinite(med[j, i]) else ""
                if np.isfinite(rate[j, i]) and rate[j, i] < 1.0:
                    text += ("\n" if text else "") + f"{100 * rate[j, i]:.0f}%"
                if text:
                    light = np.isfinite(med[j, i]) and norm(med[j, i]) < 0.6  # dark cells of viridis
                    ax.text(xp[i], yp[j], text, ha="center", va="center", fontsize=7, color="w" if light else "k")
        _ticks(ax.xaxis, xp, bx, ext[0], None if bx else xc)
        _ticks(ax.yaxis, yp, by, ext[1], None if by else yc)
        ax.set_title(LABELS.get(c, c))
        ax.set_xlabel(xparam)
        ax.set_ylabel(yparam)
    if im is not None:
        fig.colorbar(im, ax=axes[0].tolist(), label=f"median {metric}")
    fig.suptitle(
        f"{title + ': ' if title else ''}{metric} over {xparam} x {yparam}  "
        "(% in a cell: success rate; hatched: all runs failed)",
        fontsize=10,
    )
    return fig


def _extent(c: np.ndarray):
    if c.size == 1:
        return c[0] - 0.5, c[0] + 0.5
    d = np.diff(c)
    return c[0] - d[0] / 2, c[-1] + d[-1] / 2


def plot_distribution(table: pa.Table, metric: str = "rmse_after", controllers: Sequence[str] | None = None) -> Figure:
    """Box plot of ``metric`` over the successful runs, and success rate, per controller."""
    ctrl = _col(table, "controller").astype(object)
    names = list(controllers) if controllers else list(dict.fromkeys(ctrl))
    val = _col(table, metric).astype(float)
    ok = (_col(table, "status").astype(object) == "ok") & np.isfinite(val)
    fig, (a1, a2) = subplots(1, 2, (10, 4), width_ratios=[2, 1])
    data = [val[(ctrl == c) & ok] for c in names]
    pos = [i for i, d in enumerate(data) if d.size]
    if pos:
        bp = a1.boxplot([data[i] for i in pos], positions=pos, widths=0.6, patch_artist=True, showfliers=True)
        for patch, i in zip(bp["boxes"], pos):
            patch.set_facecolor(COLORS.get(names[i], "0.7"))
            patch.set_alpha(0.6)
    a1.set_xticks(range(len(names)), [LABELS.get(c, c) for c in names])
    a1.set_xlim(-0.6, len(names) - 0.4)
    a1.set_ylabel(f"{metric} (successful runs)")
    a1.set_yscale("log" if pos and min(d.min() for d in data if d.size) > 0 else "linear")
    a1.grid(True, axis="y", alpha=0.3)
    rates = [100.0 * ((ctrl == c) & ok).sum() / max(1, (ctrl == c).sum()) for c in names]
    a2.bar(range(len(names)), rates, color=[COLORS.get(c, "0.6") for c in names])
    for i, r in enumerate(rates):
        a2.text(i, r + 1, f"{r:.1f}%", ha="center", fontsize=9)
    a2.set_xticks(range(len(names)), [LABELS.get(c, c) for c in names])
    a2.set_ylim(0, 110)
    a2.set_ylabel("success rate [%]")
    return fig


def _slug(value: Any) -> str:
    """A parameter value as a file-name part (``0.5`` -> ``0.5``, ``"traction-hold"`` kept)."""
    return "".join(ch if ch.isalnum() or ch in "-_." else "_" for ch in str(value))


def save_sweep_figures(table: pa.Table, study: Any, out_dir: str | Path) -> list[Path]:
    """Write ``heatmap.png`` (when the study names two parameters) and ``distribution.png``.

    With ``study.facet`` (one or two parameter names), one heatmap per combination of their
    values instead: ``heatmap-<value>[-<value>].png``, each over the runs of that combination.
    """
    out = Path(out_dir)
    out.mkdir(parents=True, exist_ok=True)
    paths = []
    facet = tuple(getattr(study, "facet", ()))
    if len(study.heatmap) == 2:
        cols = [_col(table, f).astype(object) for f in facet]
        combos = list(dict.fromkeys(zip(*cols))) if facet else [()]
        for combo in combos:
            sel = np.ones(table.num_rows, dtype=bool)
            for c, v in zip(cols, combo):
                sel &= c == v
            part = table.filter(sel) if facet else table
            title = ", ".join(f"{f} = {v}" for f, v in zip(facet, combo))
            fig = plot_heatmaps(part, study.heatmap[0], study.heatmap[1], study.metric, study.controllers, title)
            name = "-".join(["heatmap", *(_slug(v) for v in combo)])
            paths.append(out / f"{name}.png")
            fig.savefig(paths[-1], dpi=120)
    fig = plot_distribution(table, "rmse_after", study.controllers)
    paths.append(out / "distribution.png")
    fig.savefig(paths[-1], dpi=120)
    return paths


__all__ = ["plot_distribution", "plot_heatmaps", "save_sweep_figures"]
