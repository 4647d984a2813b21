"""The compiled closed loop: uncertain plant (24)+(13) under RK4, sampled controller.

One function, :func:`run_closed_loop`, integrates the plant with fixed-step RK4 at dt,
runs :func:`wmr_adrc.controllers.laws.controller_step` every ``n_sub`` steps
(``sample_time = n_sub * dt``) with the inputs held (zero-order hold), accumulates the
metrics as it goes (streaming, so the batch engine needs no time series) and, when the
record array has rows, writes one row per sample.

Simulation parameter vector ``sp`` (indices below). The plant state is
``[x, y, theta, v]``: v is the dynamic-extension state (13), ``v' = u1``; the
controller keeps its own copy, which agrees with the plant's at every sample.

Measurement path (``[sensor]``): the controller sees the pose sampled every
``SP_MDIV`` controller samples (held in between), ``SP_DELAY`` samples late, plus the
pre-drawn Gaussian noise ``noise[k]`` of the sample k it was taken at. Defaults (0
delay, every sample, no noise) give the true pose.

The disturbances Delta_x, Delta_y (packed signals) are evaluated through their
disturbance table (:func:`disturbance_table`: the sinusoids' sines at every RK4 stage
time, shareable between runs); the loop itself is :func:`closed_loop`, compiled without
reference counting.
"""

from __future__ import annotations

import numpy as np

from wmr_adrc.controllers.laws import (
    CP_T,
    OUT_NU1,
    OUT_NU2,
    OUT_SAT,
    OUT_SIZE,
    OUT_U1,
    OUT_U2,
    OUT_ZX,
    OUT_ZY,
    controller_step_cs,
)
from wmr_adrc.jit import njit
from wmr_adrc.robot.kinematics import flat_acceleration_cs
from wmr_adrc.robot.signals import signal_value

SP_DT = 0
SP_NSUB = 1
SP_NSAMPLES = 2
SP_R = 3
SP_B = 4
SP_MU_T = 5
SP_MU_S = 6
SP_MU_W = 7
SP_X0 = 8
SP_Y0 = 9
SP_TH0 = 10
SP_V0 = 11
SP_AFTER = 12  # first sample index counted in the *_after metrics
SP_DELAY = 13  # measurement delay [whole controller samples]
SP_MDIV = 14  # a new measurement every SP_MDIV controller samples (>= 1)
SP_SIZE = 15

#: |x|, |y| or |v| beyond this (or any non-finite value) ends a run as diverged.
DIVERGENCE_LIMIT = 1.0e6

# record columns (one row per controller sample)
REC_COLUMNS = (
    "t", "x", "y", "theta", "v", "w", "omega_r", "omega_l",
    "x_ref", "y_ref", "error_x", "error_y", "error",
    "u1", "u2", "nu1", "nu2",
    "zx_pos", "zx_vel", "tau_hat_x", "zy_pos", "zy_vel", "tau_hat_y",
    "tau_x", "tau_y",
    "x_meas", "y_meas", "theta_meas", "saturated",
)  # fmt: skip
REC_SIZE = len(REC_COLUMNS)

# metric accumulator layout returned by run_closed_loop
M_STATUS = 0  # 0 ok, 1 diverged
M_TFAIL = 1
M_NDONE = 2  # samples completed
M_SSE = 3  # sum e^2 over all samples
M_SSE_AFTER = 4
M_NAFTER = 5
M_MAX_AFTER = 6
M_FINAL = 7
M_IAE = 8
M_ISE = 9
M_ITAE = 10
M_EFFORT = 11
M_TV_V = 12
M_TV_W = 13
M_PEAK_WHEEL = 14
M_TAU_SSE_X = 15
M_TAU_SSE_Y = 16
M_SAT = 17  # samples in which the actuator stage limited the command
M_SIZE = 18


@njit(cache=True, inline="always")
def plant_rhs(c, s, v, u1, u2, mu_t, mu_s, mu_w, dx, dy):
    """(24) with slip (25) and the dynamic extension (13): ``(x', y', theta', v')``.

    ``c, s`` are cos, sin of theta; ``dx, dy`` the disturbances Delta_x, Delta_y.
    """
    a = (1.0 + mu_t) * v
    b = mu_s * v
    return a * c + b * s + dx, a * s - b * c + dy, u2 + mu_w * v, u1


@njit(cache=True, inline="always")
def rk4_step(x, y, th, v, c0, s0, t, h, u1, u2, mu_t, mu_s, mu_w, sigx, sigy, d0x, d0y):
    """One classical RK4 step of (24)+(13), inputs held, disturbances from the packed signals.

    ``c0, s0`` are cos, sin of th and ``d0x, d0y`` the disturbances at t (the caller
    has them already). Returns ``(x, y, th, v, d1x, d1y)`` at t + h, with the
    disturbances at t + h for the next step. (The kernel reads the disturbances from
    its table and calls :func:`rk4_step_dist` directly.)
    """
    hh = 0.5 * h
    dmx = signal_value(sigx, t + hh)
    dmy = signal_value(sigy, t + hh)
    d1x = signal_value(sigx, t + h)
    d1y = signal_value(sigy, t + h)
    x, y, th, v = rk4_step_dist(x, y, th, v, c0, s0, h, u1, u2, mu_t, mu_s, mu_w, d0x, d0y, dmx, dmy, d1x, d1y)
    return x, y, th, v, d1x, d1y


#: |delta| up to which :func:`rotate` uses its series (beyond: libm cos/sin of theta + delta)
ROTATE_SERIES_MAX = 0.25


@njit(cache=True, inline="always")
def rotate(th, c0, s0, delta):
    """``(cos(th + delta), sin(th + delta))`` from ``c0, s0`` = cos, sin of th.

    An RK4 stage turns the heading by a small angle (delta = h theta'/2 or h theta'),
    so the angle-addition formula with Taylor series of cos and sin of delta replaces
    two libm calls: the series is cut after delta^12 (cos) and delta^11 (sin), whose
    remainders are below 1e-17 for |delta| <= 0.25. Larger turns (w beyond 500 rad/s
    at h = 1 ms) fall back to libm.
    """
    if abs(delta) > ROTATE_SERIES_MAX:
        return np.cos(th + delta), np.sin(th + delta)
    d2 = delta * delta
    cd = 1.0 + d2 * (-1.0 / 2 + d2 * (1.0 / 24 + d2 * (-1.0 / 720 + d2 * (1.0 / 40320 + d2 * (
        -1.0 / 3628800 + d2 / 479001600)))))  # fmt: skip
    sd = delta * (1.0 + d2 * (-1.0 / 6 + d2 * (1.0 / 120 + d2 * (-1.0 / 5040 + d2 * (1.0 / 362880 + d2 * (
        -1.0 / 39916800))))))  # fmt: skip
    return c0 * cd - s0 * sd, s0 * cd + c0 * sd


@njit(cache=True, inline="always")
def rk4_step_dist(x, y, th, v, c0, s0, h, u1, u2, mu_t, mu_s, mu_w, d0x, d0y, dmx, dmy, d1x, d1y):
    """One classical RK4 step of (24)+(13), inputs held. Scalars in, scalars out.

    ``c0, s0`` are cos, sin of th; ``d0*, dm*, d1*`` the disturbances at the step's
    start, middle and end. Returns ``(x, y, th, v)`` at t + h.
    """
    hh = 0.5 * h
    a1, b1, c1, e1 = plant_rhs(c0, s0, v, u1, u2, mu_t, mu_s, mu_w, d0x, d0y)
    c2_, s2_ = rotate(th, c0, s0, hh * c1)  # heading th + h/2 k1
    v2 = v + hh * e1
    a2, b2, c2, e2 = plant_rhs(c2_, s2_, v2, u1, u2, mu_t, mu_s, mu_w, dmx, dmy)
    c3_, s3_ = rotate(th, c0, s0, hh * c2)  # th + h/2 k2
    v3 = v + hh * e2
    a3, b3, c3, e3 = plant_rhs(c3_, s3_, v3, u1, u2, mu_t, mu_s, mu_w, dmx, dmy)
    c4_, s4_ = rotate(th, c0, s0, h * c3)  # th + h k3
    v4 = v + h * e3
    a4, b4, c4, e4 = plant_rhs(c4_, s4_, v4, u1, u2, mu_t, mu_s, mu_w, d1x, d1y)
    w6 = h / 6.0
    return (
        x + w6 * (a1 + 2.0 * a2 + 2.0 * a3 + a4),
        y + w6 * (b1 + 2.0 * b2 + 2.0 * b3 + b4),
        th + w6 * (c1 + 2.0 * c2 + 2.0 * c3 + c4),
        v + w6 * (e1 + 2.0 * e2 + 2.0 * e3 + e4),
    )


# ---- disturbance table
# The disturbances are functions of time only, evaluated at the same times in every
# run: sample starts t_k = k T and the RK4 stage times t_k + j dt + {dt/2, dt}. Their
# sines (and the cosines at t_k, for the rates) are tabulated once per distinct set of
# (frequency, phase), shape (rows, N, dt_width(n_sub)), rows = the x sinusoids then the
# y sinusoids, and shared by every run that differs only in amplitudes, offsets, slopes,
# slip, gains, initial state... The table holds exactly the values signal_value /
# signal_rate compute (same expressions, same times), so the results are bit for bit
# those of evaluating the signals in the loop, without the sin() calls there.
DT_SIN0 = 0  # sin(f t_k + p)
DT_COS0 = 1  # cos(f t_k + p)
DT_STAGE = 2  # then per substep j: sin at t_k + j dt + dt/2 (2 + 2j), at + dt (3 + 2j)


def dt_width(n_sub: int) -> int:
    """Columns of the disturbance table for ``n_sub`` plant steps per controller sample."""
    return DT_STAGE + 2 * int(n_sub)


@njit(cache=True, nogil=True)
def fill_disturbance_table(sigx, sigy, N, n_sub, dt, T, tab):
    """Fill ``tab`` (float64[nx + ny, >= N, >= dt_width(n_sub)]) for the packed signals."""
    nx = int(sigx[2])
    ny = int(sigy[2])
    hh = 0.5 * dt
    for r in range(nx + ny):
        if r < nx:
            f = sigx[4 + 3 * r]
            p = sigx[5 + 3 * r]
        else:
            f = sigy[4 + 3 * (r - nx)]
            p = sigy[5 + 3 * (r - nx)]
        for k in range(N):
            t = k * T
            tab[r, k, DT_SIN0] = np.sin(f * t + p)
            tab[r, k, DT_COS0] = np.cos(f * t + p)
            for j in range(n_sub):
                tj = t + j * dt
                tab[r, k, DT_STAGE + 2 * j] = np.sin(f * (tj + hh) + p)
                tab[r, k, DT_STAGE + 2 * j + 1] = np.sin(f * (tj + dt) + p)


def disturbance_table(sigx, sigy, N: int, n_sub: int, dt: float, T: float) -> np.ndarray:
    """The disturbance table of one run (see :func:`fill_disturbance_table`)."""
    tab = np.empty((int(sigx[2]) + int(sigy[2]), int(N), dt_width(n_sub)))
    fill_disturbance_table(sigx, sigy, int(N), int(n_sub), float(dt), float(T), tab)
    return tab


@njit(cache=True, inline="always")
def table_value(sig, tab, row0, k, col, t):
    """signal_value(sig, t) with the sines read from ``tab[row0 + i, k, col]``."""
    out = sig[0] + sig[1] * t
    n = int(sig[2])
    for i in range(n):
        out += sig[3 + 3 * i] * tab[row0 + i, k, col]
    return out


@njit(cache=True, inline="always")
def table_rate(sig, tab, row0, k):
    """signal_rate(sig, t_k) with the cosines read from the table."""
    out = sig[1]
    n = int(sig[2])
    for i in range(n):
        j = 3 + 3 * i
        out += sig[j] * sig[j + 1] * tab[row0 + i, k, DT_COS0]
    return out


@njit(cache=True)
def run_closed_loop(sp, cp, cs, ref, sigx, sigy, dtab, noise, obs_P, obs_q, obs_Phi, obs_gnu, obs_gy, obs_tau, rec,
                    m):  # fmt: skip
    """Simulate one run. Fills the metric accumulators ``m`` (float64[M_SIZE]).

    Parameters
    ----------
    sp : float64[SP_SIZE]  simulation parameters
    cp : float64[CP_SIZE]  controller parameters
    cs : float64[1 + 2n]   initial controller state (v0, observer states), updated
    ref : float64[N, 6]    reference ``[x_d, y_d, x_d', y_d', x_d'', y_d'']`` per sample
    sigx, sigy : packed disturbance signals (see :mod:`wmr_adrc.robot.signals`)
    dtab : float64[nx + ny, >= N, >= dt_width(n_sub)]  their disturbance table
    noise : float64[N or 0, 3]  measurement noise [m, m, rad] per sample (none if 0 rows)
    obs_* : observer recursion (see :func:`controller_step`)
    rec : float64[N or 0, REC_SIZE]  time series, written when it has N rows
    """
    n = obs_P.shape[1]
    N = int(sp[SP_NSAMPLES])
    # branch-free on arrays in the loop: it reads row k * ni of nz (a zero row when noise-free)
    nz = noise if noise.shape[0] >= N else np.zeros((1, 3))
    # ring buffer of measured poses, long enough for delay + hold
    n_hist = int(sp[SP_DELAY]) + max(1, int(sp[SP_MDIV]))
    # out starts at zero: the actuator stage's previous w is 0 (the robot starts with w = 0)
    closed_loop(sp, cp, cs, ref, sigx, sigy, dtab, nz, obs_P, obs_q, obs_Phi, obs_gnu, obs_gy, obs_tau, rec, m,
                np.empty(n), np.empty(n), np.zeros(OUT_SIZE), np.zeros((n_hist, 3)))  # fmt: skip


# The loop of run_closed_loop, compiled without the runtime's reference counting
# (_nrt=False: it allocates nothing, run_closed_loop passes the scratch arrays zh, work,
# out, hist and the noise rows nz). With it, the inlined controller_step increments and decrements the reference
# counts of its array arguments at every sample (atomic operations, ~150 ns a sample:
# more than half the step). error_model="numpy" drops the ZeroDivisionError branches
# (no divisor in the loop can be 0: v_min > 0). Neither changes a single number.
@njit(cache=True, _nrt=False, error_model="numpy")
def closed_loop(sp, cp, cs, ref, sigx, sigy, dtab, nz, obs_P, obs_q, obs_Phi, obs_gnu, obs_gy, obs_tau, rec, m, zh,
                work, out, hist):  # fmt: skip
    """The loop of :func:`run_closed_loop`.

    ``nz``: the noise rows (N, 3), or one zero row when noise-free; scratch ``zh, work``
    float64[n], ``out`` float64[OUT_SIZE] (zeros), ``hist`` float64[delay + mdiv, 3] (zeros).
    """
    dt = sp[SP_DT]
    n_sub = int(sp[SP_NSUB])
    N = int(sp[SP_NSAMPLES])
    r = sp[SP_R]
    b = sp[SP_B]
    mu_t = sp[SP_MU_T]
    mu_s = sp[SP_MU_S]
    mu_w = sp[SP_MU_W]
    after = int(sp[SP_AFTER])
    T = cp[CP_T]
    record = rec.shape[0] >= N
    ny0 = int(sigx[2])  # first table row of the y sinusoids
    x = sp[SP_X0]
    y = sp[SP_Y0]
    th = sp[SP_TH0]
    v = sp[SP_V0]
    delay = int(sp[SP_DELAY])
    mdiv = max(1, int(sp[SP_MDIV]))
    n_hist = delay + mdiv
    ni = 1 if nz.shape[0] >= N else 0
    wslot = 0  # ring slot written at this sample (k mod n_hist)
    rslot = 0  # ring slot of the measurement in use
    phase = 0  # samples since that measurement was taken, mod mdiv
    for i in range(M_SIZE):
        m[i] = 0.0
    v_prev = 0.0
    w_prev = 0.0
    for k in range(N):
        t = k * T
        # ---- measurement: the pose taken at sample j = a multiple of mdiv, used delay samples later
        hist[wslot, 0] = x + nz[k * ni, 0]
        hist[wslot, 1] = y + nz[k * ni, 1]
        hist[wslot, 2] = th + nz[k * ni, 2]
        if k >= delay:
            if phase == 0:  # a new measurement, taken at sample k - delay, arrives
                rslot = wslot - delay
                if rslot < 0:
                    rslot += n_hist
            phase += 1
            if phase == mdiv:
                phase = 0
        wslot += 1
        if wslot == n_hist:
            wslot = 0
        mx = hist[rslot, 0]
        my = hist[rslot, 1]
        mth = hist[rslot, 2]
        # ---- controller sample (a perfect sensor measures the true heading: reuse its cos, sin)
        cth = np.cos(th)
        sth = np.sin(th)
        if mth == th:
            c_m = cth
            s_m = sth
        else:
            c_m = np.cos(mth)
            s_m = np.sin(mth)
        controller_step_cs(cp, cs, mx, my, c_m, s_m, ref[k], obs_P, obs_q, obs_Phi, obs_gnu, obs_gy, obs_tau, zh, work,
                           out)  # fmt: skip
        u1 = out[OUT_U1]
        u2 = out[OUT_U2]
        if not (np.isfinite(u1) and np.isfinite(u2)):
            m[M_STATUS] = 1.0
            m[M_TFAIL] = t
            return
        ex = ref[k, 0] - x
        ey = ref[k, 1] - y
        e2 = ex * ex + ey * ey
        e = np.sqrt(e2)
        wr = (v + b * u2) / r  # inverse of (2)-(3)
        wl = (v - b * u2) / r
        # true lumped disturbance (33): actual flat acceleration minus applied nu
        dxr = table_rate(sigx, dtab, 0, k)  # signal_rate(sigx, t)
        dyr = table_rate(sigy, dtab, ny0, k)
        xdd, ydd = flat_acceleration_cs(cth, sth, v, u1, u2, mu_t, mu_s, mu_w, dxr, dyr)
        tau_x = xdd - out[OUT_NU1]
        tau_y = ydd - out[OUT_NU2]
        # ---- metrics (rectangle rule over the held samples)
        m[M_SSE] += e2
        m[M_IAE] += e * T
        m[M_ISE] += e2 * T
        m[M_ITAE] += t * e * T
        m[M_EFFORT] += (u1 * u1 + u2 * u2) * T
        if k > 0:
            m[M_TV_V] += abs(v - v_prev)
            m[M_TV_W] += abs(u2 - w_prev)
        v_prev = v
        w_prev = u2
        pw = max(abs(wr), abs(wl))
        if pw > m[M_PEAK_WHEEL]:
            m[M_PEAK_WHEEL] = pw
        if k >= after:
            m[M_SSE_AFTER] += e2
            m[M_NAFTER] += 1.0
            if e > m[M_MAX_AFTER]:
                m[M_MAX_AFTER] = e
            m[M_TAU_SSE_X] += (out[OUT_ZX + 2] - tau_x) ** 2
            m[M_TAU_SSE_Y] += (out[OUT_ZY + 2] - tau_y) ** 2
        m[M_SAT] += out[OUT_SAT]
        m[M_FINAL] = e
        m[M_NDONE] = k + 1
        if record:
            rec[k, 0] = t
            rec[k, 1] = x
            rec[k, 2] = y
            rec[k, 3] = th
            rec[k, 4] = v
            rec[k, 5] = u2
            rec[k, 6] = wr
            rec[k, 7] = wl
            rec[k, 8] = ref[k, 0]
            rec[k, 9] = ref[k, 1]
            rec[k, 10] = ex
            rec[k, 11] = ey
            rec[k, 12] = e
            rec[k, 13] = u1
            rec[k, 14] = u2
            rec[k, 15] = out[OUT_NU1]
            rec[k, 16] = out[OUT_NU2]
            for i in range(6):
                rec[k, 17 + i] = out[OUT_ZX + i]
            rec[k, 23] = tau_x
            rec[k, 24] = tau_y
            rec[k, 25] = mx
            rec[k, 26] = my
            rec[k, 27] = mth
            rec[k, 28] = out[OUT_SAT]
        if k == N - 1:
            break
        # ---- plant over the sample, inputs held
        d0x = table_value(sigx, dtab, 0, k, DT_SIN0, t)  # signal_value(sigx, t)
        d0y = table_value(sigy, dtab, ny0, k, DT_SIN0, t)
        for j in range(n_sub):
            if j > 0:
                cth = np.cos(th)
                sth = np.sin(th)
            tj = t + j * dt
            cm = DT_STAGE + 2 * j
            dmx = table_value(sigx, dtab, 0, k, cm, tj + 0.5 * dt)  # signal_value(sigx, tj + dt/2)
            dmy = table_value(sigy, dtab, ny0, k, cm, tj + 0.5 * dt)
            d1x = table_value(sigx, dtab, 0, k, cm + 1, tj + dt)
            d1y = table_value(sigy, dtab, ny0, k, cm + 1, tj + dt)
            x, y, th, v = rk4_step_dist(x, y, th, v, cth, sth, dt, u1, u2, mu_t, mu_s, mu_w, d0x, d0y, dmx, dmy,
                                        d1x, d1y)  # fmt: skip
            d0x = d1x
            d0y = d1y
        # any NaN fails these comparisons too
        if not (abs(x) < DIVERGENCE_LIMIT and abs(y) < DIVERGENCE_LIMIT and abs(th) < DIVERGENCE_LIMIT
                and abs(v) < DIVERGENCE_LIMIT):  # fmt: skip
            m[M_STATUS] = 1.0
            m[M_TFAIL] = (k + 1) * T
            return
