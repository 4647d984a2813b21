"""The first guess: the cubic Hermite between the poses, or a shortest path on an occupancy grid."""

from __future__ import annotations

import math

import numpy as np
from scipy.ndimage import binary_dilation
from scipy.sparse import coo_matrix
from scipy.sparse.csgraph import connected_components, dijkstra

from wmr_adrc.planning.basis import gauss
from wmr_adrc.planning.problem import PlannerOptions, PlanningProblem
from wmr_adrc.trajectories.bspline import BSplineReference, basis_matrices, clamped_knots
from wmr_adrc.trajectories.polynomial import hermite_reference

__all__ = ["OccupancyGrid", "collides", "grid_path", "initial_guess", "no_path_between"]


def _boundary_fit(knots, k, T, tau_s, pts, problem, s0, s1, smooth=1e-6) -> np.ndarray:
    """Least-squares spline through samples ``pts`` (2, m) at ``tau_s``, meeting the boundary exactly.

    Returns control points, shape (2, n). Minimises the sample misfit plus ``smooth``
    times the integral of the squared second derivative, subject to the four boundary
    conditions per axis (position and velocity at both ends).
    """
    n = knots.size - k - 1
    B0 = basis_matrices(knots, k, tau_s, (0,))[0]
    tq, wt = gauss(np.unique(knots), k + 1)
    Q2 = basis_matrices(knots, k, tq, (2,))[0]
    H = B0.T @ B0 + smooth * B0.shape[0] * (Q2.T * wt) @ Q2
    E0, E1 = basis_matrices(knots, k, [0.0, 1.0], (0, 1))
    A = np.vstack([E0, E1])  # positions at 0, 1; velocities (per tau) at 0, 1
    out = np.empty((2, n))
    (x0, y0, th0), (x1, y1, th1) = problem.start, problem.goal
    rhs_all = [
        [x0, x1, T * s0 * math.cos(th0), T * s1 * math.cos(th1)],
        [y0, y1, T * s0 * math.sin(th0), T * s1 * math.sin(th1)],
    ]
    K = np.block([[H, A.T], [A, np.zeros((4, 4))]])
    for i in range(2):
        rhs = np.concatenate([B0.T @ pts[i], rhs_all[i]])
        out[i] = np.linalg.solve(K, rhs)[:n]
    return out


def collides(problem: PlanningProblem, x, y, extra: float) -> np.ndarray:
    """Boolean mask: points closer than ``clearance + extra`` to an obstacle, or outside the room."""
    bad = np.zeros(np.shape(x), dtype=bool)
    for o in problem.obstacles:
        bad |= o.signed_distance(x, y) < problem.clearance + extra
    if problem.room is not None:
        bad |= problem.room.violation(x, y) > 0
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

    def __init__(self, problem: PlanningProblem, a, b, extra: float | None = None, cells: int = 90):
        pts = np.array([a, b])
        if problem.room is not None:
            lo = np.array([problem.room.xmin, problem.room.ymin])
            hi = np.array([problem.room.xmax, problem.room.ymax])
        else:
            ext = [np.array(o.center) for o in problem.obstacles]
            allp = np.vstack([pts, *ext]) if ext else pts
            lo, hi = allp.min(0) - 1.0, allp.max(0) + 1.0
        h = float(np.max(hi - lo)) / cells
        nx, ny = int(np.ceil((hi[0] - lo[0]) / h)) + 1, int(np.ceil((hi[1] - lo[1]) / h)) + 1
        gx, gy = np.meshgrid(lo[0] + h * np.arange(nx), lo[1] + h * np.arange(ny), indexing="ij")
        self.gx, self.gy = np.minimum(gx, hi[0]), np.minimum(gy, hi[1])
        self.h, self.shape, self.problem = h, (nx, ny), problem
        self.extra = 1.5 * h + 0.02 if extra is None else extra
        self.free = ~collides(problem, self.gx, self.gy, self.extra)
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
        self.graph = coo_matrix((w_, (r_, c_)), shape=(nx * ny, nx * ny)).tocsr()
        self.flat_free = np.flatnonzero(self.free.ravel())

    @classmethod
    def relaxed(cls, problem: PlanningProblem, a, b, cells: int = 90) -> OccupancyGrid:
        """The over-approximating grid of a problem with a room (see the class docstring)."""
        r = problem.room
        h = max(r.xmax - r.xmin, r.ymax - r.ymin) / cells  # the spacing __init__ will use
        return cls(problem, a, b, extra=-(h / math.sqrt(2.0)) - 1e-9, cells=cells)

    def nearest(self, q) -> int:
        """Index of the free node nearest to point q."""
        d2 = (self.gx.ravel()[self.flat_free] - q[0]) ** 2 + (self.gy.ravel()[self.flat_free] - q[1]) ** 2
        return int(self.flat_free[np.argmin(d2)])

    def blocking(self, a, b) -> list[int]:
        """Obstacles (indices) that border both the component of a and that of b (a, b not connected)."""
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


def grid_path(problem: PlanningProblem, a: np.ndarray, b: np.ndarray, grid: OccupancyGrid | None = None):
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
    keep = [0]
    while keep[-1] < len(poly) - 1:
        i = keep[-1]
        longest = float(np.max(np.linalg.norm(poly[i + 1 :] - poly[i], axis=1)))
        s = np.linspace(0.0, 1.0, int(longest / (0.5 * h)) + 2)
        seg = poly[i][None, None, :] + s[None, :, None] * (poly[i + 1 :] - poly[i])[:, None, :]
        clear = ~np.any(collides(problem, seg[..., 0], seg[..., 1], guard), axis=1)
        clear[0] = True
        keep.append(i + 1 + int(np.flatnonzero(clear)[-1]))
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


def initial_guess(
    problem: PlanningProblem, options: PlannerOptions, knots, force_grid: bool = False
) -> tuple[np.ndarray, float, float, str]:
    """Control points (2, n), boundary speeds and the guess's kind (``"hermite"`` or ``"grid"``)."""
    k, T = options.degree, problem.duration
    (x0, y0, th0), (x1, y1, th1) = problem.start, problem.goal
    a, b = np.array([x0, y0]), np.array([x1, y1])
    L = float(np.linalg.norm(b - a))

    def speeds(length):
        s = max(length / T, problem.min_speed)
        if problem.max_speed is not None:
            s = min(s, 0.5 * (problem.min_speed + problem.max_speed))
        return problem.start_speed or s, problem.goal_speed or s

    # 1) cubic Hermite between the poses (exactly representable for degree >= 3)
    s0, s1 = speeds(max(L, 1e-3))
    herm = hermite_reference(problem.start, problem.goal, s0, s1, T)
    tau_s = np.linspace(0, 1, 40 * options.intervals + 1)
    pts = herm(tau_s * T)
    c = _boundary_fit(knots, k, T, tau_s, pts, problem, s0, s1, smooth=0.0)
    ref = BSplineReference(clamped_knots(T, options.intervals, k), c, k, T)
    tt = np.linspace(0, T, 2001)
    xy = ref(tt)
    if not force_grid and not np.any(collides(problem, xy[0], xy[1], 0.0)):
        return c, s0, s1, "hermite"

    # 2) shortest path on a grid, leaving and arriving along the boundary headings
    lead = min(0.3, 0.15 * max(L, 0.2))
    a1 = a + lead * np.array([math.cos(th0), math.sin(th0)])
    b1 = b - lead * np.array([math.cos(th1), math.sin(th1)])
    ends_ok = not np.any(collides(problem, np.array([a1[0], b1[0]]), np.array([a1[1], b1[1]]), 0.0))
    p, q = (a1, b1) if ends_ok else (a, b)
    poly = grid_path(problem, p, q)
    if poly is None:  # a tight passage: no guard band round the inflated obstacles
        poly = grid_path(problem, p, q, OccupancyGrid(problem, p, q, extra=0.0, cells=180))
    if poly is None:
        return c, s0, s1, "hermite (no grid path)"
    poly = np.vstack([a, poly, b]) if ends_ok else poly
    seg = np.linalg.norm(np.diff(poly, axis=0), axis=1)
    keep = np.concatenate([[True], seg > 1e-9])
    poly = poly[keep]
    arc = np.concatenate([[0.0], np.cumsum(seg[seg > 1e-9])])
    s0, s1 = speeds(arc[-1])
    tau_s = np.linspace(0, 1, 40 * options.intervals + 1)
    pts = np.vstack([np.interp(tau_s * arc[-1], arc, poly[:, i]) for i in range(2)])
    c = _boundary_fit(knots, k, T, tau_s, pts, problem, s0, s1, smooth=1e-5)
    return c, s0, s1, "grid"


