"""``observer.hold_on_slip``: the observer's own states while slipping and just after (issue 21 §5).

What hold means (``controllers/laws.py``, ``_controller_sample``): while the slip detection
flags a sample, the law uses the last sample's tau_hat, and the ESO update leaves the
disturbance state as it was: ``z3_{k+1} = z3_k`` (no correction on it); position and
velocity are propagated as always, ``z_{k+1} = Ad zhat_k + Bd nu_k`` with
``zhat_k = z_k + Lc (y_k - z1_k)``, (35)-(41) in the current form. This file checks the
controller's internal observer state sample by sample against that recursion, written
out here from the paper's matrices (36) with its own gain design (the characteristic
polynomial matched to ``(s - beta)^3``, not the package's closed form), and the estimate
right after each slip ends (``zhat3 = z3_held + l3 (y - z1)``), where a disturbance
state that had kept being corrected during the slide would show.
"""

from __future__ import annotations

import math

import numpy as np
import pytest

from _scenarios import paper
from wmr_adrc.realtime import RealtimeController
from wmr_adrc.simulation import simulate
from wmr_adrc.simulation.setup import initial_condition

CALM = {"x": {"offset": 0.0}, "y": {"offset": 0.0}}


def _current_gain(Ad: np.ndarray, beta: float) -> np.ndarray:
    """Lc with all eigenvalues of ``(I - Lc C) Ad`` at beta: char. polynomial coefficients
    are affine in Lc (a rank-one update), so match them to ``(s - beta)^3`` by one solve."""
    C = np.array([1.0, 0.0, 0.0])

    def coeffs(L):
        return np.poly((np.eye(3) - np.outer(L, C)) @ Ad)[1:]

    c0 = coeffs(np.zeros(3))
    J = np.column_stack([coeffs(e) - c0 for e in np.eye(3)])
    L = np.linalg.solve(J, np.poly([beta] * 3)[1:] - c0)
    np.testing.assert_allclose(np.linalg.eigvals((np.eye(3) - np.outer(L, C)) @ Ad), beta, atol=1e-4)
    return L


def _hold_run(duration=2.0):
    """A calm run of the paper's slip model (25) whose sliding speed crosses the threshold
    in about half the samples; FBADRC with hold_on_slip. Returns (scenario, series)."""
    base = dict(duration=duration, dt=0.002, sample_time=0.002, disturbance=CALM, initial={}, metrics={"after": 1.0})
    probe = simulate(paper(**base, actuator={"slip_threshold": 1.0}), "fbadrc").series["slip_speed"]
    th = float(np.median(probe[1:]))
    s = paper(**base, actuator={"slip_threshold": th}, observer={"hold_on_slip": True})
    return s, simulate(s, "fbadrc").series


@pytest.fixture(scope="module")
def hold_run():
    s, se = _hold_run()
    # the same samples through the real-time controller, its observer state kept after each
    ic = initial_condition(s)
    ctl = RealtimeController(s, "fbadrc")
    ctl.reset((ic.x, ic.y, ic.theta), ic.v)
    z0 = ctl._view["cs"].copy()
    states, cmds = [], []
    for k in range(se["t"].size):
        cmds.append(ctl.update(se["t"][k], (se["x_meas"][k], se["y_meas"][k], se["theta_meas"][k])))
        states.append(ctl._view["cs"].copy())
    return s, se, z0, np.array(states), cmds


def test_the_run_slips_on_and_off_and_the_realtime_controller_is_the_simulated_one(hold_run):
    _, se, _, _, cmds = hold_run
    sl = se["slipping"] != 0.0
    assert 0.05 < sl.mean() < 0.95
    ends = np.nonzero(sl[:-1] & ~sl[1:])[0] + 1
    assert ends.size >= 2  # the slide stops (and starts again)
    assert [c.slipping for c in cmds] == list(sl)
    np.testing.assert_allclose([c.w for c in cmds], se["w"], rtol=1e-12, atol=1e-15)


def test_the_disturbance_states_are_held_exactly_while_slipping(hold_run):
    """The observer's own tau state (not only the reported estimate) does not move in a slipping sample."""
    _, se, z0, states, _ = hold_run
    n = 3
    before = np.vstack([z0, states[:-1]])  # the state each sample started from
    sl = se["slipping"] != 0.0
    for off in (1, 1 + n):  # z_x, z_y
        tau = off + 2
        np.testing.assert_array_equal(states[sl, tau], before[sl, tau])
        moved = states[~sl, tau] != before[~sl, tau]
        assert moved[1:].all()  # and it is corrected in every other sample (the first: y = C z)


def test_observer_states_and_estimates_follow_the_hold_recursion(hold_run):
    """The ESO (35)-(41), current form, propagated here with the disturbance state's
    correction switched off in the slipping samples, against the controller's internal
    state after every sample and its reported estimates, including the first sample after
    each slip (rtol 1e-9: rounding only; a disturbance state corrected during the slide is
    off by the innovation's l3 share, ~1e-2 relative)."""
    s, se, z0, states, _ = hold_run
    T = s.sample_time
    wo = s.gains.observer_bandwidth
    Ad = np.array([[1.0, T, 0.5 * T * T], [0.0, 1.0, T], [0.0, 0.0, 1.0]])  # exp(A T), A of (36)
    Bd = np.array([0.5 * T * T, T, 0.0])
    L = _current_gain(Ad, math.exp(-wo * T))
    sl = se["slipping"] != 0.0
    ends = np.nonzero(sl[:-1] & ~sl[1:])[0] + 1
    for ax, (off, y, nu) in enumerate(((1, "x_meas", "nu1"), (4, "y_meas", "nu2"))):
        z = z0[off : off + 3].copy()
        want = np.zeros((se["t"].size, 3))
        est = np.zeros((se["t"].size, 3))
        for k in range(se["t"].size):
            zhat = z + L * (se[y][k] - z[0])  # (37)-(38) corrected by y_k
            est[k] = zhat
            z_next = Ad @ zhat + Bd * se[nu][k]  # predicted to k + 1
            if sl[k]:
                est[k, 2] = z[2]  # the law and the record see the held tau
                z_next[2] = z[2]  # the disturbance state is not corrected
            want[k] = z = z_next
        got = states[:, off : off + 3]
        scale = np.abs(want).max(axis=0)
        cols = ("zx_pos", "zx_vel", "tau_hat_x") if ax == 0 else ("zy_pos", "zy_vel", "tau_hat_y")
        for j in range(3):
            np.testing.assert_allclose(got[:, j], want[:, j], rtol=1e-9, atol=1e-9 * scale[j], err_msg=f"{ax} {j}")
            np.testing.assert_allclose(se[cols[j]], est[:, j], rtol=1e-9, atol=1e-9 * scale[j], err_msg=cols[j])
        # just after a slip: the estimate is the held state corrected once, not a state
        # that went on being corrected during the slide
        held = want[ends - 1, 2]  # z3 at the start of the first free sample
        z1 = want[ends - 1, 0]
        np.testing.assert_allclose(se[cols[2]][ends], held + L[2] * (se[y][ends] - z1), rtol=1e-9, atol=1e-9 * scale[2])
