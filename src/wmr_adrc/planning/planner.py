"""The plan loop: refuse what cannot be feasible, solve, check densely, refine, verify."""

from __future__ import annotations

import math
import time

import numpy as np

from wmr_adrc.errors import ConfigError, PlanningError
from wmr_adrc.planning.basis import assemble, end_weights, interval_of, place_slots
from wmr_adrc.planning.guess import initial_guess, no_path_between
from wmr_adrc.planning.nlp import DEFAULT_CACHE, SPARE_SLOTS, SolverCache, nlp_params, solve_once, structure
from wmr_adrc.planning.problem import PlannerOptions, PlanningProblem, Room
from wmr_adrc.planning.report import PlanReport
from wmr_adrc.planning.verify import dense_check, spline_cost
from wmr_adrc.trajectories.bspline import BSplineReference, clamped_knots

__all__ = ["plan"]


def _refuse(problem: PlanningProblem, msg: str, t_start: float, guess: str = ""):
    rep = PlanReport(status="infeasible", message=msg, solve_time=time.perf_counter() - t_start, initial_guess=guess)
    raise PlanningError(msg, rep.to_dict())


def _new_points(grid: dict, problem: PlanningProblem, options: PlannerOptions, rounds: int) -> np.ndarray:
    """Times [s] to add after a solve whose dense check found violations.

    For every stretch of consecutive violating samples: its worst time, its ends, and a
    uniform set with spacing ``h / 2^rounds`` (h: the initial collocation spacing) over the
    stretch widened by one such spacing on each side, so the local spacing shrinks
    geometrically where the path keeps cutting in (a path sliding round an obstacle's
    corner). A near-stop (speed below half of ``min_speed``: a cusp hiding between
    collocation points) gets a cluster of points around it.
    """
    x, y, t = grid["x"], grid["y"], grid["t"]
    h = problem.duration / (options.collocation_per_interval * options.intervals)
    hr = h / 2.0**rounds
    viols = []
    for o in problem.obstacles:
        viols.append((problem.clearance - o.signed_distance(x, y), options.penetration_tolerance))
    v = np.sqrt(grid["v2"])
    slow = problem.min_speed - v
    cluster = [np.zeros(0)]
    if slow.max() > 0.5 * problem.min_speed:
        cluster.append(t[int(np.argmax(slow))] + h * np.linspace(-1.0, 1.0, 9))
    viols.append((slow, options.limit_tolerance))
    if problem.max_speed is not None:
        viols.append((v - problem.max_speed, options.limit_tolerance))
    if problem.max_angular_rate is not None:
        viols.append((np.abs(grid["w"]) - problem.max_angular_rate, options.limit_tolerance))
    if problem.max_wheel_speed is not None:
        viols.append((grid["wheel"] - problem.max_wheel_speed, options.limit_tolerance))
    out = cluster
    for val, tol in viols:
        bad = val > tol
        if not bad.any():
            continue
        edges = np.flatnonzero(np.diff(np.concatenate([[0], bad.astype(np.int8), [0]])))
        for lo, hi in zip(edges[::2], edges[1::2]):
            a, b = t[lo] - hr, t[hi - 1] + hr
            m = min(12, int(np.ceil((b - a) / hr)) + 1)
            out.append(np.array([t[lo], t[lo + int(np.argmax(val[lo:hi]))], t[hi - 1]]))
            out.append(np.linspace(a, b, m))
    return np.unique(np.clip(np.concatenate(out), 0.0, problem.duration))


def plan(
    problem: PlanningProblem, options: PlannerOptions | None = None, *, cache: SolverCache | None = None
) -> BSplineReference:
    """Plan the optimal flat B-spline reference for ``problem``.

    Parameters
    ----------
    problem : PlanningProblem
    options : PlannerOptions, optional
    cache : SolverCache, optional
        Where built NLPs are kept; default :data:`~wmr_adrc.planning.nlp.DEFAULT_CACHE`.

    Returns
    -------
    BSplineReference
        The reference on ``[0, duration]``, with ``.report`` (a :class:`PlanReport`
        whose checks all passed) and ``.problem`` (``problem``) attached.

    Raises
    ------
    PlanningError
        If the start or goal is inside an inflated obstacle or outside the room, if
        IPOPT fails, or if the tolerances are not met within ``options.max_rounds``
        solves; ``err.report`` holds the report (as a dict).

    Examples
    --------
    >>> ref = plan(paper_problem())                      # doctest: +SKIP
    >>> ref.report.worst_penetration <= 1e-4             # doctest: +SKIP
    True
    """
    t_start = time.perf_counter()
    options = options or PlannerOptions()
    cache = DEFAULT_CACHE if cache is None else cache
    if not isinstance(problem, PlanningProblem):
        raise ConfigError(f"plan: problem must be a PlanningProblem, got {type(problem).__name__}")
    k, T = options.degree, problem.duration
    # refuse what cannot be feasible before solving
    for label, pose in (("start", problem.start), ("goal", problem.goal)):
        for i, o in enumerate(problem.obstacles):
            sd = float(o.signed_distance(pose[0], pose[1]))
            if sd < problem.clearance:
                _refuse(
                    problem,
                    f"infeasible: the {label} ({pose[0]:g}, {pose[1]:g}) is {sd:.3g} m from obstacle "
                    f"{o.name or i} ({o.kind}), less than the clearance {problem.clearance:g} m",
                    t_start,
                )
        if problem.room is not None and float(problem.room.violation(pose[0], pose[1])) > 0:
            _refuse(problem, f"infeasible: the {label} ({pose[0]:g}, {pose[1]:g}) is outside the room", t_start)

    knots_tau = clamped_knots(1.0, options.intervals, k)
    knots_t = clamped_knots(T, options.intervals, k)
    c0, s0, s1, guess = initial_guess(problem, options, knots_tau)
    if guess == "hermite (no grid path)":
        blockers = no_path_between(problem)
        if blockers is not None:  # proved on the relaxed grid: no path keeps the clearance
            names = ", ".join(problem.obstacles[i].name or f"{problem.obstacles[i].kind}{i}" for i in blockers)
            _refuse(
                problem,
                f"infeasible: no path from start to goal keeps the clearance {problem.clearance:g} m; "
                f"blocked by {names or 'the room walls'}",
                t_start,
                guess,
            )
    guess_ref = BSplineReference(knots_t, c0, k, T)
    initial_cost = spline_cost(guess_ref, options)

    # bounds: room box on the control points (convex hull => every t), boundary speeds
    n = knots_tau.size - k - 1
    m = n - 4
    inf = np.inf
    room = problem.room
    lbx = np.concatenate([np.full(m, room.xmin if room else -inf), np.full(m, room.ymin if room else -inf)])
    ubx = np.concatenate([np.full(m, room.xmax if room else inf), np.full(m, room.ymax if room else inf)])
    d0, d1 = end_weights(knots_tau, k)
    for label, pose, s, sign, d in (
        ("start", problem.start, problem.start_speed, 1.0, d0),
        ("goal", problem.goal, problem.goal_speed, -1.0, d1),
    ):
        cap = min(_speed_cap(pose[0], pose[1], pose[2], sign, T / d, room), problem.max_speed or inf)
        lo, hi = (s, s) if s is not None else (problem.min_speed, cap)
        if hi < lo:
            _refuse(problem, f"infeasible: the {label} heading leaves the room at once (the {label} speed "
                    f"must be <= {max(cap, 0.0):.3g} m/s to keep the spline in the room)", t_start)  # fmt: skip
        lbx = np.append(lbx, lo)
        ubx = np.append(ubx, hi)
    s0, s1 = float(np.clip(s0, lbx[-2], ubx[-2])), float(np.clip(s1, lbx[-1], ubx[-1]))
    z = np.concatenate([c0[:, 2:-2].ravel(), [s0, s1]])
    z = z_init = np.clip(z, lbx, ubx)

    nint = options.intervals
    tau = np.linspace(0.0, 1.0, options.collocation_per_interval * nint + 1)
    per = options.collocation_per_interval + 1
    slots = place_slots(tau, nint, per)
    iterations, rounds, built_any, loaded_any = 0, 0, False, False
    lam = None
    status = "not run"
    rep_kw: dict = {}
    while True:
        rounds += 1
        nlp, source = cache.get(structure(problem, options, per))
        built_any |= source == "built"
        loaded_any |= source == "disk"
        p = nlp_params(nlp, problem, options, slots[0], slots[1], knots_tau, assemble(z, problem, knots_tau, k))
        args = {"x0": z, "p": p, "lbx": lbx, "ubx": ubx, "lbg": nlp.g_lo, "ubg": np.inf}
        warm = lam is not None and lam[1].size == nlp.n_g
        if warm:
            args["lam_x0"], args["lam_g0"] = lam
        sol, ok, status, its = solve_once(nlp.warm_solver if warm else nlp.solver, args)
        iterations += its
        if not ok and warm:  # a warm start that fails is retried cold from the previous point
            args.pop("lam_x0"), args.pop("lam_g0")
            sol, ok, status, its = solve_once(nlp.solver, args)
            iterations += its
        if not ok and rounds > 1:  # a refinement round that fails is retried from the initial guess
            args["x0"] = z_init
            args["p"] = nlp_params(nlp, problem, options, slots[0], slots[1], knots_tau, c0)
            sol, ok, status, its = solve_once(nlp.solver, args)
            iterations += its
        if not ok and rounds == 1 and guess == "hermite":  # start again from the grid path
            c0, s0, s1, guess = initial_guess(problem, options, knots_tau, force_grid=True)
            initial_cost = spline_cost(BSplineReference(knots_t, c0, k, T), options)
            args["x0"] = z_init = np.clip(np.concatenate([c0[:, 2:-2].ravel(), [s0, s1]]), lbx, ubx)
            cz = assemble(z_init, problem, knots_tau, k)
            args["p"] = nlp_params(nlp, problem, options, slots[0], slots[1], knots_tau, cz)
            sol, ok, status, its = solve_once(nlp.solver, args)
            iterations += its
        if not ok:
            kind = "infeasible" if "Infeasible" in status else "failed"
            rep = PlanReport(status=kind, solver_status=status, rounds=rounds, iterations=iterations,
                             collocation_points=int(slots[1].sum()), initial_cost=initial_cost, initial_guess=guess,
                             solve_time=time.perf_counter() - t_start, built=built_any, loaded=loaded_any,
                             message=f"IPOPT: {status}")  # fmt: skip
            raise PlanningError(f"planning failed: IPOPT returned {status} in round {rounds}", rep.to_dict())
        z = np.asarray(sol["x"]).ravel()
        lam = (np.asarray(sol["lam_x"]).ravel(), np.asarray(sol["lam_g"]).ravel())
        c = assemble(z, problem, knots_tau, k)
        s0, s1 = float(z[2 * m]), float(z[2 * m + 1])
        ref = BSplineReference(knots_t, c, k, T)
        chk, grid = dense_check(ref, problem, options.check_step)
        new = _new_points(grid, problem, options, rounds)
        done = chk["worst_penetration"] <= options.penetration_tolerance and (
            chk["limits"]["worst_violation"] <= options.limit_tolerance
        )
        rep_kw = dict(
            solver_status=status, rounds=rounds, iterations=iterations, collocation_points=int(slots[1].sum()),
            cost=spline_cost(ref, options), initial_cost=initial_cost, initial_guess=guess, start_speed=s0,
            goal_speed=s1, obstacles=chk["obstacles"], worst_penetration=chk["worst_penetration"],
            worst_room_violation=chk["worst_room_violation"], limits=chk["limits"],
            boundary_error=chk["boundary_error"], check_step=options.check_step,
        )  # fmt: skip
        if done or rounds >= options.max_rounds or new.size == 0:
            break
        grown = place_slots(new / T, nint, per, slots)
        if grown is None:  # an interval is full: a larger structure (cold start)
            need = int(np.bincount(interval_of(new / T, nint), minlength=nint).max())
            per = max(2 * per, per + need + SPARE_SLOTS)  # grow in big steps: every new size is a new NLP
            grown = place_slots(new / T, nint, per, slots)
            lam = None
        slots = grown
    ok = done and chk["worst_room_violation"] <= 1e-9
    rep = PlanReport(
        status="solved" if ok else "unverified",
        solve_time=time.perf_counter() - t_start,
        built=built_any,
        loaded=loaded_any,
        message="" if ok else "tolerances not met",
        **rep_kw,
    )
    if not ok:
        raise PlanningError(
            f"planning failed: after {rounds} rounds the worst penetration is {rep.worst_penetration:.3g} m "
            f"and the worst limit violation {rep.limits.get('worst_violation', float('nan')):.3g}",
            rep.to_dict(),
        )
    ref.report, ref.problem = rep, problem
    return ref


def _speed_cap(x: float, y: float, theta: float, sign: float, scale: float, room: Room | None) -> float:
    """Largest boundary speed that keeps the control point next to an end inside the room.

    That point is ``(x, y) + sign * scale * s * (cos theta, sin theta)``; returns inf
    without a room, and a negative number if no speed > 0 fits (heading out of a wall).
    """
    if room is None:
        return np.inf
    cap = np.inf
    for pos, dirc, lo, hi in ((x, math.cos(theta), room.xmin, room.xmax), (y, math.sin(theta), room.ymin, room.ymax)):
        step = sign * scale * dirc
        if step > 1e-12:
            cap = min(cap, (hi - pos) / step)
        elif step < -1e-12:
            cap = min(cap, (lo - pos) / step)
    return cap


