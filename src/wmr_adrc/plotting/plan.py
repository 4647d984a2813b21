"""Figure of a planned reference: room, obstacles, path, speed and heading over time.

Plotting only reads a reference, its problem and report; it never plans.
"""

from __future__ import annotations

import pathlib
from typing import TYPE_CHECKING

import numpy as np

from wmr_adrc.plotting.canvas import figure
from wmr_adrc.trajectories.base import Reference

if TYPE_CHECKING:  # for annotations only: the planner's package (SciPy's ndimage) loads on use
    from matplotlib.axes import Axes
    from matplotlib.figure import Figure

    from wmr_adrc.planning.problem import PlanningProblem
    from wmr_adrc.planning.report import PlanReport


def draw_room_and_obstacles(ax: Axes, problem: PlanningProblem) -> None:
    """Draw the room limits, the obstacles and their clearance margins of a planning problem."""
    from matplotlib.patches import Circle as CirclePatch
    from matplotlib.patches import FancyBboxPatch, Rectangle

    if problem.room is not None:
        r = problem.room
        ax.add_patch(Rectangle((r.xmin, r.ymin), r.xmax - r.xmin, r.ymax - r.ymin, fill=False, lw=1.5, color="k"))
    c = problem.clearance
    for i, o in enumerate(problem.obstacles):
        label = "obstacle" if i == 0 else None
        lab2 = f"clearance {c:g} m" if i == 0 else None
        if o.kind == "circle":
            ax.add_patch(CirclePatch(o.center, o.radius, color="0.55", label=label))
            ax.add_patch(CirclePatch(o.center, o.radius + c, fill=False, ls="--", color="0.4", label=lab2))
        else:
            w, h = o.xmax - o.xmin, o.ymax - o.ymin
            ax.add_patch(Rectangle((o.xmin, o.ymin), w, h, color="0.55", label=label))
            if c > 0:
                ax.add_patch(
                    FancyBboxPatch(
                        (o.xmin, o.ymin), w, h, boxstyle=f"round,pad={c}", fill=False, ls="--", color="0.4", label=lab2
                    )
                )
        ax.annotate(o.name, o.center, ha="center", va="center", fontsize=8)


def plot_plan(
    reference: Reference,
    problem: PlanningProblem,
    report: PlanReport | dict | None = None,
    path: str | pathlib.Path | None = None,
    step: float = 0.01,
) -> Figure:
    """Draw the plan figure; save it to ``path`` if given.

    Parameters
    ----------
    reference : Reference
        The planned reference (any :class:`~wmr_adrc.trajectories.Reference`).
    problem : PlanningProblem
        Its problem (room, obstacles, clearance, limits).
    report : PlanReport or dict, optional
        Shown in the title (cost, rounds, minimum clearance).
    path : str or pathlib.Path, optional
        Output file (PNG); the directory is created.
    step : float
        Sampling step [s] of the curves.

    Returns
    -------
    matplotlib.figure.Figure
    """
    t = np.linspace(0.0, problem.duration, int(round(problem.duration / step)) + 1)
    xy = reference(t)
    st = reference.flat_state(t)
    fig = figure((11, 6))
    gs = fig.add_gridspec(2, 2, width_ratios=(1.1, 1.0))
    ax = fig.add_subplot(gs[:, 0])
    draw_room_and_obstacles(ax, problem)
    ax.plot(xy[0], xy[1], color="C0", lw=2, label="reference")
    for pose, name, col in ((problem.start, "start", "C2"), (problem.goal, "goal", "C3")):
        ax.plot(pose[0], pose[1], "o", color=col)
        ax.annotate(
            "",
            xy=(pose[0] + 0.4 * np.cos(pose[2]), pose[1] + 0.4 * np.sin(pose[2])),
            xytext=pose[:2],
            arrowprops={"arrowstyle": "->", "color": col, "lw": 2},
        )
        ax.annotate(name, pose[:2], textcoords="offset points", xytext=(6, -12), color=col)
    ax.set_aspect("equal")
    ax.autoscale_view()
    ax.set_xlabel("x [m]")
    ax.set_ylabel("y [m]")
    ax.legend(loc="best", fontsize=8)
    ax.grid(alpha=0.3)

    av = fig.add_subplot(gs[0, 1])
    av.plot(t, st["v"], label="v [m/s]")
    av.plot(t, st["w"], label="w [rad/s]")
    av.axhline(problem.min_speed, color="C0", ls=":", label="min speed")
    if problem.max_speed is not None:
        av.axhline(problem.max_speed, color="C0", ls="--", label="max speed")
    if problem.max_angular_rate is not None:
        av.axhline(problem.max_angular_rate, color="C1", ls="--")
        av.axhline(-problem.max_angular_rate, color="C1", ls="--", label="angular-rate limit")
    av.set_ylabel("speed, angular rate")
    av.legend(fontsize=8)
    av.grid(alpha=0.3)
    ah = fig.add_subplot(gs[1, 1], sharex=av)
    ah.plot(t, np.degrees(np.unwrap(st["theta"])), color="C4")
    ah.set_ylabel("heading theta [deg]")
    ah.set_xlabel("t [s]")
    ah.grid(alpha=0.3)
    if report is not None:
        rep = report if isinstance(report, dict) else report.to_dict()
        clear = min((o["min_distance"] for o in rep.get("obstacles", [])), default=float("nan"))
        fig.suptitle(
            f"cost {rep.get('cost', float('nan')):.4g}, rounds {rep.get('rounds')}, "
            f"min distance to obstacles {clear:.4f} m (required {problem.clearance:g} m), "
            f"solve {1e3 * rep.get('solve_time', float('nan')):.0f} ms"
        )
    if path is not None:
        path = pathlib.Path(path)
        path.parent.mkdir(parents=True, exist_ok=True)
        fig.savefig(path, dpi=110)
    return fig
