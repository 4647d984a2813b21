"""The NLP (CasADi + IPOPT): built once per problem *structure*, kept by a :class:`SolverCache`.

Positions, obstacles, limits, duration and the collocation points are parameters of the
NLP, so refinement rounds and new problems of the same shape reuse one compiled solver.
What fixes the shape (:func:`structure`): degree, intervals, cost, quadrature points,
obstacles constrained per point, which limits are enabled, collocation slots per
interval, the IPOPT iteration limit and the solver's flavour (``"solve"``, or
``"screen"``: the looser IPOPT settings of a route class's screening solve).

CasADi is imported inside the functions that need it, so importing the package (and
every layer above it) does not pay for loading CasADi, and works without it (the
``planner`` extra): planning without it raises one line, ``the planner needs CasADi:
pip install "wmr-adrc[planner]"`` (:func:`wmr_adrc.extras.require`).
"""

from __future__ import annotations

import math
import time
from collections import OrderedDict
from dataclasses import dataclass
from typing import Any

import numpy as np
from numpy.typing import ArrayLike

from wmr_adrc.extras import require
from wmr_adrc.planning.basis import end_weights, gauss
from wmr_adrc.planning.problem import CircleObstacle, PlannerOptions, PlanningProblem
from wmr_adrc.trajectories.bspline import basis_matrices, clamped_knots

__all__ = [
    "DEFAULT_CACHE",
    "GUARD",
    "SCREEN_OPTIONS",
    "SPARE_SLOTS",
    "Nlp",
    "SolverCache",
    "build",
    "ipopt_options",
    "nlp_params",
    "obstacle_rows",
    "sizes",
    "solve_once",
    "structure",
]

_BIG = 1e4  # added to the constraints of unused collocation slots (makes them inactive)
#: the energy cost's domain guard: no quadrature point slower than GUARD * min_speed (see :func:`build`)
GUARD = 0.5
SPARE_SLOTS = 3  # spare collocation slots per knot interval, added when refinement needs them
_WARM_OPTIONS: dict[str, Any] = {
    "ipopt.warm_start_init_point": "yes",
    "ipopt.mu_init": 1e-6,
    "ipopt.warm_start_bound_push": 1e-8,
    "ipopt.warm_start_mult_bound_push": 1e-8,
    "ipopt.warm_start_slack_bound_push": 1e-8,
    "ipopt.mu_strategy": "monotone",
}


@dataclass
class Nlp:
    """One NLP: its IPOPT solver, sizes, the constraint lower bounds, and where it came from."""

    solver: Any  # a casadi.Function (IPOPT)
    problem: dict | None  # the CasADi NLP (None when loaded from a compiled library)
    options: dict
    n_coef: int
    per: int
    n_near: int
    n_g: int
    g_lo: np.ndarray
    build_time: float
    library: object = None  # path of the compiled library it was loaded from, if any
    _warm: object = None

    @property
    def warm_solver(self) -> Any:
        """The same NLP with IPOPT's warm-start options (made when a refinement round needs it)."""
        if self._warm is None:
            ca = require("casadi", "the planner")

            source: Any = self.problem if self.library is None else str(self.library)
            self._warm = ca.nlpsol("wmr_planner_warm", "ipopt", source, {**self.options, **_WARM_OPTIONS})
        return self._warm


#: IPOPT settings of a screening solve (:data:`~wmr_adrc.planning.planner.SCREEN_MARGIN`
#: covers the cost they leave): tolerance 1e-3 instead of 1e-8.
SCREEN_OPTIONS: dict[str, Any] = {"ipopt.tol": 1e-3}


def ipopt_options(max_iter: int, flavour: str = "solve") -> dict:
    """IPOPT options of the planner's cold-start solver (``flavour="screen"``: of a screening solve)."""
    opts = {
        "ipopt.print_level": 0,
        "ipopt.sb": "yes",
        "print_time": 0,
        "ipopt.max_iter": max_iter,
        "ipopt.tol": 1e-8,
        "ipopt.honor_original_bounds": "yes",
        "ipopt.mu_strategy": "adaptive",
    }
    return {**opts, **SCREEN_OPTIONS} if flavour == "screen" else opts


def sizes(key: tuple) -> dict:
    """Sizes of the NLP of structure ``key``: variables ``x``, parameters ``p``, constraints ``g``."""
    k, nint, _cost, _nq, n_near, flags, per, _max_iter, _flavour = key
    n, n_slots = nint + k, nint * per
    n_p = 1 + 8 + 1 + 5 + 3 * n_slots * (k + 1) + n_slots + 5 * n_near * n_slots
    rows = n_near + 1 + int(flags[0]) + 2 * int(flags[1]) + 4 * int(flags[2])
    n_g = rows * n_slots + (nint * _nq if _cost != "acceleration" else 0)  # + the quadrature points' guard
    return {"x": 2 * (n - 4) + 2, "p": n_p, "g": n_g, "n_coef": n}


class SolverCache:
    """NLPs by structure: in memory (least recently used forgotten beyond ``size``) and on disk.

    Planning is deterministic given the structure, so a solver built once serves every
    later problem of the same shape. On a miss in memory, a compiled library of the
    structure is loaded from ``directory`` if there is a valid one (a few ms); otherwise
    the NLP is built (0.2-0.4 s) and, with ``compile="background"``, a detached helper
    compiles it for the next process (:mod:`wmr_adrc.planning.compiled`).
    :data:`DEFAULT_CACHE` is the one :func:`~wmr_adrc.planning.plan` uses unless given
    another; ``clear()`` empties its memory (to time a cold start).

    Parameters
    ----------
    size : int
        Structures kept in memory, >= 1.
    directory : path, "user" or None
        Where compiled libraries live; ``"user"`` (default): the user cache directory,
        looked up at each miss (:func:`~wmr_adrc.planning.compiled.default_directory`,
        which honours ``WMR_ADRC_CACHE_DIR`` and ``XDG_CACHE_HOME``); None: memory only.
    compile : {"background", "wait", "never"}
        What to do when a structure is not on disk: queue it for the detached helper
        (one compiles at a time per directory), compile it now and load it (slow:
        seconds), or not at all. ``WMR_ADRC_COMPILE=0`` makes the first two the third.
    """

    def __init__(self, size: int = 16, directory="user", compile: str = "background"):
        if compile not in ("background", "wait", "never"):
            raise ValueError(f"SolverCache.compile: must be background, wait or never, got {compile!r}")
        self.size = int(size)
        self.directory = directory
        self.compile = compile
        self._nlps: OrderedDict[tuple, Nlp] = OrderedDict()

    def _dir(self):
        import pathlib

        from wmr_adrc.planning.compiled import default_directory

        if self.directory is None:
            return None
        return default_directory() if self.directory == "user" else pathlib.Path(self.directory)

    def get(self, key: tuple) -> tuple[Nlp, str]:
        """``(nlp, source)``: the NLP of structure ``key`` and where it came from.

        ``source`` is ``"memory"`` (cached in this process), ``"disk"`` (loaded from a
        compiled library) or ``"built"`` (constructed now).
        """
        nlp = self._nlps.get(key)
        if nlp is not None:
            self._nlps.move_to_end(key)
            return nlp, "memory"
        directory = self._dir()
        nlp = _from_disk(directory, key) if directory is not None else None
        source = "disk"
        if nlp is None and self.compile == "wait" and directory is not None:
            from wmr_adrc.planning.compiled import schedule

            schedule(directory, key, wait=True)
            nlp = _from_disk(directory, key)
        if nlp is None:
            nlp, source = build(key), "built"
            if self.compile == "background" and directory is not None:
                from wmr_adrc.planning.compiled import schedule

                schedule(directory, key)
        self._nlps[key] = nlp
        while len(self._nlps) > self.size:
            self._nlps.popitem(last=False)  # forget the least recently used structure
        return nlp, source

    def clear(self) -> None:
        """Forget every NLP held in memory (compiled libraries on disk stay)."""
        self._nlps.clear()

    def __len__(self) -> int:
        return len(self._nlps)

    def __contains__(self, key) -> bool:
        return key in self._nlps


def _from_disk(directory, key: tuple) -> Nlp | None:
    """The NLP of ``key`` from a valid compiled library in ``directory``, or None."""
    from wmr_adrc.planning.compiled import load

    t0 = time.perf_counter()
    got = load(directory, key, ipopt_options(key[7], key[8]))
    if got is None:
        return None
    solver, lib = got
    want = sizes(key)
    have = {"x": solver.size1_in("x0"), "p": solver.size1_in("p"), "g": solver.size1_in("lbg")}
    if have != {k: want[k] for k in ("x", "p", "g")}:
        return None  # not the NLP it claims to be: rebuild
    k, nint, _c, _q, n_near, _f, per, _m, _fl = key
    return Nlp(
        solver,
        None,
        ipopt_options(key[7], key[8]),
        want["n_coef"],
        per,
        n_near,
        want["g"],
        np.zeros(want["g"]),
        time.perf_counter() - t0,
        library=lib,
    )


#: The process-wide cache :func:`~wmr_adrc.planning.plan` uses by default (disk: the user cache directory).
DEFAULT_CACHE = SolverCache()


def structure(problem: PlanningProblem, options: PlannerOptions, per: int, flavour: str = "solve") -> tuple:
    """What fixes the NLP's shape and its solver; everything else is a parameter."""
    flags = (problem.max_speed is not None, problem.max_angular_rate is not None, problem.max_wheel_speed is not None)
    n_near = min(len(problem.obstacles), options.obstacles_per_point)
    return (
        options.degree,
        options.intervals,
        options.cost,
        options.n_quadrature,
        n_near,
        flags,
        per,
        options.max_iter,
        flavour,
    )


def build(key: tuple) -> Nlp:
    """Construct the NLP and its two IPOPT instances (cold and warm start)."""
    ca = require("casadi", "the planner")

    t0 = time.perf_counter()
    k, nint, cost, nq, n_near, flags, per, max_iter, flavour = key
    knots = clamped_knots(1.0, nint, k)  # normalised time tau = t / T
    n = nint + k
    cxi, cyi = ca.SX.sym("cx", n - 4), ca.SX.sym("cy", n - 4)  # interior control points
    s0, s1 = ca.SX.sym("s0"), ca.SX.sym("s1")  # boundary speeds
    z = ca.vertcat(cxi, cyi, s0, s1)

    # parameters
    T = ca.SX.sym("T")
    bc = ca.SX.sym("bc", 8)  # x0 y0 cos0 sin0 x1 y1 cos1 sin1
    lam = ca.SX.sym("turn_weight")
    lim = ca.SX.sym("lim", 5)  # vmin vmax wmax r*wheelmax b
    # collocation slots: `per` slots in each knot interval, holding the values of the
    # k + 1 basis functions nonzero there (orders 0..2), so the Jacobian stays sparse
    n_slots = nint * per
    B = [ca.SX.sym(f"B{m}", n_slots, k + 1) for m in range(3)]
    mask = ca.SX.sym("mask", n_slots)
    # the n_near obstacles nearest to each slot, each as a rounded rectangle:
    # centre (cx, cy), half sizes (hx, hy), required distance d (a circle: hx = hy = 0, d = R + clearance)
    obs = [ca.SX.sym(f"obs{j}", n_slots, 5) for j in range(n_near)]
    p = ca.vertcat(T, bc, lam, lim, *[ca.vec(b) for b in B], mask, *[ca.vec(o) for o in obs])

    # boundary conditions by construction (see assemble): positions and velocities s (cos th, sin th)
    d0, d1 = end_weights(knots, k)
    cx = ca.vertcat(bc[0], bc[0] + T * s0 * bc[2] / d0, cxi, bc[4] - T * s1 * bc[6] / d1, bc[4])
    cy = ca.vertcat(bc[1], bc[1] + T * s0 * bc[3] / d0, cyi, bc[5] - T * s1 * bc[7] / d1, bc[5])
    g = []
    g_lo: list[float] = []

    # cost by Gauss-Legendre quadrature on each knot interval (in tau; dt = T dtau)
    tq, wt = gauss(np.linspace(0.0, 1.0, nint + 1), nq)
    Q1, Q2 = (ca.sparsify(ca.DM(M)) for M in basis_matrices(knots, k, tq, (1, 2)))
    X1, Y1 = ca.mtimes(Q1, cx), ca.mtimes(Q1, cy)
    X2, Y2 = ca.mtimes(Q2, cx), ca.mtimes(Q2, cy)
    W = ca.DM(wt)
    if cost == "acceleration":
        f = ca.dot(W, X2**2 + Y2**2) / T**3  # int x''^2 + y''^2 dt, x'' = X2 / T^2
    else:
        V2 = X1**2 + Y1**2
        cr = X1 * Y2 - X2 * Y1
        f = ca.dot(W, V2) / T + lam * ca.dot(W, cr**2 / V2**2) / T  # int v^2 + lam w^2 dt, (11)-(12)

    # path constraints at the collocation slots (inactive where mask = 0)
    off = _BIG * (1 - mask)

    def local(m, c):  # m-th tau-derivative at every slot
        return ca.vertcat(*[ca.mtimes(B[m][l * per : (l + 1) * per, :], c[l : l + k + 1]) for l in range(nint)])

    px, py = local(0, cx), local(0, cy)
    vx, vy = local(1, cx) / T, local(1, cy) / T
    ax, ay = local(2, cx) / T**2, local(2, cy) / T**2
    v2 = vx**2 + vy**2  # (11) squared
    cross = vx * ay - ax * vy  # w v^2, (12)
    rows = []
    for o in obs:
        # |u| smoothed as sqrt(u^2 + 1e-8) (error < 1e-4 m at the centre, < 1e-7 m beyond 5 cm)
        qx = ca.sqrt((px - o[:, 0]) ** 2 + 1e-8) - o[:, 2]
        qy = ca.sqrt((py - o[:, 1]) ** 2 + 1e-8) - o[:, 3]
        sd = ca.sqrt(ca.fmax(qx, 0) ** 2 + ca.fmax(qy, 0) ** 2 + 1e-14) + ca.fmin(ca.fmax(qx, qy), 0)
        rows.append(sd - o[:, 4])  # signed distance to the rectangle >= required distance
    vmin, vmax, wmax, wheel, bb = (lim[j] for j in range(5))
    rows.append(v2 - vmin**2)
    if flags[0]:
        rows.append(vmax**2 - v2)
    if flags[1]:
        rows += [wmax * v2 - cross, wmax * v2 + cross]
    if flags[2]:
        vv = ca.sqrt(v2)
        ww = cross / v2
        rows += [wheel - (vv + bb * ww), wheel + (vv + bb * ww), wheel - (vv - bb * ww), wheel + (vv - bb * ww)]
    for r_ in rows:
        g.append(r_ + off)
        g_lo += [0.0] * n_slots
    if cost != "acceleration":
        # a guard on the cost's domain (issue 21): w = cross / v^2 (12) is singular at v = 0 and
        # the quadrature evaluates it between the collocation slots that hold the speed floor,
        # so a descent could pinch the path into a cusp there (gradients of 1e5-1e7, IPOPT out
        # of iterations); each quadrature point keeps at least GUARD * v_min
        g.append(V2 / T**2 - (GUARD * vmin) ** 2)
        g_lo += [0.0] * len(tq)
    nlp = {"x": z, "p": p, "f": f, "g": ca.vertcat(*g)}
    opts = ipopt_options(max_iter, flavour)
    solver = ca.nlpsol("wmr_planner", "ipopt", nlp, opts)
    return Nlp(solver, nlp, opts, n, per, n_near, len(g_lo), np.array(g_lo), time.perf_counter() - t0)


def obstacle_rows(problem: PlanningProblem, options: PlannerOptions) -> np.ndarray:
    """Every obstacle as a rounded rectangle ``(cx, cy, hx, hy, d)``, shape (n_obs, 5)."""
    margin = problem.clearance + options.collocation_margin
    rows = []
    for o in problem.obstacles:
        if isinstance(o, CircleObstacle):
            rows.append([o.center[0], o.center[1], 0.0, 0.0, o.radius + margin])
        else:
            rows.append([*o.center, *o.half_size, margin])
    return np.array(rows).reshape(-1, 5)


def nlp_params(
    nlp: Nlp,
    problem: PlanningProblem,
    options: PlannerOptions,
    slot_tau: np.ndarray,
    mask: np.ndarray,
    knots: np.ndarray,
    c: np.ndarray,
) -> np.ndarray:
    """Parameter vector of the NLP.

    ``slot_tau``, ``mask`` have shape (intervals, per); ``c`` (2, n) are the current
    control points, used to give every slot the obstacles nearest to its point.
    """
    (x0, y0, th0), (x1, y1, th1) = problem.start, problem.goal
    bc = [x0, y0, math.cos(th0), math.sin(th0), x1, y1, math.cos(th1), math.sin(th1)]
    inf = 1e6
    dm = options.limit_margin  # limits tightened at the collocation points
    lim = [
        problem.min_speed + dm,
        (problem.max_speed or inf) - dm,
        (problem.max_angular_rate or inf) - dm,
        ((problem.max_wheel_speed or inf) - dm) * problem.wheel_radius,
        problem.half_track,
    ]
    k, nint, per = options.degree, options.intervals, nlp.per
    full = basis_matrices(knots, k, slot_tau.ravel(), (0, 1, 2))
    cols = np.repeat(np.arange(nint), per)[:, None] + np.arange(k + 1)[None, :]
    Bs = [np.take_along_axis(M, cols, axis=1) for M in full]
    near = []
    if nlp.n_near:
        geo = obstacle_rows(problem, options)
        xy = full[0] @ c.T  # slot points, shape (n_slots, 2)
        qx = np.abs(xy[:, 0, None] - geo[None, :, 0]) - geo[None, :, 2]
        qy = np.abs(xy[:, 1, None] - geo[None, :, 1]) - geo[None, :, 3]
        sd = np.hypot(np.maximum(qx, 0), np.maximum(qy, 0)) + np.minimum(np.maximum(qx, qy), 0) - geo[None, :, 4]
        order = np.argsort(sd, axis=1)[:, : nlp.n_near]
        near = [geo[order[:, j]].ravel(order="F") for j in range(nlp.n_near)]
    mask = np.asarray(mask, dtype=float).ravel()
    parts: list[ArrayLike] = [[problem.duration], bc, [options.turn_weight], lim]
    return np.concatenate(parts + [b.ravel(order="F") for b in Bs] + [mask] + near)


def solve_once(solver: Any, args: dict) -> tuple[dict, bool, str, int]:
    """One IPOPT run: ``(solution, success, return status, iterations)``."""
    sol = solver(**args)
    st = solver.stats()
    status = st.get("return_status", "unknown")
    ok = bool(st.get("success", False)) or status == "Solved_To_Acceptable_Level"
    return sol, ok, status, int(st.get("iter_count", 0))
