"""First guesses: the cheaper line-of-sight shortcut and room test give what the plain ones give."""

from __future__ import annotations

import math

import numpy as np
import pytest

from wmr_adrc.planning import CircleObstacle, PlanningProblem, RectangleObstacle, Room, paper_problem
from wmr_adrc.planning import guess as G


def shortcut_reference(problem, poly, h, guard):
    """The plain shortcut: every sample of every segment from the kept vertex tested."""
    keep = [0]
    while keep[-1] < len(poly) - 1:
        i = keep[-1]
        longest = float(np.max(np.linalg.norm(poly[i + 1 :] - poly[i], axis=1)))
        s = np.linspace(0.0, 1.0, int(longest / (0.5 * h)) + 2)
        seg = poly[i][None, None, :] + s[None, :, None] * (poly[i + 1 :] - poly[i])[:, None, :]
        clear = ~np.any(G.collides(problem, seg[..., 0], seg[..., 1], guard), axis=1)
        clear[0] = True
        keep.append(i + 1 + int(np.flatnonzero(clear)[-1]))
    return poly[keep]


def random_problem(rng):
    room = Room(0.0, rng.uniform(4, 8), 0.0, rng.uniform(4, 8))
    obstacles = []
    for i in range(rng.integers(1, 7)):
        if rng.random() < 0.5:
            c = (rng.uniform(1, room.xmax - 1), rng.uniform(1, room.ymax - 1))
            obstacles.append(CircleObstacle(c, rng.uniform(0.2, 0.6), name=f"c{i}"))
        else:
            x, y = rng.uniform(1, room.xmax - 2), rng.uniform(1, room.ymax - 2)
            obstacles.append(RectangleObstacle(x, x + rng.uniform(0.2, 1), y, y + rng.uniform(0.2, 1), name=f"r{i}"))
    return PlanningProblem(
        start=(0.5, 0.5, 0.0),
        goal=(room.xmax - 0.5, room.ymax - 0.5, 0.0),
        duration=10.0,
        room=room,
        obstacles=tuple(obstacles),
        clearance=0.2,
    )


def test_shortcut_same_as_testing_every_sample_on_the_paper_routes():
    problem = paper_problem()
    a, b = np.array(problem.start[:2]), np.array(problem.goal[:2])
    grid = G.OccupancyGrid(problem, a, b, extra=0.03)
    rays = G.class_obstacles(problem)
    # the raw grid routes of every class, as class_routes finds them before shortcutting
    routes = 0
    for _, poly in G.grid_routes(problem, grid, a, b, rays):
        for guard in (0.0, 0.5 * grid.extra):
            assert np.array_equal(
                G._shortcut(problem, poly, grid.h, guard), shortcut_reference(problem, poly, grid.h, guard)
            )
        routes += 1
    assert routes >= 4  # the paper problem's grid has routes of several classes


@pytest.mark.parametrize("seed", range(6))
def test_shortcut_same_as_testing_every_sample_on_random_polylines(seed):
    rng = np.random.default_rng(seed)
    problem = random_problem(rng)
    r = problem.room
    for _ in range(8):
        m = int(rng.integers(2, 60))
        # a random walk (with some long jumps) through the room, so some segments cut obstacles
        steps = rng.normal(scale=rng.choice([0.1, 0.5]), size=(m, 2))
        poly = np.cumsum(np.vstack([[problem.start[:2]], steps]), axis=0)
        poly = np.stack([np.clip(poly[:, 0], r.xmin, r.xmax), np.clip(poly[:, 1], r.ymin, r.ymax)], axis=1)
        h = float(rng.uniform(0.02, 0.1))
        guard = float(rng.choice([0.0, 0.01]))
        got = G._shortcut(problem, poly, h, guard)
        assert np.array_equal(got, shortcut_reference(problem, poly, h, guard))


def test_collides_room_test_is_room_violation():
    problem = PlanningProblem(
        start=(0.5, 0.5, 0.0), goal=(3.0, 3.0, 0.0), duration=10.0, room=Room(0.0, 4.0, -1.0, 6.0), obstacles=()
    )
    r = problem.room
    rng = np.random.default_rng(0)
    x = np.concatenate([rng.uniform(-1, 5, 500), [r.xmin, r.xmax, np.nextafter(r.xmax, 9), np.nextafter(r.xmin, -9)]])
    y = np.concatenate([rng.uniform(-2, 7, 500), [r.ymin, r.ymax, 2.0, 2.0]])
    assert np.array_equal(G.collides(problem, x, y, 0.0), r.violation(x, y) > 0)
    assert not G.collides(problem, r.xmax, r.ymax, 0.0)  # on the wall is inside (56)
    assert G.collides(problem, np.nextafter(r.xmax, 9), 0.0, 0.0)


def test_boundary_fit_from_a_kept_system_equals_a_fresh_one():
    problem = paper_problem()
    from wmr_adrc.trajectories.bspline import clamped_knots

    knots = clamped_knots(1.0, 10, 5)
    tau = np.linspace(0, 1, 401)
    pts = np.vstack([3.5 * tau + 0.1 * np.sin(7 * tau), 5.0 * tau**2])
    G._FIT_SYSTEMS.clear()
    first = G._boundary_fit(knots, 5, 10.0, tau, pts, problem, 0.4, 0.3, smooth=1e-5)
    again = G._boundary_fit(knots, 5, 10.0, tau, pts, problem, 0.4, 0.3, smooth=1e-5)
    assert np.array_equal(first, again)
    assert len(G._FIT_SYSTEMS) == 1
    # the boundary holds: positions, and headings along the velocity (clamped spline ends)
    (x0, y0, th0), (x1, y1, th1) = problem.start, problem.goal
    assert np.allclose(first[:, 0], [x0, y0], atol=1e-12) and np.allclose(first[:, -1], [x1, y1], atol=1e-12)
    d0, d1 = first[:, 1] - first[:, 0], first[:, -1] - first[:, -2]
    assert math.isclose(math.atan2(d0[1], d0[0]), th0, abs_tol=1e-9)
    assert math.isclose(math.atan2(d1[1], d1[0]), th1, abs_tol=1e-9)
