"""Planner benchmark: the paper problem by python-control and by wmr_adrc.

Solves the Section 5 problem (q(0) = [0, 0, 45 deg] -> q(10) = [3.5, 5, -90 deg], room
0 <= x <= 4, 0 <= y <= 6, the default obstacles :data:`PAPER_OBSTACLES`, clearance
0.2 m) with

- python-control ``control.flatsys.point_to_point``: B-spline basis, SLSQP with
  finite-difference gradients, cost ``v^2 + w^2`` summed at the time points, room and
  obstacles as constraints at the time points;
- ``wmr_adrc.planning.plan``: CasADi/IPOPT with exact derivatives,
  collocation plus refinement on a 1 ms grid.

Both get the same boundary poses and the same fixed boundary speeds (python-control
needs the boundary inputs; its flat flag also fixes the boundary accelerations, from
``u = (v, w = 0)`` and ``v' = 0``). Our planner is also timed on the paper problem as
defined (free boundary speeds), cold (NLP construction included) and warm (cached), and
in fresh processes that load the compiled NLP from the disk cache; then the infeasible
room and the tight doors of issues 11 and 12 (in this process, and each in fresh processes
that load their compiled NLPs from the disk cache, as a repeated ``wmr-adrc plan`` does).
Each result is checked on the same dense 1 ms grid: worst obstacle penetration (into
the obstacle inflated by the clearance) and worst room violation.

Run: ``.venv/bin/python benchmarks/bench_planner.py [--repeat N] [--points M] [--repeats R] [--json PATH]``
(``--repeat``: timed plans in a run; ``--repeats``: whole runs, for medians and spread).
"""

from __future__ import annotations

import argparse
import math
import os
import platform
import statistics
import time
import warnings

import numpy as np

from results import add_arguments, run_and_save


def unicycle_flat_system():
    """The unicycle (1) as a python-control flat system: state (x, y, theta), input (v, w)."""
    import control.flatsys as fs

    def forward(x, u, params=None):
        c, s = math.cos(x[2]), math.sin(x[2])
        # (10)-(12) with v' = 0 (python-control's flag has no input derivatives)
        return [np.array([x[0], u[0] * c, -u[0] * u[1] * s]), np.array([x[1], u[0] * s, u[0] * u[1] * c])]

    def reverse(zflag, params=None):
        xd, yd, xdd, ydd = zflag[0][1], zflag[1][1], zflag[0][2], zflag[1][2]
        v = math.hypot(xd, yd)
        w = (xd * ydd - xdd * yd) / v**2 if v > 0 else 0.0
        return np.array([zflag[0][0], zflag[1][0], math.atan2(yd, xd)]), np.array([v, w])

    def update(t, x, u, params=None):
        return np.array([u[0] * math.cos(x[2]), u[0] * math.sin(x[2]), u[1]])

    return fs.FlatSystem(forward, reverse, update, inputs=2, outputs=None, states=3)


def solve_python_control(problem, points: int, intervals: int = 10, degree: int = 5):
    """python-control point_to_point on ``problem`` (fixed boundary speeds); returns (traj, seconds)."""
    import control.flatsys as fs
    from scipy.optimize import NonlinearConstraint

    sys = unicycle_flat_system()
    T = problem.duration
    timepts = np.linspace(0.0, T, points)
    basis = fs.BSplineFamily(np.linspace(0.0, T, intervals + 1), degree, vars=2)
    r, c = problem.room, problem.clearance

    n = len(problem.obstacles)
    # plain-math distances (the same as signed_distance), so our callback does not slow python-control down
    geo = []
    for o in problem.obstacles:
        if o.kind == "circle":
            geo.append((o.center[0], o.center[1], 0.0, 0.0, o.radius))
        else:
            geo.append((*o.center, *o.half_size, 0.0))

    def room_and_obstacles(x, u):  # one constraint function (python-control needs equal-length bounds)
        out = [x[0], x[1]]
        for cx, cy, hx, hy, rad in geo:
            qx, qy = abs(x[0] - cx) - hx, abs(x[1] - cy) - hy
            out.append(math.hypot(max(qx, 0.0), max(qy, 0.0)) + min(max(qx, qy), 0.0) - rad)
        return np.array(out)

    constraints = [
        (
            NonlinearConstraint,
            room_and_obstacles,
            np.array([r.xmin, r.ymin] + [c] * n),
            np.array([r.xmax, r.ymax] + [np.inf] * n),
        )
    ]
    t0 = time.perf_counter()
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        traj = fs.point_to_point(
            sys,
            timepts,
            np.array(problem.start),
            np.array([problem.start_speed, 0.0]),
            np.array(problem.goal),
            np.array([problem.goal_speed, 0.0]),
            integral_cost=lambda x, u: u[0] ** 2 + u[1] ** 2,
            trajectory_constraints=constraints,
            basis=basis,
            minimize_method="SLSQP",
        )
    return traj, time.perf_counter() - t0


def dense_check(xy: np.ndarray, problem) -> tuple[float, float]:
    """Worst penetration into an inflated obstacle and worst room violation [m] of positions (2, n)."""
    pen = max(max(0.0, problem.clearance - float(o.signed_distance(xy[0], xy[1]).min())) for o in problem.obstacles)
    room = float(np.max(problem.room.violation(xy[0], xy[1])))
    return pen, room


def fresh_process_times(n: int) -> dict:
    """Plan time and whole-process wall time [s] of ``n`` fresh processes planning the paper problem.

    Every structure the paper plan uses (its route classes' screening NLP and the full
    one) is compiled into the user cache directory first (as a previous run's helpers
    would have), so each process loads them instead of building the NLPs.
    """
    import subprocess
    import sys

    from wmr_adrc import planning

    planning.plan(planning.paper_problem(), cache=planning.SolverCache(compile="wait"))
    code = (
        "from wmr_adrc import planning; r = planning.plan(planning.paper_problem()); "
        "print(r.report.solve_time, r.report.loaded)"
    )
    plan_t, wall, loaded = [], [], []
    for _ in range(n):
        t0 = time.perf_counter()
        out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, check=True).stdout.split()
        wall.append(time.perf_counter() - t0)
        plan_t.append(float(out[0]))
        loaded.append(out[1] == "True")
    return {"plan": plan_t, "wall": wall, "loaded": loaded, **fresh_door_times(n)}


def fresh_door_times(n: int) -> dict:
    """Plan time [s] of ``n`` fresh processes planning each door (what ``wmr-adrc plan`` pays, disk cache warm)."""
    import subprocess
    import sys

    from wmr_adrc import planning

    out = {}
    here = os.path.dirname(os.path.abspath(__file__))
    for gap in (0.5, 0.42):
        planning.plan(door(gap), cache=planning.SolverCache(compile="wait"))
        code = (
            f"import sys; sys.path.insert(0, {here!r}); import bench_planner; from wmr_adrc import planning; "
            f"r = planning.plan(bench_planner.door({gap})); print(r.report.solve_time, r.report.loaded)"
        )
        times = []
        for _ in range(n):
            res = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, check=True)
            times.append(float(res.stdout.split()[0]))
        out[f"door_{gap}"] = times
    return out


def door(gap: float, clearance: float = 0.2):
    """Paper room cut at y = 3 by two benches from the walls to a door of width ``gap`` [m] at x = 2."""
    from wmr_adrc import planning

    obs = (
        planning.RectangleObstacle(-1.0, 2.0 - gap / 2, 2.9, 3.1, name="left bench"),
        planning.RectangleObstacle(2.0 + gap / 2, 5.0, 2.9, 3.1, name="right bench"),
    )
    return planning.paper_problem(obstacles=obs, clearance=clearance, start=(0.5, 0.5, math.radians(45.0)))


def hard_cases() -> tuple[list[str], dict]:
    """Timings of the issues' hard cases: an infeasible room, and tight doors (cold in-process, then warm)."""
    from wmr_adrc import planning
    from wmr_adrc.errors import PlanningError

    w = (4.0 - 3 * 0.2) / 2  # two benches leaving three 0.2 m gaps, clearance 0.5 m: infeasible
    blocked = planning.paper_problem(
        obstacles=(
            planning.RectangleObstacle(0.2, 0.2 + w, 2.9, 3.1, name="left bench"),
            planning.RectangleObstacle(0.4 + w, 0.4 + 2 * w, 2.9, 3.1, name="right bench"),
        ),
        clearance=0.5,
        start=(0.5, 0.5, math.radians(45.0)),
    )
    lines, nums = [], {}
    t0 = time.perf_counter()
    try:
        planning.plan(blocked)
        lines.append("infeasible room: NOT refused")
    except PlanningError as exc:
        ms = 1e3 * (time.perf_counter() - t0)
        nums["infeasible_refusal_ms"] = ms
        lines.append(f"infeasible room (0.2 m gaps, clearance 0.5 m): refused in {ms:.0f} ms ({exc})")
    cache = planning.SolverCache(directory=None)
    for gap in (0.5, 0.42):
        for label in ("cold", "warm"):
            t0 = time.perf_counter()
            rep = planning.plan(door(gap), cache=cache).report
            dt = time.perf_counter() - t0
            if label == "warm":
                nums[f"door_{gap}_warm_s"] = dt
            lines.append(
                f"door {gap} m (clearance 0.2 m), {label}: {dt:.2f} s, {rep.rounds} solves, "
                f"{rep.iterations} IPOPT iterations, {rep.collocation_points} collocation points, "
                f"worst penetration {rep.worst_penetration:.1e} m"
            )
    return lines, nums


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--repeat", type=int, default=15, help="timed runs of our planner (median reported)")
    ap.add_argument("--pc-repeat", type=int, default=3, help="timed runs of python-control")
    ap.add_argument("--points", type=int, default=41, help="python-control time points")
    ap.add_argument("--fresh", type=int, default=5, help="fresh processes planning the paper problem (and each door)")
    ap.add_argument("--speeds", type=float, nargs=2, default=(0.5, 0.3), help="fixed boundary speeds [m/s]")
    add_arguments(ap)
    run_and_save("bench_planner", measure, ap.parse_args(argv), UNITS)
    return 0


UNITS = {
    "ours_ms": "ms",
    "ours_free_ms": "ms",
    "ours_cold_s": "s",
    "ours_free_cold_s": "s",
    "python_control_s": "s",
    "ratio_python_control": "x",
    "ours_penetration_m": "m",
    "python_control_penetration_m": "m",
    "fresh_plan_ms": "ms",
    "fresh_process_s": "s",
    "infeasible_refusal_ms": "ms",
    "door_0.5_warm_s": "s",
    "door_0.5_fresh_s": "s",
    "door_0.42_fresh_s": "s",
    "door_0.42_warm_s": "s",
}


def measure(args) -> dict:
    """One run of the benchmark; the numbers of the README table."""
    from wmr_adrc import planning

    load_before = os.getloadavg()[0]
    grid = planning.check_grid(10.0, 1e-3)
    fixed = planning.paper_problem(start_speed=args.speeds[0], goal_speed=args.speeds[1])
    free = planning.paper_problem()

    # ours: the first call builds the NLP (cold, no disk cache); later calls reuse it (warm)
    rows = []
    for label, problem in (("fixed speeds", fixed), ("free speeds (paper default)", free)):
        t0 = time.perf_counter()
        res = planning.plan(problem, cache=planning.SolverCache(directory=None))
        cold = time.perf_counter() - t0
        times, cpu = [], []
        for _ in range(args.repeat):
            t0, c0 = time.perf_counter(), time.process_time()
            res = planning.plan(problem)
            times.append(time.perf_counter() - t0)
            cpu.append(time.process_time() - c0)
        pen, room = dense_check(res(grid), problem)
        rows.append(
            (
                f"wmr_adrc, {label}",
                statistics.median(times),
                min(times),
                statistics.median(cpu),
                cold,
                pen,
                room,
                res.report,
            )
        )

    fresh = fresh_process_times(args.fresh)
    hard, hard_nums = hard_cases()

    pc_times, pc_cpu, pc = [], [], None
    for _ in range(args.pc_repeat):
        c0 = time.process_time()
        traj, dt = solve_python_control(fixed, args.points)
        pc_cpu.append(time.process_time() - c0)
        pc_times.append(dt)
        pc = traj
    x, _u = pc.eval(grid)
    pc_pen, pc_room = dense_check(x[:2], fixed)
    pc_ok = getattr(pc, "success", None)

    print(
        f"machine: {platform.processor() or platform.machine()}, {os.cpu_count()} cores, load average "
        f"{load_before:.2f} before, {os.getloadavg()[0]:.2f} after; python {platform.python_version()}"
    )
    print("median/min: wall time; cpu: median process CPU time (less sensitive to other load on the machine)")
    print(
        f"problem: paper (Section 5), {len(fixed.obstacles)} obstacles, clearance {fixed.clearance} m, "
        f"dense check every 1 ms"
    )
    print()
    hdr = (
        f"{'planner':44s} {'median s':>9s} {'min s':>8s} {'cpu s':>8s} {'cold s':>8s} {'penetration m':>14s} "
        f"{'room viol. m':>13s}"
    )
    print(hdr)
    print("-" * len(hdr))
    pc_med = statistics.median(pc_times)
    print(
        f"{'python-control point_to_point, fixed speeds':44s} {pc_med:9.3f} {min(pc_times):8.3f} "
        f"{statistics.median(pc_cpu):8.3f} {'':>8s} {pc_pen:14.3e} {pc_room:13.3e}"
    )
    for label, med, mn, cpu_med, cold, pen, room, _rep in rows:
        print(f"{label:44s} {med:9.4f} {mn:8.4f} {cpu_med:8.4f} {cold:8.3f} {pen:14.3e} {room:13.3e}")
    print()
    if fresh["plan"]:
        p, w = sorted(fresh["plan"]), sorted(fresh["wall"])
        print(
            f"fresh process, paper problem, compiled NLP on disk ({sum(fresh['loaded'])}/{len(p)} loaded): plan time "
            f"median {1e3 * statistics.median(p):.0f} ms (min {1e3 * p[0]:.0f}, max {1e3 * p[-1]:.0f}); whole "
            f"process median {statistics.median(w):.2f} s; 150 ms target "
            f"{'met' if statistics.median(p) <= 0.15 else 'NOT met'}"
        )
    for gap in (0.5, 0.42):
        d = sorted(fresh.get(f"door_{gap}", []))
        if d:
            print(
                f"door {gap} m, fresh process, compiled NLPs on disk: plan time median {statistics.median(d):.2f} s "
                f"(min {d[0]:.2f}, max {d[-1]:.2f}); 1 s target {'met' if statistics.median(d) < 1.0 else 'NOT met'}"
            )
    for line in hard:
        print(line)
    ours = rows[0][1]
    print(f"ratio python-control / wmr_adrc (same problem, fixed speeds, medians): {pc_med / ours:.1f}x")
    print(f"python-control: success={pc_ok}, {args.points} time points, {args.pc_repeat} runs")
    for label, med, *_, rep in rows:
        print(
            f"{label}: {rep.rounds} round(s), {rep.iterations} IPOPT iterations, cost {rep.cost:.4f}, "
            f"100 ms target {'met' if med <= 0.1 else 'NOT met'} (median {1e3 * med:.0f} ms)"
        )
    return {
        "ours_ms": 1e3 * rows[0][1],
        "ours_free_ms": 1e3 * rows[1][1],
        "ours_cold_s": rows[0][4],
        "ours_free_cold_s": rows[1][4],
        "python_control_s": pc_med,
        "ratio_python_control": pc_med / ours,
        "ours_penetration_m": max(rows[0][5], rows[1][5]),
        "python_control_penetration_m": pc_pen,
        "fresh_plan_ms": 1e3 * statistics.median(fresh["plan"]) if fresh["plan"] else float("nan"),
        "fresh_process_s": statistics.median(fresh["wall"]) if fresh["wall"] else float("nan"),
        **{f"door_{g}_fresh_s": statistics.median(fresh[f"door_{g}"]) for g in (0.5, 0.42) if fresh.get(f"door_{g}")},
        **hard_nums,
    }


if __name__ == "__main__":
    raise SystemExit(main())
