"""The compiled closed loop, sample by sample, against a plain-numpy re-implementation.

Everything below is written again from the paper (and the sampling conventions of
``simulation/kernel.py``'s docstring), without calling the library's laws, observer,
decoupling, plant or metrics: the reference is a polynomial evaluated with numpy, the
ESO is the current-form observer in closed form (l1 = 1 - beta^3,
l2 = 3/(2T)(1 - beta)^2(1 + beta), l3 = (1 - beta)^3/T^2), the laws are (23), (57)-(59)
and (45)-(47), B_r^-1 is (16) with its floor or damped regularisation, the plant (24)-(25)
with the dynamic extension (13) is integrated by a textbook RK4 with the inputs held,
and the metrics are computed from the numpy series. The two must agree to rounding
(tolerances below, about 1e-9 of the signals) on every recorded signal and metric.

Why this pins the laws: a gain moved by a few percent moves the trajectory by far more
than these tolerances; ``test_fsmc_gain_changes_move_the_run_far_beyond_the_tolerance``
measures it for the FSMC's k and beta with this same reference loop.
"""

from __future__ import annotations

import math

import numpy as np
import pytest

from wmr_adrc.scenario import scenario_from_dict
from wmr_adrc.simulation import simulate

T, DT, DURATION, AFTER = 0.01, 0.005, 2.0, 0.75
R, B = 0.1, 0.15
SLIP = {"mu_t": 0.1, "mu_s": 0.05, "mu_w": 0.2}
DIST = {
    "x": {"offset": 0.2, "slope": 0.05, "amplitude": 0.3, "frequency": 3.0, "phase": 0.5},
    "y": {"offset": -0.1, "amplitude": 0.2, "frequency": 5.0},
}
MOVING = {"x": [0.0, 0.4, 0.01], "y": [0.5, 0.1, 0.02, -0.001]}  # ascending powers of t
FROM_REST = {"x": [0.0, 0.0, 0.06, -0.004], "y": [0.0, 0.0, 0.03, -0.002]}  # v(0) = 0
GAINS = {"controller_bandwidth": 2.5, "damping": 0.9, "observer_bandwidth": 12.0, "smc_beta": 3.0, "smc_k": 0.8,
         "v_min": 0.05}  # fmt: skip


def _scenario(ref, initial, **gains):
    d = {
        "name": "pinned", "duration": DURATION, "dt": DT, "sample_time": T,
        "robot": {"wheel_radius": R, "half_track": B},
        "reference": {"kind": "polynomial", **ref}, "initial": initial, "slip": SLIP, "disturbance": DIST,
        "gains": {**GAINS, **gains}, "observer": {"form": "current"}, "metrics": {"after": AFTER},
    }  # fmt: skip
    return scenario_from_dict(d)


# ------------------------------------------------------------------ the reference loop
def _poly(c, t, der):
    c = np.polynomial.polynomial.polyder(np.asarray(c, float), der) if der else np.asarray(c, float)
    return np.polynomial.polynomial.polyval(t, c)


def _signal(d, t):
    return d.get("offset", 0.0) + d.get("slope", 0.0) * t + d.get("amplitude", 0.0) * math.sin(
        d.get("frequency", 0.0) * t + d.get("phase", 0.0))  # fmt: skip


def _signal_rate(d, t):
    f = d.get("frequency", 0.0)
    return d.get("slope", 0.0) + d.get("amplitude", 0.0) * f * math.cos(f * t + d.get("phase", 0.0))


def _rhs(t, s, u1, u2):
    """(24) with slip (25) and (13): x' = (1 + mu_t) v cos + mu_s v sin + Delta_x, ..."""
    x, y, th, v = s
    c, sn = math.cos(th), math.sin(th)
    mt, ms, mw = SLIP["mu_t"], SLIP["mu_s"], SLIP["mu_w"]
    return np.array([(1 + mt) * v * c + ms * v * sn + _signal(DIST["x"], t),
                     (1 + mt) * v * sn - ms * v * c + _signal(DIST["y"], t),
                     u2 + mw * v, u1])  # fmt: skip


def _rk4(t, s, h, u1, u2):
    k1 = _rhs(t, s, u1, u2)
    k2 = _rhs(t + h / 2, s + h / 2 * k1, u1, u2)
    k3 = _rhs(t + h / 2, s + h / 2 * k2, u1, u2)
    k4 = _rhs(t + h, s + h * k3, u1, u2)
    return s + h / 6 * (k1 + 2 * k2 + 2 * k3 + k4)


def reference_loop(ref, initial, controller, *, beta=None, k=None, boundary=0.0, singularity="floor", gamma_c=None):
    """The closed loop written again: returns (series dict, metrics dict)."""
    g = dict(GAINS)
    beta = g["smc_beta"] if beta is None else beta
    k = g["smc_k"] if k is None else k
    gc = g["controller_bandwidth"] if gamma_c is None else gamma_c
    lam1, lam2 = gc**2, 2 * g["damping"] * gc  # (22)
    v_min, w_o = g["v_min"], g["observer_bandwidth"]
    bo = math.exp(-w_o * T)  # all current-observer eigenvalues at exp(-w_o T)
    L = np.array([1 - bo**3, 1.5 / T * (1 - bo) ** 2 * (1 + bo), (1 - bo) ** 3 / T**2])
    Ad = np.array([[1, T, T * T / 2], [0, 1, T], [0, 0, 1]])
    Bd = np.array([T * T / 2, T, 0.0])
    N = round(DURATION / T) + 1
    x0, y0 = _poly(ref["x"], 0.0, 0), _poly(ref["y"], 0.0, 0)
    xd0, yd0 = _poly(ref["x"], 0.0, 1), _poly(ref["y"], 0.0, 1)
    s = np.array([initial.get("x", x0), initial.get("y", y0),
                  math.radians(initial["theta_deg"]) if "theta_deg" in initial else math.atan2(yd0, xd0),
                  initial.get("v", math.hypot(xd0, yd0))])  # fmt: skip
    v = s[3]  # the controller's dynamic-extension state (13)
    zx = np.array([s[0], v * math.cos(s[2]), 0.0])  # ESO: measured position, nominal velocity, tau = 0
    zy = np.array([s[1], v * math.sin(s[2]), 0.0])
    cols = ("t x y theta v u1 u2 nu1 nu2 zx_pos zx_vel tau_hat_x zy_pos zy_vel tau_hat_y tau_x tau_y "
            "omega_r omega_l error").split()  # fmt: skip
    out = {c: np.empty(N) for c in cols}
    for i in range(N):
        t = i * T
        x, y, th = s[0], s[1], s[2]
        c, sn = math.cos(th), math.sin(th)
        r = [_poly(ref[a], t, d) for d in range(3) for a in ("x", "y")]  # x_d, y_d, x_d', y_d', x_d'', y_d''
        hx = zx + L * (x - zx[0])  # current correction with y_k
        hy = zy + L * (y - zy[0])
        if controller == "fbadrc":  # (45)-(46) from the ESO estimates, minus the disturbance estimate
            nu1 = r[4] + lam2 * (r[2] - hx[1]) + lam1 * (r[0] - hx[0]) - hx[2]
            nu2 = r[5] + lam2 * (r[3] - hy[1]) + lam1 * (r[1] - hy[0]) - hy[2]
        else:
            ex, ey = r[0] - x, r[1] - y
            exd, eyd = r[2] - v * c, r[3] - v * sn  # nominal-model velocities
            if controller == "fbtc":  # (23)
                nu1 = r[4] + lam2 * exd + lam1 * ex
                nu2 = r[5] + lam2 * eyd + lam1 * ey
            else:  # (57)-(59)
                nus = []
                for e, ed, acc in ((ex, exd, r[4]), (ey, eyd, r[5])):
                    sigma = ed + beta * e
                    sw = sigma / (abs(sigma) + boundary) if boundary > 0 else float(np.sign(sigma))
                    nus.append(acc + beta * ed + k * sw)
                nu1, nu2 = nus
        # (16) u = B_r^-1 nu, second row regularised
        u1 = c * nu1 + sn * nu2
        q = -sn * nu1 + c * nu2
        if singularity == "damped":
            u2 = q * v / (v * v + v_min * v_min)
        else:
            u2 = q / (math.copysign(max(abs(v), v_min), v) if v != 0 else v_min)
        a1, a2 = c * u1 - v * sn * u2, sn * u1 + v * c * u2  # (14) nu applied = B_r u
        # the true lumped disturbance (33): actual flat acceleration minus the applied nu
        mt, ms, mw = SLIP["mu_t"], SLIP["mu_s"], SLIP["mu_w"]
        thd = u2 + mw * s[3]
        xdd = u1 * ((1 + mt) * c + ms * sn) + s[3] * thd * (-(1 + mt) * sn + ms * c) + _signal_rate(DIST["x"], t)
        ydd = u1 * ((1 + mt) * sn - ms * c) + s[3] * thd * ((1 + mt) * c + ms * sn) + _signal_rate(DIST["y"], t)
        row = dict(t=t, x=x, y=y, theta=th, v=s[3], u1=u1, u2=u2, nu1=a1, nu2=a2,
                   zx_pos=hx[0], zx_vel=hx[1], tau_hat_x=hx[2], zy_pos=hy[0], zy_vel=hy[1], tau_hat_y=hy[2],
                   tau_x=xdd - a1, tau_y=ydd - a2, omega_r=(s[3] + B * u2) / R, omega_l=(s[3] - B * u2) / R,
                   error=math.hypot(r[0] - x, r[1] - y))  # fmt: skip
        for cname, val in row.items():
            out[cname][i] = val
        zx = Ad @ hx + Bd * a1  # prediction to the next sample
        zy = Ad @ hy + Bd * a2
        v = v + T * u1
        for j in range(round(T / DT)):
            s = _rk4(t + j * DT, s, DT, u1, u2)
    e, tt = out["error"], out["t"]
    sel = np.arange(N) >= math.ceil(AFTER / T - 1e-9)
    metrics = {
        "rmse": math.sqrt(np.sum(e**2) / N), "rmse_after": math.sqrt(np.sum(e[sel] ** 2) / sel.sum()),
        "max_error_after": e[sel].max(), "final_error": e[-1], "iae": np.sum(e) * T, "ise": np.sum(e**2) * T,
        "itae": np.sum(tt * e) * T, "control_effort": np.sum(out["u1"] ** 2 + out["u2"] ** 2) * T,
        "tv_v": np.sum(np.abs(np.diff(out["v"]))), "tv_w": np.sum(np.abs(np.diff(out["u2"]))),
        "peak_wheel_speed": max(np.abs(out["omega_r"]).max(), np.abs(out["omega_l"]).max()),
        "saturation_fraction": 0.0,
    }  # fmt: skip
    if controller == "fbadrc":
        for a in "xy":
            metrics[f"tau_rmse_after_{a}"] = math.sqrt(np.mean((out[f"tau_hat_{a}"] - out[f"tau_{a}"])[sel] ** 2))
    return out, metrics


# ------------------------------------------------------------------ the comparisons
OFF = {"x": 0.1, "y": 0.4, "theta_deg": 15.0}
CASES = [
    ("fbtc", MOVING, OFF, {}),
    ("fsmc", MOVING, OFF, {}),  # sign(sigma), as (59)
    ("fsmc", MOVING, OFF, {"smc_boundary": 0.05}),  # boundary layer
    ("fbadrc", MOVING, OFF, {}),
    ("fbadrc", FROM_REST, {"x": 0.05, "y": -0.05}, {"singularity": "floor"}),  # B_r^-1 floored at v ~ 0
    ("fbadrc", FROM_REST, {"x": 0.05, "y": -0.05}, {"singularity": "damped"}),
    ("fsmc", FROM_REST, {"x": 0.05, "y": -0.05}, {"singularity": "damped", "smc_boundary": 0.02}),
]
# tolerances: positions and speeds agree to ~1e-12 in practice; 1e-9 leaves room for
# libm and summation-order differences, and is 1e5-1e6 times below what a gain moved by a
# few percent changes (measured in the last test)
ATOL = {"x": 1e-9, "y": 1e-9, "theta": 1e-9, "v": 1e-9, "u1": 1e-7, "u2": 1e-7, "nu1": 1e-7, "nu2": 1e-7,
        "zx_pos": 1e-9, "zx_vel": 1e-8, "tau_hat_x": 1e-6, "zy_pos": 1e-9, "zy_vel": 1e-8, "tau_hat_y": 1e-6,
        "tau_x": 1e-6, "tau_y": 1e-6, "omega_r": 1e-6, "omega_l": 1e-6, "error": 1e-9}  # fmt: skip


def _kw(gains):
    return {"boundary": gains.get("smc_boundary", 0.0), "singularity": gains.get("singularity", "floor")}


@pytest.mark.parametrize("controller, ref, initial, gains", CASES)
def test_closed_loop_equals_the_numpy_reimplementation(controller, ref, initial, gains):
    r = simulate(_scenario(ref, initial, **gains), controller)
    want, wm = reference_loop(ref, initial, controller, **_kw(gains))
    se = r.series
    assert r.metrics["status"] == "ok" and len(se["t"]) == len(want["t"])
    np.testing.assert_allclose(se["t"], want["t"], rtol=0, atol=1e-12)
    for c, tol in ATOL.items():
        np.testing.assert_allclose(se[c], want[c], rtol=0, atol=tol, err_msg=c)
    np.testing.assert_allclose(se["w"], want["u2"], rtol=0, atol=1e-7)
    np.testing.assert_allclose(se["x_ref"], [_poly(ref["x"], t, 0) for t in want["t"]], rtol=0, atol=1e-12)
    for key, val in wm.items():
        assert r.metrics[key] == pytest.approx(val, rel=1e-7, abs=1e-10), key


@pytest.mark.parametrize("controller", ["fsmc", "fbtc", "fbadrc"])
def test_streaming_metrics_without_a_record_equal_the_recorded_run(controller):
    s = _scenario(MOVING, OFF)
    want = reference_loop(MOVING, OFF, controller)[1]
    got = simulate(s, controller, record=False).metrics
    for key, val in want.items():
        assert got[key] == pytest.approx(val, rel=1e-7, abs=1e-10), key


@pytest.mark.parametrize("change", [{"k": 0.9 * GAINS["smc_k"]}, {"beta": 0.95 * GAINS["smc_beta"]},
                                    {"k": 1.03 * GAINS["smc_k"]}])  # fmt: skip
def test_fsmc_gain_changes_move_the_run_far_beyond_the_tolerance(change):
    """k or beta moved by a few percent changes the FSMC trajectory by > 1e3 x the tolerance above."""
    base, _ = reference_loop(MOVING, OFF, "fsmc")
    moved, _ = reference_loop(MOVING, OFF, "fsmc", **change)
    assert np.max(np.abs(moved["x"] - base["x"]) + np.abs(moved["y"] - base["y"])) > 1e3 * ATOL["x"]
    assert np.max(np.abs(moved["u2"] - base["u2"])) > 1e3 * ATOL["u2"]
