"""Route classes through gaps narrower than the first-guess grid sees (issue 12, stress problem 4).

Two discs 0.415 m apart with a clearance of 0.2 m leave 1.5 cm of room for the
reference point between them, less than the guard band of the grid that enumerates the
route classes. The route through that gap is the cheapest; before, the planner only
knew the routes round both discs (cost 3.66 against 2.62 here).
"""

from __future__ import annotations

import math

import numpy as np
import pytest

from wmr_adrc.planning import CircleObstacle, PlannerOptions, PlanningProblem, Room, plan
from wmr_adrc.planning.guess import gap_midlines


def two_discs(gap: float) -> PlanningProblem:
    """Discs of radius 0.3 m at x = 3, one above the other, ``gap`` [m] apart (surface to surface)."""
    lower = CircleObstacle((3.0, 1.485), 0.3, name="lower")
    upper = CircleObstacle((3.0, 1.485 + 0.6 + gap), 0.3, name="upper")
    return PlanningProblem(
        start=(0.5, 1.6, math.radians(20)),
        goal=(5.5, 2.3, math.radians(20)),
        duration=10.0,
        room=Room(0, 6, 0, 4),
        obstacles=(upper, lower),
        clearance=0.2,
    )


def test_gap_midline_only_for_open_gaps_the_grid_misses():
    h = 0.067
    assert gap_midlines(two_discs(0.415), 0.1, h) is not None
    pts = gap_midlines(two_discs(0.415), 0.1, h)
    # on the line across the middle of the gap (y = its centre), both ways from x = 3
    assert np.allclose(pts[:, 1], 1.485 + 0.3 + 0.2075, atol=1e-2)
    assert pts[:, 0].min() < 3.0 - 0.1 and pts[:, 0].max() > 3.0 + 0.1
    assert gap_midlines(two_discs(0.39), 0.1, h) is None  # closed: narrower than 2 x clearance
    assert gap_midlines(two_discs(0.7), 0.1, h) is None  # wide: the guarded grid sees it


def test_the_planner_takes_the_cheaper_route_through_a_tight_gap():
    problem = two_discs(0.415)
    ref = plan(problem)
    rep = ref.report
    assert rep.worst_penetration <= 1e-4
    # a multi-start through the middle of the gap (an independent descent)
    via = plan(problem, via=[(3.0, 1.485 + 0.3 + 0.2075)]).report.cost
    assert rep.cost <= 1.01 * via
    # and it does pass between the discs: at x = 3 the path is in the gap
    t = np.linspace(0.0, problem.duration, 10001)
    x, y = ref(t)
    j = int(np.argmin(np.abs(x - 3.0)))
    assert 1.485 + 0.3 + 0.2 - 1e-3 <= y[j] <= 1.485 + 0.3 + 0.415 - 0.2 + 1e-3
    # the routes round both discs cost at least 1.3 x more (routes=1 takes one of them)
    assert plan(problem, PlannerOptions(routes=1)).report.cost > 1.3 * rep.cost


@pytest.mark.parametrize("gap", [0.39])
def test_a_closed_gap_is_not_taken(gap):
    problem = two_discs(gap)
    ref = plan(problem)
    assert ref.report.worst_penetration <= 1e-4
    t = np.linspace(0.0, problem.duration, 10001)
    x, y = ref(t)
    j = int(np.argmin(np.abs(x - 3.0)))
    assert not (1.485 + 0.3 < y[j] < 1.485 + 0.3 + gap)
