"""The NLP's guard on the cost's domain (issue 21): no quadrature point slower than GUARD * v_min.

The energy cost's w^2 = cross^2 / v^4 (12) is singular at v = 0. The collocation slots hold
the speed floor, the quadrature points (where the cost is evaluated) did not, and on one
machine a user's ``via`` plan ran out of IPOPT iterations while its path pinched into a cusp
between the slots. A row per quadrature point, ``v_q^2 - (GUARD v_min)^2 >= 0``, forbids that; it is slack
on every path that keeps the floor.
"""

from __future__ import annotations

import numpy as np
import pytest

from wmr_adrc.planning import PlannerOptions, PlanningProblem
from wmr_adrc.planning.basis import place_slots
from wmr_adrc.planning.nlp import GUARD, build, nlp_params, sizes, structure
from wmr_adrc.trajectories.bspline import clamped_knots

ca = pytest.importorskip("casadi")

L, T = 4.0, 10.0  # a straight line at uniform speed L / T = 0.4 m/s


def guard_rows(min_speed: float, speed_scale: float = 1.0) -> np.ndarray:
    """The guard's rows on the straight line x = L tau, y = 0, travelled at L / (T / speed_scale)."""
    duration = T / speed_scale
    problem = PlanningProblem(start=(0.0, 0.0, 0.0), goal=(L, 0.0, 0.0), duration=duration, min_speed=min_speed)
    options = PlannerOptions()
    k, nint = options.degree, options.intervals
    knots = clamped_knots(1.0, nint, k)
    n = nint + k
    greville = np.array([knots[i + 1 : i + k + 1].mean() for i in range(n)])  # linear precision: x(tau) = L tau
    v = L / duration
    z = np.concatenate([L * greville[2:-2], np.zeros(n - 4), [v, v]])
    per = options.collocation_per_interval + 1
    tau = np.linspace(0.0, 1.0, options.collocation_per_interval * nint + 1)
    slots = place_slots(tau, nint, per)
    key = structure(problem, options, per)
    nlp = build(key)
    c = np.vstack([L * greville, np.zeros(n)])
    p = nlp_params(nlp, problem, options, slots[0], slots[1], knots, c)
    g = ca.Function("g", [nlp.problem["x"], nlp.problem["p"]], [nlp.problem["g"]])
    rows = np.asarray(g(z, p)).ravel()
    assert rows.size == sizes(key)["g"] == nlp.n_g
    return rows[-nint * options.n_quadrature :]  # the guard rows come last, one per quadrature point


def test_the_guard_is_slack_on_a_path_at_the_speed_floor():
    """At v = v_min everywhere each row is v_min^2 (1 - GUARD^2): far from active."""
    vmin = L / T  # the NLP's floor is min_speed + limit_margin
    rows = guard_rows(vmin - PlannerOptions().limit_margin)
    np.testing.assert_allclose(rows, vmin**2 * (1.0 - GUARD**2), rtol=1e-9)


@pytest.mark.parametrize("side", [-1, 1])
def test_the_guard_bounds_the_speed_at_the_quadrature_points(side):
    """Uniform speed v: every row is v^2 - (GUARD v_min)^2, zero at v = GUARD v_min; both sides of it."""
    dm = PlannerOptions().limit_margin
    min_speed = 0.5
    v_floor = GUARD * (min_speed + dm)
    v = v_floor * (1.0 + side * 0.01)
    rows = guard_rows(min_speed, speed_scale=v / (L / T))
    np.testing.assert_allclose(rows, v**2 - v_floor**2, rtol=1e-9, atol=1e-15)
    assert np.all(np.sign(rows) == side)
