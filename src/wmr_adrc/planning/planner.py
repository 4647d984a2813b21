"""The plan loop: refuse what cannot be feasible, solve, check densely, refine, verify."""

from __future__ import annotations

import heapq
import math
import time
from dataclasses import dataclass, replace

import numpy as np
from numpy.typing import ArrayLike

from wmr_adrc.errors import ConfigError, PlanningError
from wmr_adrc.planning.basis import assemble, end_weights, interval_of, place_slots
from wmr_adrc.planning.guess import (
    Candidate,
    candidate_guesses,
    no_path_between,
    pinch_pairs,
    pinched,
    route_guess,
    sides,
    straight_guess,
)
from wmr_adrc.planning.nlp import DEFAULT_CACHE, SPARE_SLOTS, SolverCache, nlp_params, solve_once, structure
from wmr_adrc.planning.problem import PlannerOptions, PlanningProblem, Room
from wmr_adrc.planning.report import PlanReport
from wmr_adrc.planning.verify import dense_check, spline_cost
from wmr_adrc.trajectories.bspline import BSplineReference, clamped_knots

__all__ = ["SCREEN_COLLOCATION", "SCREEN_MARGIN", "SCREEN_START_PENETRATION", "START_ROUNDS", "plan"]

#: Collocation points per knot interval of a route class's screening solve (fewer than the
#: default 8: a smaller NLP, 0.5 instead of 0.9 ms of IPOPT's own work per iteration).
SCREEN_COLLOCATION = 4
#: A class is given the full descent unless its screening cost, less this fraction, is at
#: least the best verified cost (screening costs of the coarser collocation differed from
#: the full ones by -0.8 % to +0.2 % on the paper problem's classes).
SCREEN_MARGIN = 0.02
#: A screening solution that cuts more than this [m] into an inflated obstacle (between the
#: coarse points) has a cost too low to rank its class: the class is screened again on the
#: full collocation and ranked again, and descends from its guess. (A random 6-obstacle
#: problem's class screened at 8.24 cutting 0.18 m in; its descent from there failed after
#: 8 solves, 44 s; the best class costs 11.08.)
SCREEN_START_PENETRATION = 0.05
#: Most solves of a descent from a screening solution; unverified after them, the class
#: descends from its guess (with ``max_rounds``). On that problem another class's descent
#: from its screening solution (cutting 0.039 m in) stayed unverified after 8 solves (7.8 s)
#: where the one from its guess was verified after 2 (0.08 s).
START_ROUNDS = 3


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
    problem: PlanningProblem,
    options: PlannerOptions | None = None,
    *,
    cache: SolverCache | None = None,
    via: ArrayLike | None = None,
) -> BSplineReference:
    """Plan the optimal flat B-spline reference for ``problem``.

    Parameters
    ----------
    problem : PlanningProblem
    options : PlannerOptions, optional
    cache : SolverCache, optional
        Where built NLPs are kept; default :data:`~wmr_adrc.planning.nlp.DEFAULT_CACHE`,
        which queues each new NLP structure for a background C compile (one low-priority
        helper at a time, up to 1-2.5 GB of memory; ``WMR_ADRC_COMPILE=0`` turns it off;
        :mod:`wmr_adrc.planning.compiled`).
    via : array_like, shape (m, 2), optional
        Plan only from the route start -> these points [m] -> goal (the route the user
        means, or one start of a multi-start); default: the route classes of the grid.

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
            why = (
                f"the {label} heading points out of the room at the {label} pose: no {label} speed keeps the "
                f"spline in the room"
                if cap <= 0.0
                else f"the {label} speed must be <= {cap:.3g} m/s to keep the spline in the room, below the "
                f"{'given' if s is not None else 'minimum'} {lo:.3g} m/s"
            )
            _refuse(problem, f"infeasible: {why}", t_start)
        lbx = np.append(lbx, lo)
        ubx = np.append(ubx, hi)

    if via is not None:
        pts = np.asarray(via, dtype=float).reshape(-1, 2)
        if not np.all(np.isfinite(pts)):
            raise ConfigError("plan: via points must be finite (x, y) pairs")
        poly = np.vstack([problem.start[:2], pts, problem.goal[:2]])
        cr, r0, r1 = route_guess(problem, options, knots_tau, poly)
        length = float(np.sum(np.linalg.norm(np.diff(poly, axis=0), axis=1)))
        cands = [Candidate(cr, r0, r1, "via", 0, length, poly, pinched(problem, poly, pinch_pairs(problem)))]
    else:
        cands = candidate_guesses(problem, options, knots_tau)
    if cands[0].guess == "hermite (no grid path)":
        blockers = no_path_between(problem)
        if blockers is not None:  # proved on the relaxed grid: no path keeps the clearance
            names = ", ".join(problem.obstacles[i].name or f"{problem.obstacles[i].kind}{i}" for i in blockers)
            _refuse(
                problem,
                f"infeasible: no path from start to goal keeps the clearance {problem.clearance:g} m; "
                f"blocked by {names or 'the room walls'}",
                t_start,
                cands[0].guess,
            )

    # route classes: a screening solve of each (one solve on the coarser collocation of
    # SCREEN_COLLOCATION points per knot interval, no dense check), in order of length,
    # skipping a class whose estimate (J >= L^2 / T + turn_weight Theta^2 / T, with L and
    # Theta of its grid route shrunk for the guard band) cannot beat the best screening
    # cost; then the full descent (full collocation, refinement and verification) of the
    # classes in order of screening cost, each from its screening solution (one whose
    # coarse screening failed or cuts into an obstacle is screened again on the full
    # collocation and ranked again, then descends from its guess; so does one whose
    # descent from its screening solution fails), until the next screening cost, less
    # SCREEN_MARGIN, cannot beat the best verified cost
    best, first_fail, tried = None, None, []
    runs: list[_Descent] = []
    screened: list = []
    coarse = options
    arc_guess = None  # a single class's guess along end turns, tried if its straight guess fails
    if len(cands) == 1:  # nothing to choose between: the full descent at once
        cand = cands[0]
        if any(cand.turns) and cand.base is not None:
            # with no classes to rank, from the guess that reverses at its lead point first
            # (the arcs rank classes and rescue descents that fail): the 0.5 m door's route
            # reaches its goal 140 deg off the goal heading; from the arc guess the passage
            # slid between the collocation points round after round, 4 rounds and 429 IPOPT
            # iterations, against 2 and 82 from the straight one
            arc_guess, cand = cand, straight_guess(problem, options, knots_tau, cand)
        screened.append((_entry(problem, options, cand), None, cand))
    else:
        if options.collocation_per_interval > SCREEN_COLLOCATION:
            coarse = replace(options, collocation_per_interval=SCREEN_COLLOCATION)
        for cand in cands:
            entry = _entry(problem, options, cand)
            bound = entry["bound"]
            if len(screened) >= options.routes:
                break
            best1 = min((a.rep_kw["cost"] for _, a, _ in screened if a.status == "screened"), default=np.inf)
            if bound >= best1:
                tried.append({**entry, "status": "skipped (estimate)"})
                continue
            scr = _descend(problem, coarse, cache, knots_tau, knots_t, lbx, ubx, cand, 1, screen=True)
            runs.append(scr)
            screened.append((entry, scr, cand))

    def screen_cost(scr) -> float:
        return scr.rep_kw["cost"] if scr is not None and scr.status == "screened" else np.inf

    queue = [(screen_cost(scr), i, False, entry, scr, cand) for i, (entry, scr, cand) in enumerate(screened)]
    heapq.heapify(queue)

    def rescreen(i, entry, cand) -> None:
        """Screen a class again on the full collocation (from its guess) and rank it again."""
        scr = _descend(problem, options, cache, knots_tau, knots_t, lbx, ubx, cand, 1, screen=True)
        runs.append(scr)
        heapq.heappush(queue, (screen_cost(scr), i, True, entry, scr, cand))

    while queue:
        _, i, rescreened, entry, scr, cand = heapq.heappop(queue)
        start = None
        if scr is not None and scr.status == "screened":
            if best is not None and scr.rep_kw["cost"] * (1.0 - SCREEN_MARGIN) >= best.rep_kw["cost"]:
                tried.append({**entry, "status": "not refined", "first_cost": scr.rep_kw["cost"]})
                continue
            if not rescreened:
                if _penetration(problem, options, knots_t, scr.start[0]) > SCREEN_START_PENETRATION:
                    # cutting into an obstacle between the coarse points, its cost is too low to rank it
                    rescreen(i, entry, cand)
                    continue
                start = scr.start
        elif scr is not None and not rescreened and coarse is not options:
            # its coarse screening solve failed: screened again on the full collocation (a
            # random 4-obstacle problem's best class failed it after 300 iterations; capping
            # them at 100 lost another problem's best class, which needed more)
            rescreen(i, entry, cand)
            continue
        elif scr is not None and best is not None:  # its screening solve failed, another class is verified
            tried.append({**entry, "status": scr.status, "message": scr.message})
            continue
        most = options.max_rounds if start is None else min(options.max_rounds, START_ROUNDS)
        att = _descend(problem, options, cache, knots_tau, knots_t, lbx, ubx, cand, most, start=start)
        runs.append(att)
        if start is not None and att.status != "solved":  # from the screening solution it failed: from the guess
            again = _descend(problem, options, cache, knots_tau, knots_t, lbx, ubx, cand, options.max_rounds)
            runs.append(again)
            if again.status == "solved":
                att = again
        if arc_guess is not None and att.status != "solved":  # the single class from its arc guess
            again = _descend(problem, options, cache, knots_tau, knots_t, lbx, ubx, arc_guess, options.max_rounds)
            runs.append(again)
            if again.status == "solved":
                att, entry = again, _entry(problem, options, arc_guess)
        cost = att.rep_kw.get("cost", float("nan"))
        tried.append(
            {
                **entry,
                "status": att.status,
                "cost": cost,
                "first_cost": scr.rep_kw.get("cost") if scr is not None else None,
                "rounds": att.rounds,
                "sides": att.sides,
            }
        )
        if att.status == "solved" and (best is None or cost < best.rep_kw["cost"]):
            best = att
        elif att.status != "solved" and first_fail is None:
            first_fail = att
    iterations = sum(a.iterations for a in runs)
    rounds = sum(a.rounds for a in runs)
    built_any = any(a.built for a in runs)
    loaded_any = any(a.loaded for a in runs)
    tried.sort(key=lambda e: float(e["length"]))  # in the order of the classes' route lengths
    if best is None:
        assert first_fail is not None  # no candidate solved: the first failure is reported
        att = first_fail
        rep = PlanReport(
            status=att.status,
            solve_time=time.perf_counter() - t_start,
            built=built_any,
            loaded=loaded_any,
            message=att.message,
            routes=tried,
            **{**att.rep_kw, "rounds": rounds, "iterations": iterations},
        )
        raise PlanningError(att.error, rep.to_dict())
    rep = PlanReport(
        status="solved",
        solve_time=time.perf_counter() - t_start,
        built=built_any,
        loaded=loaded_any,
        routes=tried,
        **{**best.rep_kw, "rounds": rounds, "iterations": iterations},
    )
    ref = best.ref
    assert ref is not None
    ref.report, ref.problem = rep, problem
    return ref


@dataclass
class _Descent:
    """What one descent from one first guess gave."""

    status: str  # "solved", "unverified", "failed" or "infeasible"
    ref: BSplineReference | None
    rep_kw: dict
    iterations: int
    rounds: int
    built: bool
    loaded: bool
    message: str = ""
    error: str = ""
    sides: dict | None = None
    cand: object = None
    start: tuple | None = None  # a screening solve's solution: (control points (2, n), s0, s1)


def _penetration(problem: PlanningProblem, options: PlannerOptions, knots_t: np.ndarray, c: np.ndarray) -> float:
    """Worst penetration [m] into an inflated obstacle of the spline ``c``, checked every 10 ms."""
    ref = BSplineReference(knots_t, c, options.degree, problem.duration)
    return float(dense_check(ref, problem, 0.01)[0]["worst_penetration"])


def _entry(problem: PlanningProblem, options: PlannerOptions, cand) -> dict:
    """The report's entry of a route class: its signature, guess, route length and estimate."""
    bound = _estimate(problem, options, cand)
    entry = {"class": cand.signature, "guess": cand.guess, "length": cand.length, "bound": bound}
    if any(cand.turns):
        entry["turns"] = list(cand.turns)
    return entry


def _estimate(problem: PlanningProblem, options: PlannerOptions, cand) -> float:
    """Estimate from below of the cost of a route class: ``(0.9 L)^2 / T + turn_weight (0.5 Theta)^2 / T``.

    By Cauchy-Schwarz ``int v^2 dt >= L^2 / T`` and ``int w^2 dt >= Theta^2 / T`` for a path
    of length L and total absolute turning Theta; L is the length of the class's grid
    route (before end turns replaced its ends) and Theta the turning of the guess's route
    (heading changes at its corners and along its end turns, from the start heading, to
    the goal heading), shrunk by 10 % and 50 % because that route is a guarded polyline.
    """
    if cand.poly is None or len(cand.poly) < 2 or options.cost != "energy":
        return 0.0
    d = np.diff(cand.poly, axis=0)
    d = d[np.hypot(d[:, 0], d[:, 1]) > 1e-9]
    length = float(np.sum(np.hypot(d[:, 0], d[:, 1])))
    if getattr(cand, "base", None) is not None:
        # the route before its end turns (guess.end_turns): their arcs make it longer, which a
        # tighter turn of the same class need not be
        length = float(np.sum(np.linalg.norm(np.diff(cand.base, axis=0), axis=1)))
    ang = np.concatenate([[problem.start[2]], np.arctan2(d[:, 1], d[:, 0]), [problem.goal[2]]])
    turn = float(np.sum(np.abs((np.diff(ang) + np.pi) % (2 * np.pi) - np.pi)))
    T = problem.duration
    return (0.9 * length) ** 2 / T + options.turn_weight * (0.5 * turn) ** 2 / T


def _descend(
    problem, options, cache, knots_tau, knots_t, lbx, ubx, cand, max_rounds: int, *, screen=False, start=None
) -> _Descent:
    """Solve, check densely, refine, from one first guess; never raises for a failed solve.

    ``start``: ``(control points, s0, s1)`` to start from instead of the guess's (whose
    kind and cost stay the report's initial guess). ``screen``: one solve only, no dense
    check; status ``"screened"``, ``rep_kw["cost"]`` IPOPT's objective (the planner's
    quadrature of the cost) and ``start`` the solution.
    """
    k, T = options.degree, problem.duration
    if getattr(cand, "tight", False) and options.obstacles_per_point < 2 and max_rounds > 1:
        # through a pinch (guess.pinch_pairs) each point must keep clear of both obstacles:
        # with only its nearest one, the refinement flips between them round after round
        # (a screening solve, one round, does not refine: it keeps the smaller NLP)
        options = replace(options, obstacles_per_point=2)
    m = knots_tau.size - k - 1 - 4
    c0, guess = cand.c, cand.guess
    # the guess's cost, for the report (a screening solve's is not reported)
    initial_cost = float("nan") if screen else spline_cost(BSplineReference(knots_t, c0, k, T), options)
    s0, s1 = cand.s0, cand.s1
    if start is not None:
        c0, s0, s1 = start
    s0, s1 = float(np.clip(s0, lbx[-2], ubx[-2])), float(np.clip(s1, lbx[-1], ubx[-1]))
    z = z_init = np.clip(np.concatenate([c0[:, 2:-2].ravel(), [s0, s1]]), lbx, ubx)
    nint = options.intervals
    tau = np.linspace(0.0, 1.0, options.collocation_per_interval * nint + 1)
    per = options.collocation_per_interval + 1
    slots = place_slots(tau, nint, per)
    assert slots is not None  # evenly spaced: at most ``per`` points fall in an interval
    iterations, rounds, built_any, loaded_any = 0, 0, False, False
    lam: tuple | None = None
    rep_kw: dict = {"initial_cost": initial_cost, "initial_guess": guess}
    while True:
        rounds += 1
        nlp, source = cache.get(structure(problem, options, per, "screen" if screen else "solve"))
        built_any |= source == "built"
        loaded_any |= source == "disk"
        p = nlp_params(nlp, problem, options, slots[0], slots[1], knots_tau, assemble(z, problem, knots_tau, k))
        args = {"x0": z, "p": p, "lbx": lbx, "ubx": ubx, "lbg": nlp.g_lo, "ubg": np.inf}
        warm = lam is not None and lam[1].size == nlp.n_g
        if lam is not None and warm:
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
        if not ok:
            kind = "infeasible" if "Infeasible" in status else "failed"
            rep_kw.update(solver_status=status, collocation_points=int(slots[1].sum()))
            return _Descent(
                kind,
                None,
                rep_kw,
                iterations,
                rounds,
                built_any,
                loaded_any,
                f"IPOPT: {status}",
                f"planning failed: IPOPT returned {status} in round {rounds}",
                cand=cand,
            )
        z = np.asarray(sol["x"]).ravel()
        lam = (np.asarray(sol["lam_x"]).ravel(), np.asarray(sol["lam_g"]).ravel())
        c = assemble(z, problem, knots_tau, k)
        s0, s1 = float(z[2 * m]), float(z[2 * m + 1])
        if screen:
            rep_kw.update(cost=float(sol["f"]), solver_status=status)
            start = (c, s0, s1)
            return _Descent("screened", None, rep_kw, iterations, rounds, built_any, loaded_any, cand=cand, start=start)
        ref = BSplineReference(knots_t, c, k, T)
        chk, grid = dense_check(ref, problem, options.check_step)
        new = _new_points(grid, problem, options, rounds)
        done = chk["worst_penetration"] <= options.penetration_tolerance and (
            chk["limits"]["worst_violation"] <= options.limit_tolerance
        )
        rep_kw = dict(
            solver_status=status,
            collocation_points=int(slots[1].sum()),
            cost=spline_cost(ref, options),
            initial_cost=initial_cost,
            initial_guess=guess,
            start_speed=s0,
            goal_speed=s1,
            obstacles=chk["obstacles"],
            worst_penetration=chk["worst_penetration"],
            worst_room_violation=chk["worst_room_violation"],
            limits=chk["limits"],
            boundary_error=chk["boundary_error"],
            check_step=options.check_step,
        )
        if done or rounds >= max_rounds or new.size == 0:
            break
        grown = place_slots(new / T, nint, per, slots)
        if grown is None:  # an interval is full: a larger structure (cold start)
            need = int(np.bincount(interval_of(new / T, nint), minlength=nint).max())
            per = max(2 * per, per + need + SPARE_SLOTS)  # grow in big steps: every new size is a new NLP
            grown = place_slots(new / T, nint, per, slots)
            assert grown is not None  # per grew by at least ``need``: room for every new point
            lam = None
        slots = grown
    ok = done and chk["worst_room_violation"] <= 1e-9
    side = sides(problem, grid["x"], grid["y"])
    if ok:
        return _Descent("solved", ref, rep_kw, iterations, rounds, built_any, loaded_any, sides=side, cand=cand)
    return _Descent(
        "unverified",
        ref,
        rep_kw,
        iterations,
        rounds,
        built_any,
        loaded_any,
        "tolerances not met",
        f"planning failed: after {rounds} rounds the worst penetration is {rep_kw['worst_penetration']:.3g} m "
        f"and the worst limit violation {rep_kw['limits'].get('worst_violation', float('nan')):.3g}",
        side,
        cand,
    )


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
