"""The planner's objective is the documented cost: IPOPT's objective at the solution, the
reported cost and an independent integral of ``int v^2 + turn_weight w^2 dt`` agree
(issue 21 §5: a changed weight of w in the NLP was caught only by a refinement-round count).

``PlanningProblem``'s docstring: cost "energy" is ``int v^2 + turn_weight w^2 dt`` with
``v = |(x', y')|`` (11) and ``w = (x' y'' - x'' y') / v^2`` (12), ``turn_weight`` in m^2/rad^2;
"acceleration" is ``int x''^2 + y''^2 dt``. The NLP (CasADi) evaluates it by Gauss-Legendre
quadrature on the knot intervals; here it is integrated by adaptive quadrature
(``scipy.integrate.quad``) of the returned spline's derivatives, interval by interval.
"""

from __future__ import annotations

import math

import numpy as np
import pytest
from scipy.integrate import quad

pytest.importorskip("casadi")

from wmr_adrc.planning import PlannerOptions, PlanningProblem, SolverCache, plan  # noqa: E402
from wmr_adrc.planning.basis import place_slots  # noqa: E402
from wmr_adrc.planning.nlp import build, nlp_params, structure  # noqa: E402

# a turn of 90 degrees with a given start speed and a free goal speed, no obstacles:
# the w^2 term is a sizeable part of the energy (asserted below)
TURN = PlanningProblem(
    start=(0.0, 0.0, 0.0),
    goal=(2.0, 2.0, math.pi / 2),
    duration=6.0,
    start_speed=0.5,
    goal_speed=None,
    obstacles=(),
    room=None,
)


def _integral(ref, f) -> float:
    """``int_0^T f(d(t)) dt`` by adaptive quadrature on each knot interval (d: derivatives to order 2)."""
    knots = np.unique(ref.knots)
    total = 0.0
    for a, b in zip(knots[:-1], knots[1:]):
        val, err = quad(lambda t: f(ref.derivatives(np.array([t]), 2)[:, :, 0]), a, b, epsabs=1e-13, epsrel=1e-12)
        assert err < 1e-9
        total += val
    return total


def _energy_terms(ref) -> tuple[float, float]:
    """(int v^2 dt, int w^2 dt) of a reference, (11)-(12)."""

    def v2(d):
        return d[1, 0] ** 2 + d[1, 1] ** 2

    def w2(d):
        return ((d[1, 0] * d[2, 1] - d[2, 0] * d[1, 1]) / v2(d)) ** 2

    return _integral(ref, v2), _integral(ref, w2)


def _nlp_objective(ref, problem, options) -> float:
    """The NLP's objective (the CasADi expression IPOPT minimised) at the returned spline."""
    import casadi as ca

    per = options.collocation_per_interval + 1
    nlp = build(structure(problem, options, per))
    f = ca.Function("f", [nlp.problem["x"], nlp.problem["p"]], [nlp.problem["f"]])
    T = problem.duration
    knots_tau = ref.knots / T
    c = ref.coefficients
    rep = ref.report
    z = np.concatenate([c[:, 2:-2].ravel(), [rep.start_speed, rep.goal_speed]])
    tau = np.linspace(0.0, 1.0, options.collocation_per_interval * options.intervals + 1)
    slot_tau, mask = place_slots(tau, options.intervals, per)
    p = nlp_params(nlp, problem, options, slot_tau, mask, knots_tau, c)
    return float(f(z, p))


@pytest.mark.parametrize("turn_weight", [1.0, 0.25])
def test_energy_objective_reported_cost_and_independent_integral_agree(turn_weight):
    options = PlannerOptions(turn_weight=turn_weight)
    ref = plan(TURN, options, cache=SolverCache(directory=None, compile="never"))
    assert ref.report.status == "solved"
    ev2, ew2 = _energy_terms(ref)
    want = ev2 + turn_weight * ew2
    assert turn_weight * ew2 > 0.05 * want  # the turn term matters: a 10 % change of its weight moves J by > 0.5 %
    # IPOPT's objective at the solution is the reported cost (one quadrature, two codes): rounding only
    assert _nlp_objective(ref, TURN, options) == pytest.approx(ref.report.cost, rel=1e-10)
    # and both are the documented integral: Gauss-Legendre (2 k points per interval) of the
    # rational w^2 against adaptive quadrature: 9e-12 and 2.3e-11 relative measured (turn
    # weights 1 and 0.25); a 10 % change of the weight moves J by 2.2 % and 1 %
    assert ref.report.cost == pytest.approx(want, rel=1e-8)


def test_acceleration_objective_is_the_integral_of_the_squared_acceleration():
    options = PlannerOptions(cost="acceleration")
    ref = plan(TURN, options, cache=SolverCache(directory=None, compile="never"))
    want = _integral(ref, lambda d: d[2, 0] ** 2 + d[2, 1] ** 2)
    assert _nlp_objective(ref, TURN, options) == pytest.approx(want, rel=1e-10)  # a polynomial: quadrature exact
    assert ref.report.cost == pytest.approx(want, rel=1e-10)
