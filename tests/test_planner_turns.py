"""Route guesses that turn along an arc at an end the route leaves or reaches reversed (issue 12).

Stress problem 4 of ``stress_planner.py --n 8 --starts 8 --seed 2``: the goal, 0.5 m from
two walls, is to be reached heading about 180 deg away from the direction the routes come
from. The best path (cost 22.15, found by descents from random routes) turns right there,
over the top; the planner's guesses reversed at the goal's lead point (a cusp), their
descents fell into the left turn or stopped after 300 IPOPT iterations, and it returned
24.56 (1.109 x the best). Now such an end is guessed along an arc, the short way round.
"""

from __future__ import annotations

import math

import numpy as np
import pytest

from wmr_adrc.planning import CircleObstacle, PlannerOptions, PlanningProblem, RectangleObstacle, Room, plan
from wmr_adrc.planning.guess import SHARP_TURN, collides, end_turns, turn_arc
from wmr_adrc.planning.verify import spline_cost

REVERSED = PlanningProblem(
    start=(-2.964, -0.173, -2.589),
    goal=(2.426, 6.783, -2.194),
    duration=8.536,
    start_speed=0.3,
    room=Room(-3.464, 2.926, -0.673, 7.283),
    obstacles=(
        RectangleObstacle(0.885, 1.564, 1.544, 2.092, name="r0"),
        CircleObstacle((-2.177, 1.332), 0.343, name="c1"),
    ),
    clearance=0.2,
)


@pytest.mark.parametrize("d", [1, -1])
def test_turn_arc_leaves_along_the_heading_and_heads_for_the_target(d):
    problem = PlanningProblem(start=(1.0, 1.0, 0.0), goal=(5.0, 4.0, 0.0), duration=10.0, room=Room(0, 6, 0, 5))
    a, theta, target = np.array([3.0, 2.5]), math.radians(30.0), np.array([0.5, 2.0])
    arc = turn_arc(problem, a, theta, target, d, 1.0)
    assert arc is not None
    np.testing.assert_allclose(arc[0], a, atol=1e-12)
    first = (arc[1] - arc[0]) / np.linalg.norm(arc[1] - arc[0])  # a chord: within half its angle of the tangent
    assert first @ [math.cos(theta), math.sin(theta)] > math.cos(0.2)
    seg = np.diff(arc, axis=0)
    turning = seg[:-1, 0] * seg[1:, 1] - seg[:-1, 1] * seg[1:, 0]
    assert np.all(d * turning > 0)  # turns one way only, the one asked for
    exit_dir = seg[-1] / np.linalg.norm(seg[-1])
    to_target = (target - arc[-1]) / np.linalg.norm(target - arc[-1])
    assert exit_dir @ to_target > math.cos(0.2)
    radius = np.linalg.norm(arc - arc.mean(0), axis=1)  # not exact (an arc's mean is not its centre): spread
    assert radius.max() <= 2.0 + 1e-9
    assert problem.room.violation(arc[:, 0], arc[:, 1]).max() <= 0.0


def test_turn_arc_shrinks_to_fit_and_gives_up_when_nothing_fits():
    wall = PlanningProblem(start=(0.5, 0.5, 0.0), goal=(3.0, 3.0, 0.0), duration=10.0, room=Room(0, 4, 0, 4))
    a = np.array([0.5, 0.5])
    arc = turn_arc(wall, a, math.radians(225.0), np.array([3.0, 3.0]), -1, 1.0)  # heading into the corner
    assert arc is not None
    assert wall.room.violation(arc[:, 0], arc[:, 1]).max() <= 0.0
    assert np.ptp(arc, axis=0).max() < 1.0  # a radius of 1 m does not fit 0.5 m from the walls
    tight = PlanningProblem(start=(0.05, 0.05, 0.0), goal=(3.0, 3.0, 0.0), duration=10.0, room=Room(0, 4, 0, 4))
    assert turn_arc(tight, np.array([0.05, 0.05]), math.radians(225.0), np.array([3.0, 3.0]), -1, 1.0) is None


@pytest.fixture(scope="module")
def reversed_plan():
    return plan(REVERSED)


def test_a_reversed_end_turns_along_an_arc_the_short_way(reversed_plan):
    (x0, y0, _), (x1, y1, th1) = REVERSED.start, REVERSED.goal
    turn = (th1 - math.atan2(y1 - y0, x1 - x0) + math.pi) % (2 * math.pi) - math.pi
    assert abs(turn) > SHARP_TURN  # the straight approach arrives reversed
    route = np.array([REVERSED.start[:2], [-3.2, 1.0], [0.5, 6.0], REVERSED.goal[:2]])
    names, turned = end_turns(REVERSED, PlannerOptions(), route, 0)
    assert names == ("", "right")  # the short way round: turn < 0, clockwise
    np.testing.assert_allclose(turned[[0, -1]], route[[0, -1]], atol=1e-12)
    arrive = turned[-1] - turned[-2]
    assert arrive @ [math.cos(th1), math.sin(th1)] > 0.99 * np.linalg.norm(arrive)  # along the goal heading
    assert not collides(REVERSED, turned[:, 0], turned[:, 1], 0.0).any()
    rep = reversed_plan.report
    assert rep.cost == min(r["cost"] for r in rep.routes if r["status"] == "solved")
    assert spline_cost(reversed_plan) == pytest.approx(rep.cost, rel=1e-12)


def test_reversed_goal_matches_multistart(reversed_plan):
    """Within 1 % of descents from routes of our choosing (24.56 before the arc guesses).

    Both routes start left of c1; one goes over the top, the other up the right wall. The
    descent from the second used to run out of IPOPT's iterations on some machines (a cusp
    forming between the collocation points, where the cost's w^2 = cross^2 / v^4 is
    singular): with the quadrature points' speed guard it solves, into the same class as
    the first (both pass left of r0 and c1), so a user's ``via`` plan does not fail there.
    """
    over_top = plan(REVERSED, via=[(-1.503, 5.875)]).report  # left of c1, then over the top
    right_side = plan(REVERSED, via=[(-1.693, 2.661)]).report  # left of c1, then up the right wall
    for rep in (over_top, right_side):
        assert rep.status == "solved" and rep.worst_penetration <= PlannerOptions().penetration_tolerance
    assert over_top.routes[0]["sides"] == right_side.routes[0]["sides"] == {"r0": "left", "c1": "left"}
    assert right_side.cost == pytest.approx(over_top.cost, rel=1e-3)  # one minimum (equal to 1e-10 here)
    assert reversed_plan.report.cost <= 1.01 * min(over_top.cost, right_side.cost)
    # the best of the stress run's multi-starts (22.15, seed 2, problem 4): within 0.1 %
    assert reversed_plan.report.cost == pytest.approx(22.142, rel=1e-3)


def door(gap: float) -> PlanningProblem:
    """The paper room cut at y = 3 by two benches, with a door of width ``gap`` [m] at x = 2."""
    from wmr_adrc.planning import paper_problem

    obs = (
        RectangleObstacle(-1.0, 2.0 - gap / 2, 2.9, 3.1, name="left bench"),
        RectangleObstacle(2.0 + gap / 2, 5.0, 2.9, 3.1, name="right bench"),
    )
    return paper_problem(obstacles=obs, clearance=0.2, start=(0.5, 0.5, math.radians(45.0)))


def test_a_single_class_descends_from_its_straight_guess_first():
    """The 0.5 m door: one class, reaching the goal 140 deg off its heading, so guessed along an arc.

    With no classes to rank, the planner descends from the straight guess (2 solves and 79-82
    IPOPT iterations before the quadrature guard, 4 and 153 with it, at a cost 0.06 % lower;
    from the arc guess the passage slid between the collocation points: 4 solves, 429
    iterations). Iteration counts differ between machines: the bound is the regression's.
    """
    from wmr_adrc.planning.guess import candidate_guesses
    from wmr_adrc.trajectories.bspline import clamped_knots

    problem, options = door(0.5), PlannerOptions()
    (cand,) = candidate_guesses(problem, options, clamped_knots(1.0, options.intervals, options.degree))
    assert cand.turns == ("", "right") and cand.base is not None
    rep = plan(problem).report
    assert rep.status == "solved" and len(rep.routes) == 1 and "turns" not in rep.routes[0]
    assert rep.rounds <= 4 and rep.iterations < 250
    assert rep.worst_penetration <= options.penetration_tolerance
    assert rep.cost == pytest.approx(5.968, rel=1e-3)  # 5.9662 with the guard, 5.9696 without


def test_a_single_class_falls_back_to_its_arc_guess(monkeypatch):
    """When the descent from the straight guess fails, the class descends from its arc guess."""
    import wmr_adrc.planning.planner as planner

    real, seen = planner._descend, []

    def failing_straight(problem, options, cache, knots_tau, knots_t, lbx, ubx, cand, *args, **kw):
        seen.append(cand.turns)
        att = real(problem, options, cache, knots_tau, knots_t, lbx, ubx, cand, *args, **kw)
        if not any(cand.turns):
            att.status = "failed"
        return att

    monkeypatch.setattr(planner, "_descend", failing_straight)
    rep = plan(door(0.5)).report
    assert seen == [("", ""), ("", "right")]
    assert rep.status == "solved" and rep.routes[0]["turns"] == ["", "right"]
