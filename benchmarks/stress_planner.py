"""Planner on random problems: how often it solves and verifies, and how long it takes.

Each problem: a room of 4-8 m by 4-8 m, 1 to 4 random circles and rectangles, start near
the lower-left corner and goal near the upper-right one with random headings, duration
8-20 s, clearance 0.2 m, start speed free or 0.3 m/s. Prints one line per problem and a
summary. Not a test (it takes a minute or two).

Run: ``.venv/bin/python benchmarks/stress_planner.py [--seed S] [--n N]``.
"""

from __future__ import annotations

import argparse
import math
import statistics
import time

import numpy as np


def random_problem(rng):
    from wmr_adrc.planning import CircleObstacle, PlanningProblem, RectangleObstacle, Room

    room = Room(0.0, rng.uniform(4, 8), 0.0, rng.uniform(4, 8))
    obstacles = []
    for _ in range(rng.integers(1, 5)):
        if rng.random() < 0.5:
            centre = (rng.uniform(1, room.xmax - 1), rng.uniform(1, room.ymax - 1))
            obstacles.append(CircleObstacle(centre, rng.uniform(0.2, 0.6)))
        else:
            x, y = rng.uniform(1, room.xmax - 2), rng.uniform(1, room.ymax - 2)
            obstacles.append(RectangleObstacle(x, x + rng.uniform(0.2, 1), y, y + rng.uniform(0.2, 1)))
    return PlanningProblem(
        start=(0.5, 0.5, rng.uniform(-math.pi, math.pi)),
        goal=(room.xmax - 0.5, room.ymax - 0.5, rng.uniform(-math.pi, math.pi)),
        duration=rng.uniform(8, 20),
        room=room,
        obstacles=tuple(obstacles),
        clearance=0.2,
        start_speed=None if rng.random() < 0.5 else 0.3,
    )


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--seed", type=int, default=1)
    ap.add_argument("--n", type=int, default=25)
    args = ap.parse_args(argv)

    from wmr_adrc.errors import PlanningError
    from wmr_adrc.planning import plan

    rng = np.random.default_rng(args.seed)
    times, solved = [], 0
    for i in range(args.n):
        problem = random_problem(rng)
        t0 = time.perf_counter()
        try:
            rep = plan(problem).report
        except PlanningError as exc:
            print(f"{i:3d} FAILED  {exc}")
            continue
        times.append(time.perf_counter() - t0)
        solved += 1
        print(f"{i:3d} solved  {rep.rounds} solve(s), {rep.iterations:4d} iterations, guess {rep.initial_guess:7s} "
              f"{1e3 * times[-1]:7.0f} ms, worst penetration {rep.worst_penetration:.1e} m")  # fmt: skip
    med = statistics.median(times) if times else float("nan")
    worst = max(times, default=float("nan"))
    print(f"solved and verified {solved}/{args.n}; median {1e3 * med:.0f} ms, worst {1e3 * worst:.0f} ms")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
