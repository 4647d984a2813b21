"""Planner on random problems: does it solve and verify, how long does it take, and is its route the best?

Each problem: a room of 4-8 m by 4-8 m with its corner at a random offset, 1 to 6 random
circles and rectangles, start near the lower-left corner and goal near the upper-right
one with random headings, duration 8-20 s, clearance 0.2 m, start speed free or 0.3 m/s.

For each problem the planner runs as by default (every route class it finds, see
``PlannerOptions.routes``) and with ``routes=1`` (the class of its first guess only, as
before issue 12), and a multi-start baseline runs ``--starts`` descents from random
routes (start -> one or two random free points -> goal, ``plan(..., via=...)``). The
ratio of the planner's cost to the best cost found by anyone is printed per problem,
with the worst over all problems (issue 12 target: within 1 %). Not a test (minutes).

Run: ``.venv/bin/python benchmarks/stress_planner.py [--seed S] [--n N] [--starts M]``.
"""

from __future__ import annotations

import argparse
import math
import statistics
import time

import numpy as np


def random_problem(rng, max_obstacles: int = 6):
    from wmr_adrc.planning import CircleObstacle, PlanningProblem, RectangleObstacle, Room

    ox, oy = rng.uniform(-5, 5, size=2)
    room = Room(ox, ox + rng.uniform(4, 8), oy, oy + rng.uniform(4, 8))
    obstacles = []
    for i in range(rng.integers(1, max_obstacles + 1)):
        if rng.random() < 0.5:
            centre = (rng.uniform(room.xmin + 1, room.xmax - 1), rng.uniform(room.ymin + 1, room.ymax - 1))
            obstacles.append(CircleObstacle(centre, rng.uniform(0.2, 0.6), name=f"c{i}"))
        else:
            x, y = rng.uniform(room.xmin + 1, room.xmax - 2), rng.uniform(room.ymin + 1, room.ymax - 2)
            obstacles.append(RectangleObstacle(x, x + rng.uniform(0.2, 1), y, y + rng.uniform(0.2, 1), name=f"r{i}"))
    return PlanningProblem(
        start=(room.xmin + 0.5, room.ymin + 0.5, rng.uniform(-math.pi, math.pi)),
        goal=(room.xmax - 0.5, room.ymax - 0.5, rng.uniform(-math.pi, math.pi)),
        duration=rng.uniform(8, 20),
        room=room,
        obstacles=tuple(obstacles),
        clearance=0.2,
        start_speed=None if rng.random() < 0.5 else 0.3,
    )


def random_via(rng, problem):
    """One or two random points of the room that keep the clearance."""
    r = problem.room
    pts = []
    while len(pts) < rng.integers(1, 3):
        p = (rng.uniform(r.xmin, r.xmax), rng.uniform(r.ymin, r.ymax))
        if all(float(o.signed_distance(*p)) > problem.clearance + 0.05 for o in problem.obstacles):
            pts.append(p)
    return pts


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--seed", type=int, default=1)
    ap.add_argument("--n", type=int, default=20)
    ap.add_argument("--starts", type=int, default=12, help="random multi-starts per problem")
    ap.add_argument(
        "--only", type=int, nargs="*", help="run only these problems (indices; the others are drawn, not solved)"
    )
    args = ap.parse_args(argv)

    from wmr_adrc.errors import PlanningError
    from wmr_adrc.planning import PlannerOptions, plan

    rng = np.random.default_rng(args.seed)
    times, solved, ratios, ratios1 = [], 0, [], []
    for i in range(args.n):
        problem = random_problem(rng)
        if args.only is not None and i not in args.only:
            for _ in range(args.starts):  # draw what its multi-starts would draw, to keep the stream
                random_via(rng, problem)
            continue
        t0 = time.perf_counter()
        try:
            ref = plan(problem)
        except PlanningError as exc:
            print(f"{i:3d} FAILED  {exc}")
            continue
        times.append(time.perf_counter() - t0)
        solved += 1
        rep = ref.report
        try:
            one = plan(problem, PlannerOptions(routes=1)).report.cost
        except PlanningError:
            one = float("inf")
        starts = []
        for _ in range(args.starts):
            try:
                starts.append(plan(problem, via=random_via(rng, problem)).report.cost)
            except PlanningError:
                pass
        best = min([rep.cost, one, *starts])
        ratios.append(rep.cost / best)
        ratios1.append(one / best)
        tried = sum(1 for r in rep.routes if "cost" in r)
        print(
            f"{i:3d} solved  {len(problem.obstacles)} obstacles, {tried} class(es) solved, {rep.rounds:2d} solves, "
            f"{1e3 * times[-1]:6.0f} ms, cost {rep.cost:8.4f}, routes=1 {one:8.4f}, best of "
            f"{len(starts)} starts {min(starts, default=float('nan')):8.4f}, ratio {ratios[-1]:.4f}"
        )
    med = statistics.median(times) if times else float("nan")
    worst = max(times, default=float("nan"))
    print(f"solved and verified {solved}/{args.n}; median {1e3 * med:.0f} ms, worst {1e3 * worst:.0f} ms")
    if ratios:
        print(
            f"cost / best found: worst {max(ratios):.4f}, median {statistics.median(ratios):.4f} "
            f"(routes=1: worst {max(ratios1):.4f}); within 1 % on {sum(r <= 1.01 for r in ratios)}/{len(ratios)}"
        )
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
