"""Heatmap tick labels of a study: readable for any grid (issue 11 item 11)."""

import numpy as np
import pyarrow as pa
import pytest

from wmr_adrc.plotting.sweep import plot_heatmaps


def _table(xs, ys):
    rows = [(x, y) for x in xs for y in ys]
    n = len(rows)
    return pa.table(
        {
            "controller": ["fbadrc"] * n,
            "status": ["ok"] * n,
            "rmse_after": np.linspace(1, 2, n),
            "a": [r[0] for r in rows],
            "b": [r[1] for r in rows],
        }
    )


def _overlap(labels, renderer):
    boxes = [t.get_window_extent(renderer) for t in labels if t.get_text()]
    return any(p.overlaps(q) for i, p in enumerate(boxes) for q in boxes[i + 1 :])


@pytest.mark.parametrize(
    "xs, ys",
    [
        ([1.0e-3, 2.0e-3], [2.0e-6, 3.0e-6]),  # two values of small numbers: 9 labels overlapped
        ([0.1234567, 0.1234568], [1e5, 2e5]),
        (list(np.linspace(0, 1e-3, 25)), [0.0, 1.0]),  # many levels
        (list(np.random.default_rng(0).uniform(0, 1e-4, 60)), [1.0]),  # binned
    ],
)
def test_tick_labels_do_not_overlap(xs, ys):
    from matplotlib.backends.backend_agg import FigureCanvasAgg

    fig = plot_heatmaps(_table(xs, ys), "a", "b")
    canvas = FigureCanvasAgg(fig)  # what savefig renders with
    canvas.draw()
    r = canvas.get_renderer()
    ax = fig.axes[0]
    for labels in (ax.get_xticklabels(), ax.get_yticklabels()):
        assert not _overlap(labels, r)
        assert 1 <= sum(bool(t.get_text()) for t in labels) <= 9
    assert ax.xaxis.get_offset_text().get_text() == ""  # values are read off the ticks, not an offset
