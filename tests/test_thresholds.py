"""Every documented threshold of the real-time controller, tested on both sides of it, near it (issue 21 §5).

The clock policy's ``max_gap`` (a far sample is refused; the next one confirms a real gap
if it continues from it by at most ``max_gap``) and ``rate_tolerance`` (an interval outside
``T (1 +- rate_tolerance)`` is flagged ``off_rate``), the innovation ``gate`` [m] (a Euclidean
distance from the ESO's one-step prediction), the slip detection's
``actuator.slip_threshold`` [m/s] and the measurement limit (``|x|, |y|, |theta| < 1e6``).
Each is probed at a few per cent (and at a hair) inside and outside: a threshold moved by
10 % (or doubled) flips one of the two sides.
"""

from __future__ import annotations

import math

import numpy as np
import pytest

from _scenarios import paper
from wmr_adrc.controllers.laws import OUT
from wmr_adrc.errors import NonFiniteMeasurementError, TimestampJumpError
from wmr_adrc.realtime import RealtimeController
from wmr_adrc.realtime.sample import MEASUREMENT_LIMIT

P0 = (1.0, 1.0, 0.785)
INSIDE = (0.9, 0.98, 1.0 - 1e-9)  # fractions of a threshold that must be on its near side
OUTSIDE = (1.0 + 1e-9, 1.02, 1.1)  # ... and on its far side


def _ctl(**options):
    ctl = RealtimeController(paper(duration=3.0), "fbadrc", **options)
    ctl.reset(P0, 0.6)
    return ctl


# ------------------------------------------------------------------ clock policy: max_gap
# the default, and one 8 x smaller (both exact in binary: t1 + max_gap is exact)
@pytest.mark.parametrize("max_gap", [0.5, 0.0625])
@pytest.mark.parametrize("f", INSIDE + (1.0,) + OUTSIDE)
def test_a_sample_up_to_max_gap_after_the_previous_one_is_accepted_beyond_it_refused(max_gap, f):
    """``t - t_prev > max_gap``: refused (``TimestampJumpError``); at or below: used (off rate)."""
    ctl = _ctl(max_gap=max_gap)
    ctl.update(0.0, P0)
    t = f * max_gap
    if f <= 1.0:
        cmd = ctl.update(t, P0)
        assert cmd.off_rate and not cmd.reinitialised and not cmd.degraded
    else:
        with pytest.raises(TimestampJumpError):
            ctl.update(t, P0)
        assert not ctl.update(0.001, P0).reinitialised  # the clock did not move


@pytest.mark.parametrize("max_gap", [0.5, 0.0625])
@pytest.mark.parametrize("f", INSIDE + (1.0,) + OUTSIDE)
def test_a_far_sample_is_a_real_gap_only_if_the_next_continues_from_it_within_max_gap(max_gap, f):
    """After a refused far sample at t1, a sample at ``t1 + d`` re-initialises the ESO if
    ``d <= max_gap`` (the gap was real), and is refused again (remembered instead) beyond."""
    ctl = _ctl(max_gap=max_gap)
    ctl.update(0.0, P0)
    t1 = 10.0
    with pytest.raises(TimestampJumpError):
        ctl.update(t1, P0)
    t2 = t1 + f * max_gap
    if f <= 1.0:
        assert ctl.update(t2, P0).reinitialised
    else:
        with pytest.raises(TimestampJumpError):
            ctl.update(t2, P0)
        # t2 is remembered now: a sample continuing from it (by half the gap) confirms it
        assert ctl.update(t2 + 0.5 * max_gap, P0).reinitialised


# ------------------------------------------------------------------ clock policy: rate_tolerance
@pytest.mark.parametrize("rate_tolerance", [0.5, 0.2])  # the default, and a tighter one
@pytest.mark.parametrize("f", [0.9, 0.98, 1.02, 1.1])
@pytest.mark.parametrize("side", [1.0, -1.0])  # late and early
def test_an_interval_just_outside_t_times_one_plus_minus_rate_tolerance_is_flagged(rate_tolerance, f, side):
    """``|dt - T| > rate_tolerance T``: the sample is used and flagged ``off_rate``; just inside, not."""
    T = paper().sample_time
    ctl = _ctl(rate_tolerance=rate_tolerance)
    ctl.update(0.0, P0)
    cmd = ctl.update(T * (1.0 + side * f * rate_tolerance), P0)
    assert cmd.off_rate == (f > 1.0) and not cmd.degraded
    assert ctl.off_rate_samples == (1 if f > 1.0 else 0)


# ------------------------------------------------------------------ innovation gate
@pytest.mark.parametrize("gate", [0.5, 0.05])
@pytest.mark.parametrize("f", INSIDE + OUTSIDE)
@pytest.mark.parametrize("direction", [(1.0, 0.0), (0.6, -0.8)])  # along x, and diagonal (Euclidean norm)
def test_gate_rejects_a_measurement_just_beyond_the_gate_and_keeps_one_just_inside(gate, f, direction):
    T = paper().sample_time
    ctl = _ctl(gate=gate)
    for k in range(50):
        assert not ctl.update(k * T, P0).gated
    n = ctl.obs.order
    cs = ctl._view["cs"]
    px, py = float(cs[1]), float(cs[1 + n])  # the ESO's one-step prediction C z of the position
    d = f * gate
    cmd = ctl.update(50 * T, (px + d * direction[0], py + d * direction[1], P0[2]))
    assert cmd.gated == (f > 1.0), (f, gate, direction)
    assert ctl.gated_samples == (1 if f > 1.0 else 0)


# ------------------------------------------------------------------ slip detection threshold
def _slip_probe(threshold, lateral):
    """Slip flag and sliding speed of one sample whose measured pose moved sideways at ``lateral`` [m/s]."""
    s = paper(duration=3.0, actuator={"slip_threshold": threshold})
    T = s.sample_time
    ctl = RealtimeController(s, "fbadrc")
    ctl.reset(P0, 0.6)
    x, y, th = P0
    c, sn = math.cos(th), math.sin(th)
    ctl.update(0.0, P0)
    v = ctl._view["out"][OUT.v]
    # roll on as commanded (straight line at the commanded mean speed), plus a sideways kick
    vm = 0.5 * (v + ctl._view["out"][OUT.v_next])
    kick = lateral * T
    cmd = ctl.update(T, (x + vm * T * c - kick * sn, y + vm * T * sn + kick * c, th))
    return cmd.slipping, float(ctl._view["out"][OUT.slip_speed])


@pytest.mark.parametrize("f", (0.9, 0.98, 1.02, 1.1))
def test_slip_flag_just_below_and_just_above_the_threshold(f):
    """``slip_speed > slip_threshold`` sets the flag; the sliding speed is measured once
    with a tiny threshold, then the threshold is put a little above or below it."""
    _, speed = _slip_probe(1e-9, 0.2)
    assert 0.1 < speed < 1.0  # sideways at 0.2 m/s, and the first command's turn the heading did not follow
    slipping, again = _slip_probe(speed / f, 0.2)
    assert again == speed  # the threshold does not change the measurement
    assert slipping == (f > 1.0)


# ------------------------------------------------------------------ measurement limit
@pytest.mark.parametrize("axis", [0, 1, 2])
def test_measurement_just_below_the_limit_is_used_and_at_it_refused(axis):
    """``|x|, |y|, |theta| >= 1e6`` is treated like a non-finite value; just below, it is a measurement."""
    assert MEASUREMENT_LIMIT == 1.0e6
    T = paper().sample_time
    for value, refused in ((0.999 * MEASUREMENT_LIMIT, False), (MEASUREMENT_LIMIT, True), (-MEASUREMENT_LIMIT, True)):
        ctl = _ctl()
        ctl.update(0.0, P0)
        pose = list(P0)
        pose[axis] = value
        if refused:
            with pytest.raises(NonFiniteMeasurementError):
                ctl.update(T, tuple(pose))
        else:
            cmd = ctl.update(T, tuple(pose))
            assert not cmd.degraded and np.isfinite([cmd.v, cmd.w]).all()
