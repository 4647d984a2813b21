"""The plant (24)-(25) with the dynamic extension (13), its RK4 step and the wheel maps, against formulas.

Every compiled function is compared with the paper's equation written out here, and the
RK4 step with a textbook RK4 in numpy (and with its own order: halving h divides the
error by ~16).
"""

from __future__ import annotations

import math

import numpy as np
import pytest

from wmr_adrc.robot.kinematics import (
    body_to_wheels,
    flat_acceleration,
    flat_acceleration_cs,
    ideal_rhs,
    nonholonomic_residual,
    uncertain_velocity,
    wheels_to_body,
)
from wmr_adrc.robot.plant import plant_rhs, rk4_step, rk4_step_dist, rotate
from wmr_adrc.robot.signals import (
    DT,
    Signal,
    disturbance_table,
    dt_width,
    table_rate,
    table_value,
)

SLIPS = [(0.0, 0.0, 0.0), (0.1, 0.05, 0.2), (-0.2, -0.15, -0.4)]
STATES = [(0.3, 0.8, 0.5, -0.7), (2.6, -0.4, -1.1, 2.0), (-1.9, 1.3, 0.2, 0.0)]  # theta, v, u1 / v', u2 = w


def _plant(th, v, u1, u2, mt, ms, mw, dx, dy):
    """(24) with the slip velocities (25) v_t = mu_t v, v_s = mu_s v, w_s = mu_w v, and (13) v' = u1."""
    c, s = math.cos(th), math.sin(th)
    return (c * v + mt * v * c + ms * v * s + dx, s * v + mt * v * s - ms * v * c + dy, u2 + mw * v, u1)


@pytest.mark.parametrize("th, v, u1, u2", STATES)
@pytest.mark.parametrize("mt, ms, mw", SLIPS)
def test_plant_rhs_and_uncertain_velocity_are_24_25(th, v, u1, u2, mt, ms, mw):
    dx, dy = 0.3, -0.45
    want = _plant(th, v, u1, u2, mt, ms, mw, dx, dy)
    np.testing.assert_allclose(plant_rhs(math.cos(th), math.sin(th), v, u1, u2, mt, ms, mw, dx, dy), want,
                               rtol=1e-14, atol=1e-15)  # fmt: skip
    np.testing.assert_allclose(uncertain_velocity(th, v, u2, mt, ms, mw, dx, dy), want[:3], rtol=1e-14, atol=1e-15)


@pytest.mark.parametrize("th, v, u1, u2", STATES)
@pytest.mark.parametrize("mt, ms, mw", SLIPS)
def test_flat_acceleration_is_the_derivative_of_24_along_13(th, v, u1, u2, mt, ms, mw):
    ddx, ddy = 0.2, -0.6  # disturbance rates
    # d/dt of (24) by central differences of the plant along its own flow (inputs held, disturbance ramps)
    h = 1e-5

    def vel(tt):
        th_t, v_t = th + tt * (u2 + mw * v) + 0.5 * tt * tt * mw * u1, v + tt * u1
        return np.array(_plant(th_t, v_t, u1, u2, mt, ms, mw, ddx * tt, ddy * tt)[:2])

    want = (vel(h) - vel(-h)) / (2 * h)
    np.testing.assert_allclose(flat_acceleration(th, v, u1, u2, mt, ms, mw, ddx, ddy), want, rtol=1e-7, atol=1e-8)
    np.testing.assert_allclose(flat_acceleration_cs(math.cos(th), math.sin(th), v, u1, u2, mt, ms, mw, ddx, ddy),
                               want, rtol=1e-7, atol=1e-8)  # fmt: skip


def test_wheel_maps_and_ideal_kinematics_are_1_to_4():
    r, b = 0.1, 0.15
    v, w = 0.6, -1.2
    np.testing.assert_allclose(body_to_wheels(v, w, r, b), ((v + b * w) / r, (v - b * w) / r), rtol=1e-15)
    wr, wl = 7.0, 3.0
    np.testing.assert_allclose(wheels_to_body(wr, wl, r, b), (r * (wr + wl) / 2, r * (wr - wl) / (2 * b)), rtol=1e-15)
    th = 0.7
    np.testing.assert_allclose(ideal_rhs(th, v, w), (v * math.cos(th), v * math.sin(th), w), rtol=1e-15)
    assert nonholonomic_residual(0.3, -0.2, th) == pytest.approx(0.3 * math.sin(th) + 0.2 * math.cos(th), rel=1e-15)


@pytest.mark.parametrize("delta", [0.0, 1e-3, -0.015625, 0.015625, 0.0156251, -0.04, 0.2, -0.25, 0.2500001, 0.9, -2.0])
def test_rotate_is_angle_addition(delta):
    th = 1.1
    got = rotate(th, math.cos(th), math.sin(th), delta)
    np.testing.assert_allclose(got, (math.cos(th + delta), math.sin(th + delta)), rtol=0, atol=4e-16)


@pytest.mark.parametrize("frac", [0.999, 1.0, -0.999, -1.0])
@pytest.mark.parametrize("edge", ["ROTATE_SHORT_MAX", "ROTATE_SERIES_MAX"])
def test_rotate_series_to_a_few_ulp_at_the_edges_of_its_ranges(edge, frac):
    """At th = 0 the result is the series itself: sin(delta) is small, so a relative check
    sees a dropped last term (delta^7 / 5040 at 2^-6: 3e-15 relative) that the absolute
    4e-16 above does not."""
    from wmr_adrc.robot import plant

    delta = frac * getattr(plant, edge)
    c, s = rotate(0.0, 1.0, 0.0, delta)
    assert s == pytest.approx(math.sin(delta), rel=1e-15, abs=0.0)
    assert c == pytest.approx(math.cos(delta), rel=4e-16, abs=0.0)


def _rk4_numpy(s, h, u1, u2, slip, d0, dm, d1):
    f = lambda s, d: np.array(_plant(s[2], s[3], u1, u2, *slip, *d))  # noqa: E731
    k1 = f(s, d0)
    k2 = f(s + h / 2 * k1, dm)
    k3 = f(s + h / 2 * k2, dm)
    k4 = f(s + h * k3, d1)
    return s + h / 6 * (k1 + 2 * k2 + 2 * k3 + k4)


@pytest.mark.parametrize("slip", SLIPS)
@pytest.mark.parametrize("u1, u2", [(0.4, 1.5), (-1.0, -3.0)])
def test_rk4_step_is_classical_rk4(slip, u1, u2):
    s0 = np.array([0.2, -0.1, 0.8, 0.6])
    h = 0.01
    d0, dm, d1 = (0.3, -0.2), (0.35, -0.15), (0.41, -0.12)
    got = rk4_step_dist(*s0, math.cos(s0[2]), math.sin(s0[2]), h, u1, u2, *slip, *d0, *dm, *d1)
    np.testing.assert_allclose(got, _rk4_numpy(s0, h, u1, u2, slip, d0, dm, d1), rtol=0, atol=1e-15)


def test_rk4_step_with_signals_and_its_fourth_order():
    sx, sy = Signal(0.2, 0.1, ((0.5, 3.0, 0.4),)), Signal(-0.3, 0.0, ((0.2, 5.0, 0.0), (0.1, 1.0, 1.0)))
    px, py = sx.pack(), sy.pack()
    slip, u1, u2, t = (0.1, 0.05, 0.2), 0.5, 2.0, 0.37
    s0 = np.array([0.2, -0.1, 0.8, 0.6])

    def step(h):
        return rk4_step(*s0, math.cos(s0[2]), math.sin(s0[2]), t, h, u1, u2, *slip, px, py, sx(t), sy(t))

    h = 0.02
    x, y, th, v, d1x, d1y = step(h)
    want = _rk4_numpy(s0, h, u1, u2, slip, (sx(t), sy(t)), (sx(t + h / 2), sy(t + h / 2)), (sx(t + h), sy(t + h)))
    np.testing.assert_allclose((x, y, th, v), want, rtol=0, atol=1e-15)
    assert (d1x, d1y) == pytest.approx((sx(t + h), sy(t + h)), rel=1e-14)
    # fourth order: against a fine solution, the error of h/2 is ~1/16 of the error of h
    fine = s0.copy()
    for k in range(400):
        tk = t + k * h / 400
        fine = _rk4_numpy(fine, h / 400, u1, u2, slip, (sx(tk), sy(tk)), (sx(tk + h / 800), sy(tk + h / 800)),
                          (sx(tk + h / 400), sy(tk + h / 400)))  # fmt: skip
    e1 = np.abs(np.array(step(h)[:4]) - fine).max()
    half = np.array(rk4_step(*s0, math.cos(s0[2]), math.sin(s0[2]), t, h / 2, u1, u2, *slip, px, py, sx(t), sy(t))[:4])
    s1 = half
    e2 = np.abs(np.array(rk4_step(*s1, math.cos(s1[2]), math.sin(s1[2]), t + h / 2, h / 2, u1, u2, *slip, px, py,
                                  sx(t + h / 2), sy(t + h / 2))[:4]) - fine).max()  # fmt: skip
    assert 8 < e1 / e2 < 40


def test_disturbance_table_holds_the_signal_values():
    sx, sy = Signal(0.2, 0.1, ((0.5, 3.0, 0.4), (0.1, 7.0, 0.0))), Signal(-0.3, 0.05, ((0.2, 5.0, 0.3),))
    px, py = sx.pack(), sy.pack()
    N, n_sub, dt = 7, 3, 0.004
    T = n_sub * dt
    tab = disturbance_table(px, py, N, n_sub, dt, T)
    DT_SIN0, DT_COS0, DT_STAGE = DT.sin0, DT.cos0, len(DT)
    assert tab.shape == (3, N, dt_width(n_sub)) and dt_width(n_sub) == 2 + 2 * n_sub
    for k in range(N):
        t = k * T
        assert tab[0, k, DT_SIN0] == pytest.approx(math.sin(3.0 * t + 0.4), abs=1e-15)
        assert tab[1, k, DT_COS0] == pytest.approx(math.cos(7.0 * t), abs=1e-15)
        assert tab[2, k, DT_SIN0] == pytest.approx(math.sin(5.0 * t + 0.3), abs=1e-15)
        assert table_value(px, tab, 0, k, DT_SIN0, t) == pytest.approx(sx(t), abs=1e-15)
        assert table_value(py, tab, 2, k, DT_SIN0, t) == pytest.approx(sy(t), abs=1e-15)
        assert table_rate(px, tab, 0, k) == pytest.approx(sx.rate(t), abs=1e-14)
        assert table_rate(py, tab, 2, k) == pytest.approx(sy.rate(t), abs=1e-14)
        for j in range(n_sub):
            tm, te = t + j * dt + dt / 2, t + (j + 1) * dt
            assert table_value(px, tab, 0, k, DT_STAGE + 2 * j, tm) == pytest.approx(sx(tm), abs=1e-15)
            assert table_value(py, tab, 2, k, DT_STAGE + 2 * j + 1, te) == pytest.approx(sy(te), abs=1e-15)
