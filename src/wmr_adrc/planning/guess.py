"""The first guess: the cubic Hermite between the poses, or a shortest path on an occupancy grid."""

from __future__ import annotations

import math

import numpy as np
from scipy.sparse import coo_matrix
from scipy.sparse.csgraph import dijkstra

from wmr_adrc.planning.basis import gauss
from wmr_adrc.planning.problem import PlannerOptions, PlanningProblem
from wmr_adrc.trajectories.bspline import BSplineReference, basis_matrices, clamped_knots
from wmr_adrc.trajectories.polynomial import hermite_reference

__all__ = ["collides", "grid_path", "initial_guess"]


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


def grid_path(problem: PlanningProblem, a: np.ndarray, b: np.ndarray) -> np.ndarray | None:
    """Shortest 8-connected path from a to b on an occupancy grid, shortcut; shape (m, 2) or None."""
    pts = np.array([a, b])
    if problem.room is not None:
        lo = np.array([problem.room.xmin, problem.room.ymin])
        hi = np.array([problem.room.xmax, problem.room.ymax])
    else:
        ext = [np.array(o.center) for o in problem.obstacles]
        allp = np.vstack([pts, *ext]) if ext else pts
        lo, hi = allp.min(0) - 1.0, allp.max(0) + 1.0
    h = float(np.max(hi - lo)) / 90.0
    nx, ny = int(np.ceil((hi[0] - lo[0]) / h)) + 1, int(np.ceil((hi[1] - lo[1]) / h)) + 1
    gx, gy = np.meshgrid(lo[0] + h * np.arange(nx), lo[1] + h * np.arange(ny), indexing="ij")
    gx, gy = np.minimum(gx, hi[0]), np.minimum(gy, hi[1])
    guard = 1.5 * h + 0.02
    free = ~collides(problem, gx, gy, guard)
    idx = np.arange(nx * ny).reshape(nx, ny)
    rows, cols, wts = [], [], []
    for di, dj in ((1, 0), (0, 1), (1, 1), (1, -1)):
        i0, i1 = max(0, -di), nx - max(0, di)
        j0, j1 = max(0, -dj), ny - max(0, dj)
        ok = free[i0:i1, j0:j1] & free[i0 + di : i1 + di, j0 + dj : j1 + dj]
        rows.append(idx[i0:i1, j0:j1][ok])
        cols.append(idx[i0 + di : i1 + di, j0 + dj : j1 + dj][ok])
        wts.append(np.full(int(ok.sum()), h * math.hypot(di, dj)))
    r_, c_, w_ = np.concatenate(rows), np.concatenate(cols), np.concatenate(wts)
    G = coo_matrix((w_, (r_, c_)), shape=(nx * ny, nx * ny)).tocsr()
    flat_free = np.flatnonzero(free.ravel())
    if flat_free.size == 0:
        return None

    def nearest(q):
        d2 = (gx.ravel()[flat_free] - q[0]) ** 2 + (gy.ravel()[flat_free] - q[1]) ** 2
        return int(flat_free[np.argmin(d2)])

    ia, ib = nearest(a), nearest(b)
    dist, pred = dijkstra(G, directed=False, indices=ia, return_predecessors=True)
    if not np.isfinite(dist[ib]):
        return None
    chain = [ib]
    while chain[-1] != ia:
        chain.append(int(pred[chain[-1]]))
    cells = np.array([[gx.ravel()[c], gy.ravel()[c]] for c in chain[::-1]])
    poly = np.vstack([a, cells, b])
    # shortcut: from each kept vertex jump to the farthest vertex in line of sight
    # (all candidate segments from a vertex are sampled and checked at once)
    keep = [0]
    while keep[-1] < len(poly) - 1:
        i = keep[-1]
        longest = float(np.max(np.linalg.norm(poly[i + 1 :] - poly[i], axis=1)))
        s = np.linspace(0.0, 1.0, int(longest / (0.5 * h)) + 2)
        seg = poly[i][None, None, :] + s[None, :, None] * (poly[i + 1 :] - poly[i])[:, None, :]
        clear = ~np.any(collides(problem, seg[..., 0], seg[..., 1], 0.5 * guard), axis=1)
        clear[0] = True
        keep.append(i + 1 + int(np.flatnonzero(clear)[-1]))
    return poly[keep]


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
    poly = grid_path(problem, a1, b1) if ends_ok else grid_path(problem, a, b)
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


