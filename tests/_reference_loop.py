"""The closed loop written again in plain numpy, from the paper, for the pinned tests.

Nothing here calls the library's laws, observer, decoupling, plant or metrics (only its
``cos_sin`` of the measured heading, below): the
reference is a polynomial evaluated with numpy, the ESO the current-form observer in
closed form (l1 = 1 - beta^3, l2 = 3/(2T)(1 - beta)^2(1 + beta), l3 = (1 - beta)^3/T^2),
the laws (23), (57)-(59) and (45)-(47), B_r^-1 (16) with the floor or damped
regularisation, the plant (24)-(25) with the dynamic extension (13) under a textbook
RK4 with the inputs held, and the metrics computed from the numpy series. Sampling
conventions are those of ``simulation/kernel.py``'s docstring (no actuator limits, a
perfect sensor).
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field

import numpy as np

from wmr_adrc.robot.trig import cos_sin


@dataclass(frozen=True)
class World:
    """One run's numbers (SI units); ``ref`` = polynomial coefficients, ascending powers of t."""

    ref: dict
    T: float = 0.01
    dt: float = 0.005
    duration: float = 2.0
    after: float = 0.75
    r: float = 0.1
    b: float = 0.15
    slip: tuple = (0.0, 0.0, 0.0)  # mu_t, mu_s, mu_w
    dist: dict = field(default_factory=dict)  # {"x": {"offset", "slope", "amplitude", "frequency", "phase"}, "y": ...}
    gamma_c: float = 2.0
    damping: float = 1.0
    w_o: float = 6.0
    beta: float = 5.0
    k: float = 10.0
    boundary: float = 0.0
    v_min: float = 0.05
    singularity: str = "floor"


def poly(c, t, der=0):
    c = np.asarray(c, float)
    return np.polynomial.polynomial.polyval(t, np.polynomial.polynomial.polyder(c, der) if der else c)


def _signal(d, t):
    return d.get("offset", 0.0) + d.get("slope", 0.0) * t + d.get("amplitude", 0.0) * math.sin(
        d.get("frequency", 0.0) * t + d.get("phase", 0.0))  # fmt: skip


def _signal_rate(d, t):
    f = d.get("frequency", 0.0)
    return d.get("slope", 0.0) + d.get("amplitude", 0.0) * f * math.cos(f * t + d.get("phase", 0.0))


def _rhs(w: World, t, s, u1, u2):
    """(24) with slip (25) and (13): x' = (1 + mu_t) v cos + mu_s v sin + Delta_x, ..."""
    x, y, th, v = s
    c, sn = math.cos(th), math.sin(th)
    mt, ms, mw = w.slip
    dx, dy = _signal(w.dist.get("x", {}), t), _signal(w.dist.get("y", {}), t)
    return np.array([(1 + mt) * v * c + ms * v * sn + dx, (1 + mt) * v * sn - ms * v * c + dy, u2 + mw * v, u1])


def _rk4(w: World, t, s, h, u1, u2):
    k1 = _rhs(w, t, s, u1, u2)
    k2 = _rhs(w, t + h / 2, s + h / 2 * k1, u1, u2)
    k3 = _rhs(w, t + h / 2, s + h / 2 * k2, u1, u2)
    k4 = _rhs(w, t + h, s + h * k3, u1, u2)
    return s + h / 6 * (k1 + 2 * k2 + 2 * k3 + k4)


def reference_loop(w: World, initial: dict, controller: str):
    """Simulate ``controller`` in ``w`` from ``initial`` (TOML [initial] keys); returns (series, metrics)."""
    T, ref = w.T, w.ref
    lam1, lam2 = w.gamma_c**2, 2 * w.damping * w.gamma_c  # (22)
    bo = math.exp(-w.w_o * T)  # all current-observer eigenvalues at exp(-w_o T)
    L = np.array([1 - bo**3, 1.5 / T * (1 - bo) ** 2 * (1 + bo), (1 - bo) ** 3 / T**2])
    Ad = np.array([[1, T, T * T / 2], [0, 1, T], [0, 0, 1]])
    Bd = np.array([T * T / 2, T, 0.0])
    N = round(w.duration / T) + 1
    x0, y0 = poly(ref["x"], 0.0), poly(ref["y"], 0.0)
    xd0, yd0 = poly(ref["x"], 0.0, 1), poly(ref["y"], 0.0, 1)
    s = np.array([initial.get("x", x0), initial.get("y", y0),
                  math.radians(initial["theta_deg"]) if "theta_deg" in initial else math.atan2(yd0, xd0),
                  initial.get("v", math.hypot(xd0, yd0))])  # fmt: skip
    v = s[3]  # the controller's dynamic-extension state (13)
    zx = np.array([s[0], v * math.cos(s[2]), 0.0])  # ESO: measured position, nominal velocity, tau = 0
    zy = np.array([s[1], v * math.sin(s[2]), 0.0])
    mt, ms, mw = w.slip
    out = {}
    for i in range(N):
        t = i * T
        x, y, th = s[0], s[1], s[2]
        # the measured heading's cos, sin as every compiled loop takes them (one primitive, not
        # a law: FSMC's sign() chattering at v ~ 0 turns a last-bit difference into another run)
        c, sn = cos_sin(th)
        r = [poly(ref[a], t, d) for d in range(3) for a in ("x", "y")]  # x_d, y_d, x_d', y_d', x_d'', y_d''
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
                    sigma = ed + w.beta * e
                    sw = sigma / (abs(sigma) + w.boundary) if w.boundary > 0 else float(np.sign(sigma))
                    nus.append(acc + w.beta * ed + w.k * sw)
                nu1, nu2 = nus
        # (16) u = B_r^-1 nu, second row regularised
        u1 = c * nu1 + sn * nu2
        q = -sn * nu1 + c * nu2
        if w.singularity == "damped":
            u2 = q * v / (v * v + w.v_min**2)
        else:
            u2 = q / (math.copysign(max(abs(v), w.v_min), v) if v != 0 else w.v_min)
        a1, a2 = c * u1 - v * sn * u2, sn * u1 + v * c * u2  # (14) nu applied = B_r u
        # the true lumped disturbance (33): actual flat acceleration minus the applied nu
        thd = u2 + mw * s[3]
        xdd = u1 * ((1 + mt) * c + ms * sn) + s[3] * thd * (-(1 + mt) * sn + ms * c)
        ydd = u1 * ((1 + mt) * sn - ms * c) + s[3] * thd * ((1 + mt) * c + ms * sn)
        xdd += _signal_rate(w.dist.get("x", {}), t)
        ydd += _signal_rate(w.dist.get("y", {}), t)
        row = dict(t=t, x=x, y=y, theta=th, v=s[3], u1=u1, u2=u2, nu1=a1, nu2=a2, nu1_req=nu1, nu2_req=nu2,
                   zx_pos=hx[0], zx_vel=hx[1], tau_hat_x=hx[2], zy_pos=hy[0], zy_vel=hy[1], tau_hat_y=hy[2],
                   tau_x=xdd - a1, tau_y=ydd - a2, omega_r=(s[3] + w.b * u2) / w.r, omega_l=(s[3] - w.b * u2) / w.r,
                   error=math.hypot(r[0] - x, r[1] - y))  # fmt: skip
        for cname, val in row.items():
            out.setdefault(cname, np.empty(N))[i] = val
        zx = Ad @ hx + Bd * a1  # prediction to the next sample
        zy = Ad @ hy + Bd * a2
        v = v + T * u1
        for j in range(round(T / w.dt)):
            s = _rk4(w, t + j * w.dt, s, w.dt, u1, u2)
    e, tt = out["error"], out["t"]
    sel = np.arange(N) >= math.ceil(w.after / T - 1e-9)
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
