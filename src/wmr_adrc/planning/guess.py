"""The first guess: the cubic Hermite between the poses, or a shortest path on an occupancy grid."""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
import scipy.interpolate  # noqa: F401  the splines' evaluator, loaded with the planner rather than in a plan's time
from numpy.typing import ArrayLike
from scipy.sparse import coo_matrix
from scipy.sparse.csgraph import connected_components, dijkstra

from wmr_adrc.planning.basis import gauss
from wmr_adrc.planning.problem import PlannerOptions, PlanningProblem
from wmr_adrc.trajectories.bspline import BSplineReference, basis_matrices, clamped_knots
from wmr_adrc.trajectories.polynomial import hermite_reference

__all__ = [
    "Candidate",
    "OccupancyGrid",
    "candidate_guesses",
    "class_obstacles",
    "class_routes",
    "collides",
    "crossings",
    "end_turns",
    "grid_routes",
    "gap_midlines",
    "grid_path",
    "initial_guess",
    "no_path_between",
    "pinch_pairs",
    "pinched",
    "route_guess",
    "sides",
    "signature",
    "turn_arc",
]


def _fit_system(knots: np.ndarray, k: int, tau_s: np.ndarray, smooth: float) -> tuple[np.ndarray, np.ndarray]:
    """``(B0, K)`` of :func:`_boundary_fit`: sample basis and KKT matrix, which depend on the grid only.

    Kept per (knots, degree, sample times, smoothing) in :data:`_FIT_SYSTEMS`, so the first
    guesses of every class (same knots and samples) build them once (the B-spline basis
    evaluations were most of a fit's cost).
    """
    key = (knots.tobytes(), k, tau_s.tobytes(), smooth)
    got = _FIT_SYSTEMS.get(key)
    if got is None:
        B0 = basis_matrices(knots, k, tau_s, (0,))[0]
        tq, wt = gauss(np.unique(knots), k + 1)
        Q2 = basis_matrices(knots, k, tq, (2,))[0]
        H = B0.T @ B0 + smooth * B0.shape[0] * (Q2.T * wt) @ Q2
        E0, E1 = basis_matrices(knots, k, [0.0, 1.0], (0, 1))
        A = np.vstack([E0, E1])  # positions at 0, 1; velocities (per tau) at 0, 1
        got = (B0, np.block([[H, A.T], [A, np.zeros((4, 4))]]))
        if len(_FIT_SYSTEMS) >= 8:
            _FIT_SYSTEMS.clear()
        _FIT_SYSTEMS[key] = got
    return got


_FIT_SYSTEMS: dict = {}


def _boundary_fit(knots, k, T, tau_s, pts, problem, s0, s1, smooth=1e-6) -> np.ndarray:
    """Least-squares spline through samples ``pts`` (2, m) at ``tau_s``, meeting the boundary exactly.

    Returns control points, shape (2, n). Minimises the sample misfit plus ``smooth``
    times the integral of the squared second derivative, subject to the four boundary
    conditions per axis (position and velocity at both ends).
    """
    n = knots.size - k - 1
    B0, K = _fit_system(np.asarray(knots, dtype=float), k, np.asarray(tau_s, dtype=float), smooth)
    out = np.empty((2, n))
    (x0, y0, th0), (x1, y1, th1) = problem.start, problem.goal
    rhs_all = [
        [x0, x1, T * s0 * math.cos(th0), T * s1 * math.cos(th1)],
        [y0, y1, T * s0 * math.sin(th0), T * s1 * math.sin(th1)],
    ]
    for i in range(2):
        rhs = np.concatenate([B0.T @ pts[i], rhs_all[i]])
        out[i] = np.linalg.solve(K, rhs)[:n]
    return out


def collides(problem: PlanningProblem, x: ArrayLike, y: ArrayLike, extra: float) -> np.ndarray:
    """Boolean mask: points closer than ``clearance + extra`` to an obstacle, or outside the room."""
    x, y = np.asarray(x), np.asarray(y)
    bad = np.zeros(x.shape, dtype=bool)
    for o in problem.obstacles:
        bad |= o.signed_distance(x, y) < problem.clearance + extra
    if (r := problem.room) is not None:  # Room.violation(x, y) > 0, without building the violation
        bad |= (x < r.xmin) | (x > r.xmax) | (y < r.ymin) | (y > r.ymax)
    return bad


class OccupancyGrid:
    """8-connected grid of the room (or of the obstacles' surroundings), obstacles inflated.

    A node is free if it keeps ``clearance + extra`` from every obstacle; an edge joins two
    free neighbours. ``extra > 0`` keeps a guard band (for a first guess); with
    ``extra = -h / sqrt(2)`` (:meth:`relaxed`) the grid over-approximates the free space:
    every continuous path that keeps the clearance maps to a grid path through the
    nodes nearest to it (signed distances are 1-Lipschitz, and the nearest node of a
    point is within ``h / sqrt(2)``), so *no* grid path proves that there is no path.
    """

    @staticmethod
    def bounds(problem: PlanningProblem, a: np.ndarray, b: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """Corners of the gridded box: the room, or the obstacles' centres and a, b widened by 1 m."""
        if problem.room is not None:
            return np.array([problem.room.xmin, problem.room.ymin]), np.array([problem.room.xmax, problem.room.ymax])
        ext = [np.array(o.center) for o in problem.obstacles]
        allp = np.vstack([np.array([a, b]), *ext]) if ext else np.array([a, b])
        return allp.min(0) - 1.0, allp.max(0) + 1.0

    @classmethod
    def spacing(cls, problem: PlanningProblem, a: np.ndarray, b: np.ndarray, cells: int = 90) -> float:
        """Node spacing h [m] of the grid with ``cells`` cells along its longer side."""
        lo, hi = cls.bounds(problem, a, b)
        return float(np.max(hi - lo)) / cells

    def __init__(
        self,
        problem: PlanningProblem,
        a,
        b,
        extra: float | None = None,
        cells: int = 90,
        carve: np.ndarray | None = None,
    ):
        lo, hi = self.bounds(problem, a, b)
        h = float(np.max(hi - lo)) / cells
        nx, ny = int(np.ceil((hi[0] - lo[0]) / h)) + 1, int(np.ceil((hi[1] - lo[1]) / h)) + 1
        gx, gy = np.meshgrid(lo[0] + h * np.arange(nx), lo[1] + h * np.arange(ny), indexing="ij")
        self.gx, self.gy = np.minimum(gx, hi[0]), np.minimum(gy, hi[1])
        self.h, self.shape, self.problem = h, (nx, ny), problem
        self.extra = 1.5 * h + 0.02 if extra is None else extra
        self.free = ~collides(problem, self.gx, self.gy, self.extra)
        self.carved = np.zeros(nx * ny, dtype=bool)  # nodes free only because they were carved
        if carve is not None and len(carve):  # nodes nearest these points are free (a tight gap's midline)
            ij = np.rint((np.asarray(carve, dtype=float) - lo) / h).astype(int)
            ij = ij[(ij[:, 0] >= 0) & (ij[:, 0] < nx) & (ij[:, 1] >= 0) & (ij[:, 1] < ny)]
            self.carved.reshape(nx, ny)[ij[:, 0], ij[:, 1]] = ~self.free[ij[:, 0], ij[:, 1]]
            self.free[ij[:, 0], ij[:, 1]] = True
        idx = np.arange(nx * ny).reshape(nx, ny)
        rows, cols, wts = [], [], []
        for di, dj in ((1, 0), (0, 1), (1, 1), (1, -1)):
            i0, i1 = max(0, -di), nx - max(0, di)
            j0, j1 = max(0, -dj), ny - max(0, dj)
            ok = self.free[i0:i1, j0:j1] & self.free[i0 + di : i1 + di, j0 + dj : j1 + dj]
            rows.append(idx[i0:i1, j0:j1][ok])
            cols.append(idx[i0 + di : i1 + di, j0 + dj : j1 + dj][ok])
            wts.append(np.full(int(ok.sum()), h * math.hypot(di, dj)))
        r_, c_, w_ = np.concatenate(rows), np.concatenate(cols), np.concatenate(wts)
        self.edges = (r_, c_, w_)
        self.graph = coo_matrix((w_, (r_, c_)), shape=(nx * ny, nx * ny)).tocsr()
        self.flat_free = np.flatnonzero(self.free.ravel())

    @classmethod
    def relaxed(cls, problem: PlanningProblem, a: np.ndarray, b: np.ndarray, cells: int = 90) -> OccupancyGrid:
        """The over-approximating grid of a problem with a room (see the class docstring)."""
        h = cls.spacing(problem, a, b, cells)
        return cls(problem, a, b, extra=-(h / math.sqrt(2.0)) - 1e-9, cells=cells)

    def nearest(self, q: np.ndarray) -> int:
        """Index of the free node nearest to point q."""
        d2 = (self.gx.ravel()[self.flat_free] - q[0]) ** 2 + (self.gy.ravel()[self.flat_free] - q[1]) ** 2
        return int(self.flat_free[np.argmin(d2)])

    def blocking(self, a: np.ndarray, b: np.ndarray) -> list[int]:
        """Obstacles (indices) that border both the component of a and that of b (a, b not connected)."""
        from scipy.ndimage import binary_dilation  # only here (a refused problem): 0.3-0.6 s to import

        _, labels = connected_components(self.graph, directed=False)
        la, lb = labels[self.nearest(a)], labels[self.nearest(b)]
        lab = labels.reshape(self.shape)

        def halo(mask):  # the mask grown by one node in the 8 directions
            return binary_dilation(mask, structure=np.ones((3, 3), dtype=bool))

        near_a = halo((lab == la) & self.free)
        near_b = halo((lab == lb) & self.free)
        out = []
        for i, o in enumerate(self.problem.obstacles):
            occ = o.signed_distance(self.gx, self.gy) < self.problem.clearance + self.extra
            if np.any(occ & near_a) and np.any(occ & near_b):
                out.append(i)
        return out


def grid_path(
    problem: PlanningProblem, a: np.ndarray, b: np.ndarray, grid: OccupancyGrid | None = None
) -> np.ndarray | None:
    """Shortest 8-connected path from a to b on an occupancy grid, shortcut; shape (m, 2) or None."""
    g = grid or OccupancyGrid(problem, a, b)
    if g.flat_free.size == 0:
        return None
    ia, ib = g.nearest(a), g.nearest(b)
    dist, pred = dijkstra(g.graph, directed=False, indices=ia, return_predecessors=True)
    if not np.isfinite(dist[ib]):
        return None
    chain = [ib]
    while chain[-1] != ia:
        chain.append(int(pred[chain[-1]]))
    cells = np.array([[g.gx.ravel()[c], g.gy.ravel()[c]] for c in chain[::-1]])
    return _shortcut(problem, np.vstack([a, cells, b]), g.h, max(0.5 * g.extra, 0.0))


def _shortcut(problem: PlanningProblem, poly: np.ndarray, h: float, guard: float) -> np.ndarray:
    """From each kept vertex jump to the farthest vertex in line of sight (segments sampled at h / 2)."""
    # Every segment from vertex i is sampled at the same fractions s (as many as the longest
    # needs). Which segments are clear is decided in two passes that give the same answer as
    # testing every sample of every segment: a sample that collides rules its segment out, so
    # every 16th sample first rules most of them out cheaply; then the survivors, farthest
    # first, on all their samples until one is clear (the farthest clear one is the jump).
    keep = [0]
    while keep[-1] < len(poly) - 1:
        i = keep[-1]
        d = poly[i + 1 :] - poly[i]
        longest = float(np.max(np.linalg.norm(d, axis=1)))
        s = np.linspace(0.0, 1.0, int(longest / (0.5 * h)) + 2)
        few = s[::16]
        seg = poly[i][None, None, :] + few[None, :, None] * d[:, None, :]
        alive = np.flatnonzero(~np.any(collides(problem, seg[..., 0], seg[..., 1], guard), axis=1))
        jump = 0  # the next vertex is always kept
        for stop in range(alive.size, 0, -4):  # survivors in chunks of 4, farthest first
            js = alive[max(0, stop - 4) : stop]
            js = js[js > jump]
            if js.size == 0:
                break
            seg = poly[i][None, None, :] + s[None, :, None] * d[js][:, None, :]
            clear = np.flatnonzero(~np.any(collides(problem, seg[..., 0], seg[..., 1], guard), axis=1))
            if clear.size:
                jump = int(js[clear[-1]])
                break
        keep.append(i + 1 + jump)
    return poly[keep]


def no_path_between(problem: PlanningProblem) -> list[int] | None:
    """Obstacles that provably leave no path from start to goal, or None if a path may exist.

    Decided on the relaxed grid (:meth:`OccupancyGrid.relaxed`), and only inside a room
    (without one a path can go round everything).
    """
    if problem.room is None:
        return None
    a, b = np.array(problem.start[:2]), np.array(problem.goal[:2])
    g = OccupancyGrid.relaxed(problem, a, b)
    if g.flat_free.size == 0:
        return list(range(len(problem.obstacles)))
    dist = dijkstra(g.graph, directed=False, indices=g.nearest(a))
    if np.isfinite(dist[g.nearest(b)]):
        return None
    return g.blocking(a, b)


@dataclass
class Candidate:
    """A first guess: control points (2, n), boundary speeds, kind, route class and length."""

    c: np.ndarray
    s0: float
    s1: float
    guess: str  # "hermite", "grid" or "hermite (no grid path)"
    signature: int = 0
    length: float = float("nan")
    poly: np.ndarray | None = None  # the route (m, 2) it follows
    tight: bool = False  # the route runs through a pinch (:func:`pinch_pairs`)
    turns: tuple = ("", "")  # "left"/"right": the arc the route turns along at its start/goal (end_turns)
    base: np.ndarray | None = None  # with ``turns``: the class's route before the arcs replaced its ends


def _speeds(problem: PlanningProblem, length: float) -> tuple[float, float]:
    s = max(length / problem.duration, problem.min_speed)
    if problem.max_speed is not None:
        s = min(s, 0.5 * (problem.min_speed + problem.max_speed))
    return problem.start_speed or s, problem.goal_speed or s


def route_guess(
    problem: PlanningProblem, options: PlannerOptions, knots: np.ndarray, poly: np.ndarray
) -> tuple[np.ndarray, float, float]:
    """Spline (control points (2, n), s0, s1) along a polyline (m, 2) at constant speed, meeting the boundary."""
    T = problem.duration
    seg = np.linalg.norm(np.diff(poly, axis=0), axis=1)
    poly = poly[np.concatenate([[True], seg > 1e-9])]
    arc = np.concatenate([[0.0], np.cumsum(seg[seg > 1e-9])])
    s0, s1 = _speeds(problem, arc[-1])
    tau_s = np.linspace(0, 1, 40 * options.intervals + 1)
    pts = np.vstack([np.interp(tau_s * arc[-1], arc, poly[:, i]) for i in range(2)])
    return _boundary_fit(knots, options.degree, T, tau_s, pts, problem, s0, s1, smooth=1e-5), s0, s1


def candidate_guesses(
    problem: PlanningProblem, options: PlannerOptions, knots: np.ndarray, routes: int | None = None
) -> list:
    """First guesses of distinct route classes, the old single guess first.

    1) the cubic Hermite between the poses if it is collision-free; 2) the shortest grid
    route of every class (:func:`class_routes`), leaving and arriving along the boundary
    headings, shortest first, one per class. With ``routes = 1`` only the first of these.
    If the guarded grid has no route, one from an unguarded finer grid (a tight passage);
    if there is none either, the colliding Hermite, kind ``"hermite (no grid path)"``.
    """
    routes = options.routes if routes is None else routes
    k, T = options.degree, problem.duration
    (x0, y0, th0), (x1, y1, th1) = problem.start, problem.goal
    a, b = np.array([x0, y0]), np.array([x1, y1])
    L = float(np.linalg.norm(b - a))
    rays = class_obstacles(problem)

    s0, s1 = _speeds(problem, max(L, 1e-3))
    herm = hermite_reference(problem.start, problem.goal, s0, s1, T)
    tau_s = np.linspace(0, 1, 40 * options.intervals + 1)
    c = _boundary_fit(knots, k, T, tau_s, herm(tau_s * T), problem, s0, s1, smooth=0.0)
    xy = BSplineReference(clamped_knots(T, options.intervals, k), c, k, T)(np.linspace(0, T, 2001))
    out = []
    if not np.any(collides(problem, xy[0], xy[1], 0.0)):
        length = float(np.sum(np.hypot(np.diff(xy[0]), np.diff(xy[1]))))
        out.append(Candidate(c, s0, s1, "hermite", signature(problem, xy.T, rays), length, xy.T[::20]))
        if routes <= 1:
            return _mark_pinched(problem, out)

    lead = min(0.3, 0.15 * max(L, 0.2))
    a1 = a + lead * np.array([math.cos(th0), math.sin(th0)])
    b1 = b - lead * np.array([math.cos(th1), math.sin(th1)])
    ends_ok = not np.any(collides(problem, np.array([a1[0], b1[0]]), np.array([a1[1], b1[1]]), 0.0))
    p, q = (a1, b1) if ends_ok else (a, b)
    found = []
    if routes > 1:  # a thin guard band only: a class through a narrow passage is still found
        h = OccupancyGrid.spacing(problem, p, q)
        extra = 0.25 * h + 0.01
        carve = gap_midlines(problem, extra + 1.5 * h, h)
        found = class_routes(problem, p, q, rays, OccupancyGrid(problem, p, q, extra=extra, carve=carve))
        if carve is not None:  # routes through a carved gap: pushed to its middle, or dropped
            found = sorted(
                (r for r in (_through_gap(problem, rays, *r) for r in found) if r is not None), key=lambda r: r[1]
            )
            if not any(not r[3] for r in found):  # only through tight gaps (a door): the finer grid below
                found = []
    if not found:
        poly = grid_path(problem, p, q)
        if poly is None:  # a tight passage: no guard band round the inflated obstacles
            poly = grid_path(problem, p, q, OccupancyGrid(problem, p, q, extra=0.0, cells=180))
        found = [] if poly is None else [(0, float(np.sum(np.linalg.norm(np.diff(poly, axis=0), axis=1))), poly)]
    seen = {cand.signature for cand in out}
    for _sig, length, poly, *_carved in found:
        full = np.vstack([a, poly, b]) if ends_ok else poly
        sig = signature(problem, full, rays)
        if sig in seen:
            continue
        seen.add(sig)
        turned = end_turns(problem, options, full, int(ends_ok))
        if turned is not None and signature(problem, turned[1], rays) == sig:  # the turns keep the class
            turns, route, base = turned[0], turned[1], full
        else:
            turns, route, base = ("", ""), full, None
        cr, r0, r1 = route_guess(problem, options, knots, route)
        out.append(Candidate(cr, r0, r1, "grid", sig, length, route, turns=turns, base=base))
    if not out:
        out.append(Candidate(c, s0, s1, "hermite (no grid path)", 0, L))
    return _mark_pinched(problem, out)


#: A route whose direction at an end differs from the boundary heading by more than this
#: [rad] turns there along an arc instead of reversing at its lead point (a random
#: problem's goal was reached heading 180 deg away from the routes' direction; from the
#: reversing guesses IPOPT stopped after 300 iterations or fell into the costlier turn, and
#: the planner returned 1.109 x the best of a multi-start).
SHARP_TURN = math.radians(135.0)


def _wrap(a: float) -> float:
    return (a + math.pi) % (2.0 * math.pi) - math.pi


def turn_arc(
    problem: PlanningProblem, a: np.ndarray, theta: float, target: np.ndarray, d: int, radius: float
) -> np.ndarray | None:
    """A turn from pose ``(a, theta)`` in direction ``d`` (+1 left, -1 right) until heading for ``target``.

    Points (m, 2) of a circular arc leaving ``a`` along ``theta``, of the largest radius
    in ``radius * 0.7^j`` (>= 0.1 m) that keeps the clearance (+1 cm) and the room, ending
    where its tangent points at ``target``; None if there is no such arc.
    """
    u = np.array([math.cos(theta), math.sin(theta)])
    nrm = d * np.array([-u[1], u[0]])
    R = radius
    while R >= 0.1 - 1e-12:
        c = a + R * nrm
        D = float(np.hypot(*(target - c)))
        if D > 1.05 * R:
            beta = math.atan2(target[1] - c[1], target[0] - c[0])
            phi0 = math.atan2(a[1] - c[1], a[0] - c[0])
            phit = beta - d * math.acos(R / D)  # where the tangent (d-rotated radius) points at the target
            sweep = (d * (phit - phi0)) % (2.0 * math.pi)
            s = phi0 + d * np.linspace(0.0, sweep, max(3, int(sweep * R / 0.05) + 2))
            arc = c + R * np.stack([np.cos(s), np.sin(s)], axis=1)
            if not np.any(collides(problem, arc[1:, 0], arc[1:, 1], 0.01)):
                return arc
        R *= 0.7
    return None


def end_turns(
    problem: PlanningProblem, options: PlannerOptions, full: np.ndarray, lead: int
) -> tuple[tuple[str, str], np.ndarray] | None:
    """A route (m, 2) that turns along arcs at its sharp ends: ``((start turn, goal turn), route)`` or None.

    An end is sharp when the route's direction there (from the end to the first vertex
    past the ``lead`` lead points and 0.5 m away) differs from the boundary heading by
    more than :data:`SHARP_TURN`: the route would reverse at its lead point (a cusp, in
    the spline fitted to it). Its first leg is replaced by a :func:`turn_arc` the short
    way round (radius ``sqrt(turn_weight)`` within 0.3..1 m, shrunk to fit). A turn is
    ``"left"``, ``"right"``, or ``""`` where the end was kept; None when no end is sharp
    (or no arc fits).
    """
    if len(full) < 2 + 2 * lead:
        return None
    radius = min(max(math.sqrt(options.turn_weight), 0.3), 1.0)
    a, b = full[0], full[-1]
    th0, th1 = problem.start[2], problem.goal[2]
    # the vertices the turns head for: the first past the lead point at least 0.5 m away
    # (a raw grid route's next node is a few cm away), the vertices before them dropped
    far_a = np.flatnonzero(np.hypot(*(full - a).T) >= 0.5)
    far_b = np.flatnonzero(np.hypot(*(full - b).T) >= 0.5)
    ia = int(max(far_a[0], 1 + lead)) if far_a.size else len(full)
    ib = int(min(far_b[-1], len(full) - 2 - lead)) if far_b.size else -1
    if ia > ib:
        return None
    ta, tb = full[ia], full[ib]
    names, first, last = ["", ""], full[:ia], full[ib + 1 :]
    turn0 = _wrap(math.atan2(ta[1] - a[1], ta[0] - a[0]) - th0)
    if abs(turn0) > SHARP_TURN:
        arc = turn_arc(problem, a, th0, ta, 1 if turn0 > 0 else -1, radius)
        if arc is not None:
            names[0], first = "left" if turn0 > 0 else "right", arc
    turn1 = _wrap(th1 - math.atan2(b[1] - tb[1], b[0] - tb[0]))
    if abs(turn1) > SHARP_TURN:
        # backwards from the goal, heading theta + pi: a left turn forwards is a right one backwards
        arc = turn_arc(problem, b, th1 + math.pi, tb, -1 if turn1 > 0 else 1, radius)
        if arc is not None:
            names[1], last = "left" if turn1 > 0 else "right", arc[::-1]
    if not any(names):
        return None
    return (names[0], names[1]), np.vstack([first, full[ia : ib + 1], last])


def straight_guess(problem: PlanningProblem, options: PlannerOptions, knots: np.ndarray, cand: Candidate) -> Candidate:
    """The guess of ``cand``'s class along its route before :func:`end_turns` replaced its ends by arcs."""
    assert cand.base is not None
    c, s0, s1 = route_guess(problem, options, knots, cand.base)
    out = Candidate(c, s0, s1, cand.guess, cand.signature, cand.length, cand.base)
    return _mark_pinched(problem, [out])[0]


def _mark_pinched(problem: PlanningProblem, cands: list) -> list:
    """Set ``tight`` on the candidates whose route passes a pinch; returns them."""
    pairs = pinch_pairs(problem)
    for cand in cands:
        cand.tight = cand.poly is not None and pinched(problem, cand.poly, pairs)
    return cands


def initial_guess(
    problem: PlanningProblem, options: PlannerOptions, knots: np.ndarray, force_grid: bool = False
) -> tuple[np.ndarray, float, float, str]:
    """The single first guess of the former planner: ``(control points (2, n), s0, s1, kind)``."""
    cands = candidate_guesses(problem, options, knots, routes=1)
    if force_grid:
        cands = [c for c in candidate_guesses(problem, options, knots, routes=2) if c.guess == "grid"] or cands
    first = cands[0]
    return first.c, first.s0, first.s1, first.guess


# ---------------------------------------------------------------------------------------
# homotopy classes: which side of each obstacle a route passes
# ---------------------------------------------------------------------------------------
#: Largest number of obstacles whose sides are told apart (2^n classes on the grid).
MAX_CLASS_OBSTACLES = 6


def class_obstacles(problem: PlanningProblem) -> list[int]:
    """The obstacles whose sides define a route's class: all, or the ones nearest the straight line."""
    n = len(problem.obstacles)
    if n <= MAX_CLASS_OBSTACLES:
        return list(range(n))
    a, b = np.array(problem.start[:2]), np.array(problem.goal[:2])
    s = np.linspace(0.0, 1.0, 201)[:, None]
    line = a + s * (b - a)
    d = [float(o.signed_distance(line[:, 0], line[:, 1]).min()) for o in problem.obstacles]
    return sorted(np.argsort(d)[:MAX_CLASS_OBSTACLES].tolist())


def crossings(problem: PlanningProblem, P: np.ndarray, Q: np.ndarray, rays: list[int]) -> np.ndarray:
    """Bit mask per segment P[j] -> Q[j]: bit i set if it crosses the upward ray from obstacle rays[i]'s centre.

    A route's class is the parity of its crossings of every ray (the XOR of its segments'
    masks): two routes with different parities pass some obstacle on different sides.
    """
    m = np.zeros(len(P), dtype=np.int64)
    for bit, i in enumerate(rays):
        cx, cy = problem.obstacles[i].center
        x1, x2 = P[:, 0], Q[:, 0]
        across = (x1 < cx) != (x2 < cx)
        dx = np.where(across, x2 - x1, 1.0)
        y = P[:, 1] + (cx - x1) / dx * (Q[:, 1] - P[:, 1])
        m |= (across & (y > cy)).astype(np.int64) << bit
    return m


def signature(problem: PlanningProblem, poly: np.ndarray, rays: list[int]) -> int:
    """The class (crossing parities) of a polyline, shape (m, 2)."""
    if len(poly) < 2:
        return 0
    return int(np.bitwise_xor.reduce(crossings(problem, poly[:-1], poly[1:], rays)))


def grid_routes(
    problem: PlanningProblem, g: OccupancyGrid, a: np.ndarray, b: np.ndarray, rays: list[int]
) -> list[tuple[np.ndarray, np.ndarray]]:
    """The shortest grid route of every reachable class, before shortcutting: ``[(nodes, polyline)]``.

    Dijkstra on the grid lifted to (node, crossing parities): 2^len(rays) copies of the
    grid, an edge changing the parities of the rays it crosses; ``polyline`` is
    ``[a, the nodes' points, b]``.
    """
    ns = 1 << len(rays)
    r_, c_, w_ = g.edges
    xy = np.stack([g.gx.ravel(), g.gy.ravel()], axis=1)
    mask = crossings(problem, xy[r_], xy[c_], rays)
    st = np.arange(ns)
    rows = (r_[:, None] * ns + st[None, :]).ravel()
    cols = (c_[:, None] * ns + (st[None, :] ^ mask[:, None])).ravel()
    nn = xy.shape[0] * ns
    G = coo_matrix((np.repeat(w_, ns), (rows, cols)), shape=(nn, nn)).tocsr()
    ia, ib = g.nearest(a), g.nearest(b)
    dist, pred = dijkstra(G, directed=False, indices=ia * ns, return_predecessors=True)
    out = []
    for sgn in range(ns):
        end = ib * ns + sgn
        if not np.isfinite(dist[end]):
            continue
        chain = [end]
        while chain[-1] != ia * ns:
            chain.append(int(pred[chain[-1]]))
        nodes = np.array(chain[::-1]) // ns
        out.append((nodes, np.vstack([a, xy[nodes], b])))
    return out


def class_routes(
    problem: PlanningProblem, a: np.ndarray, b: np.ndarray, rays: list[int], grid: OccupancyGrid | None = None
) -> list:
    """The shortest grid route of every class from a to b: ``[(signature, length, polyline, carved)]``, shortest first.

    The routes of :func:`grid_routes`, shortcut
    (line of sight, guarded) and keep their class (a shortcut that would change it is
    not taken); ``carved``: the route uses nodes the grid's ``carve`` freed.
    """
    g = grid or OccupancyGrid(problem, a, b)
    if g.flat_free.size == 0:
        return []
    out = []
    for nodes, poly in grid_routes(problem, g, a, b, rays):
        short = _shortcut(problem, poly, g.h, max(0.5 * g.extra, 0.0))
        sig, sig_short = signature(problem, poly, rays), signature(problem, short, rays)
        if sig_short != sig:
            short, sig_short = poly, sig
        length = float(np.sum(np.linalg.norm(np.diff(short, axis=0), axis=1)))
        out.append((sig_short, length, short, bool(g.carved[nodes].any())))
    out.sort(key=lambda r: r[1])
    return out


def _boundary_points(o, n: int = 256) -> np.ndarray:
    """Points (n, 2) on an obstacle's boundary."""
    if hasattr(o, "radius"):
        a = np.linspace(0.0, 2 * np.pi, n, endpoint=False)
        return np.stack([o.center[0] + o.radius * np.cos(a), o.center[1] + o.radius * np.sin(a)], axis=1)
    s = np.linspace(0.0, 4.0, n, endpoint=False)
    x0, x1, y0, y1 = o.xmin, o.xmax, o.ymin, o.ymax
    u = s % 1.0
    side = s.astype(int)
    x = np.choose(side, [x0 + u * (x1 - x0), np.full(n, x1), x1 - u * (x1 - x0), np.full(n, x0)])
    y = np.choose(side, [np.full(n, y0), y0 + u * (y1 - y0), np.full(n, y1), y1 - u * (y1 - y0)])
    return np.stack([x, y], axis=1)


def _separation(oi, oj) -> tuple[float, np.ndarray, np.ndarray]:
    """Distance between two obstacles and their closest boundary points (sampled, 256 per boundary)."""
    bi = _boundary_points(oi)
    di = oj.signed_distance(bi[:, 0], bi[:, 1])
    pa = bi[int(np.argmin(di))]
    bj = _boundary_points(oj)
    pb = bj[int(np.argmin(oi.signed_distance(bj[:, 0], bj[:, 1])))]
    return float(di.min()), pa, pb


#: Room [m] for the reference point below which a gap between two obstacles is a pinch.
PINCH_ROOM = 0.05


def pinch_pairs(problem: PlanningProblem, room: float = PINCH_ROOM) -> list[tuple[int, int]]:
    """Pairs of obstacles whose gap is open but leaves less than ``room`` [m] for the reference point.

    In such a gap each collocation point must keep clear of both obstacles: constrained
    by its nearest one only, the refinement flips between them round after round (the
    0.42 m door: 4 solves against 2; stress problem 4: 9 against 2).
    """
    c, obs = problem.clearance, problem.obstacles
    out = []
    for i in range(len(obs)):
        for j in range(i + 1, len(obs)):
            if 2 * c < _separation(obs[i], obs[j])[0] < 2 * c + room:
                out.append((i, j))
    return out


def pinched(problem: PlanningProblem, poly: np.ndarray, pairs: list[tuple[int, int]], room: float = PINCH_ROOM) -> bool:
    """Whether a route (m, 2) passes through the gap of one of ``pairs`` (near both at once)."""
    if not pairs or len(poly) < 2:
        return False
    seg = np.linalg.norm(np.diff(poly, axis=0), axis=1)
    P = _resample(poly, np.concatenate([[0.0], np.cumsum(seg)]), 0.02)
    c, obs = problem.clearance, problem.obstacles
    for i, j in pairs:
        near = np.maximum(obs[i].signed_distance(P[:, 0], P[:, 1]), obs[j].signed_distance(P[:, 0], P[:, 1]))
        if near.min() < c + room:
            return True
    return False


def gap_midlines(problem: PlanningProblem, margin: float, h: float) -> np.ndarray | None:
    """Points on the midlines of the gaps between obstacles that the guarded grid cannot see.

    A gap between two obstacles is open (for the reference point) when they are more
    than ``2 clearance`` apart; the first-guess grid, which keeps ``clearance + extra``
    from them at its nodes spaced ``h``, may miss it when they are less than
    ``2 (clearance + margin)`` apart. For each such pair: points spaced ``h / 2`` along
    the line through the middle of their closest points, across the gap, where both
    obstacles are at least ``clearance - h`` away (so the nodes nearest them form a
    connected chain through the gap). None if there is no such gap.
    """
    c, obs = problem.clearance, problem.obstacles
    pts = []
    for i in range(len(obs)):
        for j in range(i + 1, len(obs)):
            gap, pa, pb = _separation(obs[i], obs[j])
            if not 2 * c < gap < 2 * (c + margin):
                continue
            sep = float(np.hypot(*(pb - pa)))
            mid, u = 0.5 * (pa + pb), (pb - pa) / sep
            perp = np.array([-u[1], u[0]])
            t = np.arange(-1.0, 1.0 + 1e-9, 0.5 * h)
            line = mid + t[:, None] * perp
            d = np.minimum(
                obs[i].signed_distance(line[:, 0], line[:, 1]), obs[j].signed_distance(line[:, 0], line[:, 1])
            )
            out = np.ones(t.size, dtype=bool)
            for sign in (1, -1):  # from the middle outwards, until the guarded grid is free again
                k = np.flatnonzero(t * sign >= 0)[::sign]
                past = np.flatnonzero(d[k] >= c + margin + h)
                if past.size:
                    out[k[past[0] + 1 :]] = False
            pts.append(line[out & (d >= c - h)])
    return np.vstack(pts) if pts else None


def _through_gap(problem: PlanningProblem, rays: list[int], sig: int, length: float, poly: np.ndarray, tight: bool):
    """A route that may run through a carved gap, moved clear of the obstacles; None if it cannot be.

    The route is resampled every 2 cm and each sample closer than the clearance to an
    obstacle is pushed along that obstacle's distance gradient (steps shrinking from
    5 mm), so in a gap the pushes of both sides meet in its middle. The route is kept if
    every sample ends at least 1 mm beyond the clearance with its class unchanged.
    Returns ``(signature, length, polyline, tight)`` (``tight``: it runs through a carved gap).
    """
    c = problem.clearance
    seg = np.linalg.norm(np.diff(poly, axis=0), axis=1)
    P = _resample(poly, np.concatenate([[0.0], np.cumsum(seg)]), 0.02)

    def sd(Q):
        return np.stack([o.signed_distance(Q[:, 0], Q[:, 1]) for o in problem.obstacles])

    near = np.flatnonzero(sd(P).min(0) < c + 0.05)
    near = near[(near > 0) & (near < len(P) - 1)]  # the ends stay
    if not tight or not np.any(sd(P[near]) < c):
        return sig, length, poly, tight
    Q, e, step = P[near], 1e-6, 0.005
    for _ in range(300):
        d = sd(Q)
        bad = d < c + 0.005
        if not bad.any():
            break
        gx, gy = (sd(Q + [e, 0.0]) - d) / e, (sd(Q + [0.0, e]) - d) / e
        Q = Q + step * np.stack([(bad * gx).sum(0), (bad * gy).sum(0)], axis=1)
        step = max(0.97 * step, 2e-4)
    if problem.room is not None:
        r = problem.room
        Q = np.stack([np.clip(Q[:, 0], r.xmin, r.xmax), np.clip(Q[:, 1], r.ymin, r.ymax)], axis=1)
    P[near] = Q
    if sd(Q).min() < c + 1e-3 or signature(problem, P, rays) != sig:
        return None
    P = np.vstack([P[:-1:3], P[-1:]])
    short = _shortcut(problem, P, 0.06, 0.0)
    if signature(problem, short, rays) == sig:
        P = short
    return sig, float(np.sum(np.linalg.norm(np.diff(P, axis=0), axis=1))), P, True


def _resample(poly: np.ndarray, arc: np.ndarray, ds: float) -> np.ndarray:
    s = np.linspace(0.0, arc[-1], int(arc[-1] / ds) + 2)
    return np.stack([np.interp(s, arc, poly[:, i]) for i in range(2)], axis=1)


def sides(problem: PlanningProblem, x: np.ndarray, y: np.ndarray) -> dict:
    """Which side of each obstacle a sampled path passes: ``{name: "left" | "right"}`` (direction of travel).

    "left" means the path goes round the obstacle's left side (the obstacle on its right),
    judged at the closest approach.
    """
    out = {}
    dx, dy = np.gradient(x), np.gradient(y)
    for i, o in enumerate(problem.obstacles):
        j = int(np.argmin(o.signed_distance(x, y)))
        cross = dx[j] * (o.center[1] - y[j]) - dy[j] * (o.center[0] - x[j])
        out[o.name or f"{o.kind}{i}"] = "left" if cross < 0 else "right"
    return out
