"""The actuator stage: limits never exceeded, saturation metric, anti-windup, config keys."""

import math

import numpy as np
import pytest

from _scenarios import catchup, paper, rest_to_rest
from wmr_adrc.controllers.laws import (
    CP_B,
    CP_MAX_V,
    CP_MAX_W,
    CP_MAX_WACC,
    CP_MAX_WHEEL,
    CP_R,
    CP_SIZE,
    CP_T,
    actuator_stage,
)
from wmr_adrc.errors import ConfigError
from wmr_adrc.simulation import simulate
from wmr_adrc.simulation.metrics import metrics_from_series

R, B = 0.1, 0.15


def _cp(W=math.inf, A=math.inf, V=math.inf, Wb=math.inf, T=0.01):
    cp = np.zeros(CP_SIZE)
    cp[CP_R], cp[CP_B], cp[CP_T] = R, B, T
    cp[CP_MAX_WHEEL], cp[CP_MAX_WACC], cp[CP_MAX_V], cp[CP_MAX_W] = W, A, V, Wb
    return cp


@pytest.mark.parametrize("u1, u2", [(0.3, -2.0), (-1e8, 1e8), (0.0, 0.0), (5e-324, -7.25)])
def test_unlimited_stage_returns_its_input_bit_for_bit(u1, u2):
    a, w, v_next = actuator_stage(_cp(), 0.4, 0.1, u1, u2)
    assert (a, w) == (u1, u2) and v_next == 0.4 + 0.01 * u1


def test_stage_against_hand_computed_cases():
    # wheel speed: v = 0.5, W = 10 -> |w| <= (1 - 0.5) / 0.15; u1 must keep |v_next| + b|w| <= 1
    a, w, vn = actuator_stage(_cp(W=10.0), 0.5, 0.0, 100.0, 100.0)
    assert w == pytest.approx(0.5 / B, rel=1e-9) and vn == pytest.approx(0.5, rel=1e-9)
    # rate: T|u1| + b|dw| <= r A T, request scaled along its direction: (1, 1) -> factor
    T, A = 0.01, 10.0
    a, w, vn = actuator_stage(_cp(A=A, T=T), 0.0, 0.0, 1.0, 1.0)
    sc = R * A * T / (T * 1.0 + B * 1.0)
    assert a == pytest.approx(sc, rel=1e-9) and w == pytest.approx(sc, rel=1e-9)
    # v and w bounds
    a, w, vn = actuator_stage(_cp(V=0.3, Wb=1.0), 0.25, 0.0, 100.0, -5.0)
    assert w == pytest.approx(-1.0, rel=1e-9) and vn == pytest.approx(0.3, rel=1e-9)


LIMITS = [
    {"max_wheel_speed": 12.0},
    {"max_wheel_speed": 20.0, "max_wheel_accel": 60.0},
    {"max_v": 0.8, "max_w": 2.0},
    {"max_wheel_speed": 15.0, "max_wheel_accel": 100.0, "max_v": 1.0, "max_w": 4.0},
]


@pytest.mark.parametrize("lim", LIMITS)
@pytest.mark.parametrize("controller", ["fbtc", "fsmc", "fbadrc"])
def test_simulated_commands_never_exceed_the_limits(lim, controller):
    s = paper(duration=4.0, dt=0.002, sample_time=0.002, actuator=lim)
    r = simulate(s, controller)
    se, T = r.series, s.sample_time
    assert r.metrics["status"] == "ok"
    W = lim.get("max_wheel_speed", math.inf)
    tol = 1 + 1e-9
    assert np.all(np.abs(se["omega_r"]) <= W * tol) and np.all(np.abs(se["omega_l"]) <= W * tol)
    v_end = se["v"] + T * se["u1"]
    assert np.all(np.abs(v_end) + B * np.abs(se["w"]) <= R * W * tol)
    assert np.all(np.abs(se["w"]) <= lim.get("max_w", math.inf) * tol)
    assert np.all(np.abs(se["v"]) <= lim.get("max_v", math.inf) * tol)
    A = lim.get("max_wheel_accel", math.inf)
    dw = np.abs(np.diff(se["w"]))
    assert np.all(T * np.abs(se["u1"][1:]) + B * dw <= R * A * T * tol)
    # the metric counts the flagged samples, and matches the numpy recomputation
    frac = r.metrics["saturation_fraction"]
    assert 0.0 < frac <= 1.0
    assert frac == pytest.approx(metrics_from_series(se, T, s.metrics.after, controller)["saturation_fraction"])


def test_no_saturation_without_limits():
    r = simulate(paper(duration=3.0), "fbadrc", record=False)
    assert r.metrics["saturation_fraction"] == 0.0


def test_eso_does_not_wind_up():
    """Catch-up at the wheel-speed limit: with the applied command fed to the ESO the
    error recovers once the limit releases; fed the requested command, it winds up."""
    good = simulate(catchup(anti_windup=True), "fbadrc")
    bad = simulate(catchup(anti_windup=False), "fbadrc")
    free = simulate(catchup(limited=False), "fbadrc")
    t, sat = good.series["t"], good.series["saturated"]
    t_release = t[np.nonzero(sat)[0][-1]]
    assert 0.5 < t_release < 4.0  # the limit was active, then released
    assert good.metrics["max_error_after"] < 2e-3  # recovered by t = 6 s (started 1 m off)
    assert good.metrics["final_error"] < 1e-4
    assert bad.metrics["max_error_after"] > 100 * good.metrics["max_error_after"]
    assert bad.metrics["saturation_fraction"] > 3 * good.metrics["saturation_fraction"]
    assert free.metrics["saturation_fraction"] == 0.0 and free.metrics["peak_wheel_speed"] > 8.0


@pytest.mark.parametrize("singularity", ["floor", "damped"])
@pytest.mark.parametrize("controller", ["fbtc", "fbadrc"])
@pytest.mark.parametrize("limited", [False, True])
def test_reference_starting_at_rest_is_tracked(singularity, controller, limited):
    act = {"max_wheel_speed": 10.0, "max_wheel_accel": 20.0} if limited else {}
    s = rest_to_rest(gains={"singularity": singularity}, actuator=act)
    r = simulate(s, controller)
    se = r.series
    assert r.metrics["status"] == "ok"
    assert all(np.all(np.isfinite(v)) for v in se.values())
    # the reference starts with v = 0: |w| stays of the order of the reference's, not |nu| / v_min
    assert np.max(np.abs(se["w"])) < 2.0
    assert r.metrics["rmse"] < 5e-3 and r.metrics["final_error"] < 1e-4


def test_fsmc_from_rest_stays_bounded():
    # sign() chatters at v ~ 0: w is bounded by the regularisation |q| / v_min, never NaN
    for singularity in ("floor", "damped"):
        r = simulate(rest_to_rest(gains={"singularity": singularity}), "fsmc")
        se = r.series
        assert r.metrics["status"] == "ok" and all(np.all(np.isfinite(v)) for v in se.values())
        assert np.max(np.abs(se["w"])) < 400.0 and r.metrics["final_error"] < 0.05


@pytest.mark.parametrize(
    "section, msg",
    [
        ({"max_wheel_speed": -1.0}, "actuator.max_wheel_speed: must be > 0"),
        ({"max_wheel_accel": 0}, "actuator.max_wheel_accel: must be > 0"),
        ({"max_v": "fast"}, "actuator.max_v: must be a number"),
        ({"anti_windup": 1}, "actuator.anti_windup: must be true or false"),
        ({"max_torque": 1.0}, "actuator.max_torque: unknown key"),
    ],
)
def test_actuator_config_errors_name_the_key(section, msg):
    with pytest.raises(ConfigError, match=msg):
        paper(actuator=section)


def test_start_speed_beyond_the_limits_is_refused():
    s = paper(actuator={"max_wheel_speed": 5.0})  # 0.5 m/s < the reference's 0.6 m/s start
    with pytest.raises(ConfigError, match="initial.v"):
        simulate(s, "fbadrc")


def test_actuator_section_round_trips():
    s = paper(actuator={"max_wheel_speed": 12.0, "anti_windup": False})
    d = s.to_dict()
    assert d["actuator"] == {"max_wheel_speed": 12.0, "anti_windup": False}
    assert paper(**d) == s
