"""``metrics_from_trajectory`` and ``after_index`` against values computed by hand (issue 13:
their mutants survived the streamed-metric tests: the window's edge, the default window,
the optional inputs, the divergence path and the shape checks were not pinned)."""

from __future__ import annotations

import math

import numpy as np
import pytest

from wmr_adrc.simulation.metrics import METRIC_KEYS, TAU_KEYS, after_index, metrics_from_trajectory
from wmr_adrc.trajectories import Polynomial


@pytest.mark.parametrize(
    "after, T, k",
    [
        (2.0, 0.001, 2000),  # on a sample: that sample (2.0 / 0.001 rounds to 2000 exactly)
        (0.9, 0.3, 3),  # 0.9 / 0.3 = 3.0000000000000004: still sample 3, not 4
        (0.7, 0.1, 7),  # 0.7 / 0.1 = 6.999999999999999: sample 7
        (2.0005, 0.001, 2001),  # between samples: the next one
        (1.0, 0.3, 4),
        (0.0, 0.01, 0),
    ],
)
def test_after_index_is_the_first_sample_at_or_after(after, T, k):
    assert after_index(after, T) == k


def _log(n=6, T=0.5):
    """Errors 0, 1, ..., n-1 along x (reference at (k, 0), pose at the origin)."""
    t = np.arange(n) * T
    ref = np.vstack([np.arange(n, dtype=float), np.zeros(n)])
    return t, np.zeros((2, n)), ref


def test_the_window_by_hand():
    t, pose, ref = _log()  # e = 0, 1, 2, 3, 4, 5 at t = 0, 0.5, ..., 2.5
    m = metrics_from_trajectory(t, pose, ref, after=1.0)
    assert m["rmse_after"] == pytest.approx(math.sqrt((4 + 9 + 16 + 25) / 4), rel=1e-15)
    assert m["max_error_after"] == 5.0 and m["final_error"] == 5.0
    assert m["rmse"] == pytest.approx(math.sqrt(55 / 6), rel=1e-15)
    assert m["iae"] == pytest.approx(15 * 0.5) and m["ise"] == pytest.approx(55 * 0.5)
    assert m["itae"] == pytest.approx(sum(k * 0.5 * k for k in range(6)) * 0.5)
    whole = metrics_from_trajectory(t, pose, ref)  # the default window is the whole run
    assert whole["rmse_after"] == whole["rmse"] and whole["max_error_after"] == 5.0


def test_a_sample_a_rounding_below_the_window_start_counts_and_the_one_before_does_not():
    t = np.array([0.0, 0.1, 0.2, 0.29999999999999993, 0.4])  # sample 3 is t = 3 T up to rounding
    ref = np.vstack([np.array([1.0, 2.0, 3.0, 4.0, 5.0]), np.zeros(5)])
    m = metrics_from_trajectory(t, np.zeros((2, 5)), ref, after=0.3, sample_time=0.1)
    assert m["rmse_after"] == pytest.approx(math.sqrt((16 + 25) / 2), rel=1e-15)


def test_a_tiny_sample_time_keeps_the_window_start():
    T = 1e-5
    t = np.arange(2001) * T
    ref = np.vstack([t, np.zeros_like(t)])  # e = t
    m = metrics_from_trajectory(t, np.zeros((2, t.size)), ref, after=0.01, sample_time=T)
    e = t[1000:]
    assert m["rmse_after"] == pytest.approx(math.sqrt(np.mean(e**2)), rel=1e-12)


def test_the_sample_time_defaults_to_the_median_step():
    t, pose, ref = _log(n=2, T=0.25)  # e = 0, 1
    assert metrics_from_trajectory(t, pose, ref)["iae"] == pytest.approx(0.25)
    one = metrics_from_trajectory(np.array([3.0]), np.zeros((2, 1)), np.array([[2.0], [0.0]]))
    assert one["iae"] == pytest.approx(2.0)  # a single sample: T = 1
    assert metrics_from_trajectory(t, pose, ref, sample_time=2.0)["iae"] == pytest.approx(2.0)


def test_the_optional_logs_by_hand():
    t, pose, ref = _log(n=4, T=0.5)
    u = np.array([[1.0, -2.0, 0.0, 3.0], [0.5, 0.5, -1.0, 0.0]])
    c = np.array([[0.0, 1.0, 0.5, 0.5], [0.0, -1.0, 1.0, 1.0]])
    w = np.array([[1.0, -7.5, 2.0, 0.0], [3.0, 4.0, -5.0, 6.0], [100.0, 100.0, 100.0, 100.0]])  # row 3 ignored
    sat = np.array([0, 1, 1, 0])
    tau = np.zeros((2, 4))
    tau_hat = np.array([[0.0, 1.0, 2.0, 2.0], [0.0, 0.0, -3.0, 4.0]])
    m = metrics_from_trajectory(
        t, pose, ref, after=1.0, inputs=u, commands=c, wheel_speeds=w, saturated=sat, tau=tau, tau_hat=tau_hat
    )
    assert m["control_effort"] == pytest.approx((1 + 4 + 0 + 9 + 0.25 + 0.25 + 1 + 0) * 0.5)
    assert m["tv_v"] == pytest.approx(1.0 + 0.5 + 0.0) and m["tv_w"] == pytest.approx(1.0 + 2.0 + 0.0)
    assert m["peak_wheel_speed"] == 7.5 and m["saturation_fraction"] == 0.5
    assert m["tau_rmse_after_x"] == pytest.approx(2.0) and m["tau_rmse_after_y"] == pytest.approx(5 / math.sqrt(2))
    bare = metrics_from_trajectory(t, pose, ref, after=1.0)
    assert all(bare[k] is None for k in ("control_effort", "tv_v", "tv_w", "peak_wheel_speed", "saturation_fraction"))
    assert not set(TAU_KEYS) & set(bare)


def test_a_reference_object_is_evaluated_at_the_times():
    line = Polynomial.line(start=(0.5, -1.0), velocity=(1.0, 0.25), duration=2.0)
    t = np.linspace(0.0, 2.0, 5)
    pos = line.derivatives(t, 0)[0]
    m = metrics_from_trajectory(t, pos + np.array([[0.0], [0.3]]), line)  # 0.3 m beside it all along
    assert m["rmse"] == pytest.approx(0.3, rel=1e-12) and m["max_error_after"] == pytest.approx(0.3, rel=1e-12)


def test_a_non_finite_pose_is_a_divergence_at_its_first_sample():
    t, pose, ref = _log(n=6, T=0.5)
    pose[1, 3] = np.nan
    pose[0, 5] = np.inf
    m = metrics_from_trajectory(t, pose, ref, tau=np.zeros((2, 6)), tau_hat=np.zeros((2, 6)))
    assert m["status"] == "diverged" and m["t_fail"] == 1.5
    assert all(m[k] is None for k in METRIC_KEYS) and all(m[k] is None for k in TAU_KEYS)
    m = metrics_from_trajectory(t, pose, ref)
    assert not set(TAU_KEYS) & set(m)
    pose = np.zeros((3, 6))
    pose[2] = np.nan  # the heading row is ignored
    assert metrics_from_trajectory(t, pose, ref)["status"] == "ok"


@pytest.mark.parametrize(
    "kw, message",
    [
        ({"pose": np.zeros((1, 6))}, r"pose: must have shape \(2, 6\)"),
        ({"pose": np.zeros((2, 5))}, r"pose: must have shape \(2, 6\)"),
        ({"pose": np.zeros(6)}, r"pose: must have shape"),
        ({"reference": np.zeros((2, 7))}, r"reference: must have shape \(2, 6\)"),
        ({"inputs": np.zeros((2, 5))}, r"inputs: must have shape \(2, 6\)"),
        ({"commands": np.zeros((1, 6))}, r"commands: must have shape"),
        ({"wheel_speeds": np.zeros((2, 7))}, r"wheel_speeds: must have shape"),
        ({"t": np.zeros((2, 3))}, r"t: must be a non-empty 1-D array"),
        ({"t": np.zeros(0)}, r"t: must be a non-empty 1-D array"),
    ],
)
def test_shapes_are_checked_naming_the_argument(kw, message):
    t, pose, ref = _log()
    args = {"t": t, "pose": pose, "reference": ref, **kw}
    with pytest.raises(ValueError, match=message):
        metrics_from_trajectory(args.pop("t"), args.pop("pose"), args.pop("reference"), **args)
