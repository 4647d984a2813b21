"""Optimal reference planner: flat B-splines, minimum energy, obstacles and room limits.

``plan(PlanningProblem) -> BSplineReference``. Modules, one concern each:
:mod:`~wmr_adrc.planning.problem` (obstacles, room, problem, options, the paper problem),
:mod:`~wmr_adrc.planning.basis` (spline parametrisation, quadrature, collocation slots),
:mod:`~wmr_adrc.planning.nlp` (the CasADi NLP and the :class:`SolverCache`),
:mod:`~wmr_adrc.planning.guess` (first guess), :mod:`~wmr_adrc.planning.verify` (dense
checks, cost), :mod:`~wmr_adrc.planning.report` (:class:`PlanReport`),
:mod:`~wmr_adrc.planning.planner` (the plan loop). Scenario files are read by
:mod:`wmr_adrc.scenario.planning_io`, not here (this layer reads no TOML).

Section 5 of the paper plans the reference by flatness, collocation and B-splines
(Abadi, 2017). Here the flat outputs (9) are clamped B-splines on ``[0, T]``

    x_d(t) = sum_i c_x,i N_i(t),    y_d(t) = sum_i c_y,i N_i(t),

and heading, speed and angular rate follow by (10)-(12). The planner solves

    min  J(c)                                                  (cost, below)
    s.t. x_d(0), y_d(0) = start,   (x_d', y_d')(0) = s_0 (cos th_0, sin th_0)
         x_d(T), y_d(T) = goal,    (x_d', y_d')(T) = s_1 (cos th_1, sin th_1)
         s_0, s_1 given, or free with s_0, s_1 >= min_speed
         xmin <= c_x,i <= xmax,  ymin <= c_y,i <= ymax        (room (56), every t)
         dist(p(t_j), obstacle) >= clearance                  (obstacles, collocation)
         v(t_j) >= min_speed, optional v, |w|, |wheel speed| limits (collocation)

Choices (each deliberate, each tested):

- **Heading at the boundary.** The heading is the direction of the velocity (10), so
  the boundary velocity is ``s (cos th, sin th)`` with ``s > 0``. A boundary speed of 0
  is refused (:class:`~wmr_adrc.errors.ConfigError`): it makes the heading undefined
  and B_r (15) singular. A free boundary speed is bounded below by ``min_speed``.
- **Speed along the path.** ``min_speed > 0`` is always enforced (B_r is singular at
  v = 0); default 0.1 m/s.
- **Cost.** ``"energy"`` (default): ``J = int_0^T v^2 + turn_weight w^2 dt``, the issue's
  minimum-energy cost (``turn_weight = 1 m^2/rad^2``; ``turn_weight = b^2`` makes J
  proportional to the wheels' ``int w_r^2 + w_l^2``). ``"acceleration"``:
  ``J = int_0^T x_d''^2 + y_d''^2 dt`` (convex). Both by Gauss-Legendre quadrature on
  every knot interval (``2 degree`` points: exact for ``v^2`` and ``x''^2 + y''^2``,
  which need ``degree``, and fine enough for the rational ``w^2`` that a speed dip
  cannot hide between the nodes as easily).
- **Room limits** are box constraints on the control points: by the convex-hull
  property of B-splines the whole curve then stays in the room for every t. They apply
  to the reference point (as (56) does: the paper's start (0, 0) is on the wall).
- **Obstacles** (:class:`CircleObstacle` and axis-aligned :class:`RectangleObstacle`, inflated by ``clearance``, the
  robot radius) are enforced at collocation points with a small extra margin, then the
  path is checked on a dense grid (1 ms); where it penetrates, the worst time of each
  violating stretch is added as a collocation point and the NLP is re-solved from the
  previous solution, until the worst penetration is <= 0.1 mm (limits likewise).
- **Solver.** CasADi + IPOPT with exact derivatives. The NLP is built once per problem
  *structure* (degree, intervals, number of obstacles of each kind, enabled limits,
  collocation capacity) and cached: positions, obstacles, limits, duration and the
  collocation points are parameters, so refinement rounds and new problems of the same
  shape reuse the compiled solver.
- **Initial guess.** The cubic Hermite between the poses if it is collision-free;
  otherwise a shortest path on an occupancy grid (inflated obstacles), shortcut and
  fitted by a spline that meets the boundary conditions.
- **Failure** raises :class:`~wmr_adrc.errors.PlanningError` carrying the report; an
  unchecked path is never returned.
"""

from __future__ import annotations

from wmr_adrc.planning.nlp import DEFAULT_CACHE, SolverCache
from wmr_adrc.planning.planner import plan
from wmr_adrc.planning.problem import (
    COSTS,
    PAPER_OBSTACLES,
    PAPER_ROOM,
    CircleObstacle,
    PlannerOptions,
    PlanningProblem,
    RectangleObstacle,
    Room,
    paper_problem,
)
from wmr_adrc.planning.report import PlanReport
from wmr_adrc.planning.verify import check_grid, spline_cost, verify

__all__ = [
    "COSTS",
    "DEFAULT_CACHE",
    "PAPER_OBSTACLES",
    "PAPER_ROOM",
    "CircleObstacle",
    "PlanReport",
    "PlannerOptions",
    "PlanningProblem",
    "RectangleObstacle",
    "Room",
    "SolverCache",
    "check_grid",
    "paper_problem",
    "plan",
    "spline_cost",
    "verify",
]
