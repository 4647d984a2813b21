"""The three tracking laws, compiled: FBTC (23), FSMC (59), FBADRC (47).

Each law computes the virtual inputs ``nu = (nu_1, nu_2)`` of the two flat channels and
then ``u = B_r^-1 nu`` (16) with the regularised inverse of
:func:`wmr_adrc.flatness.decouple`. :func:`controller_step` is the one implementation of
a controller sample, called by the simulator kernel, the batch engine and the
real-time controller objects alike.

Controller parameter vector ``cp`` (float64, indices below) and controller state
``cs`` = ``[v, z_x (n), z_y (n)]`` where v is the dynamic-extension state (13) and z the
observer states (FBADRC only; unused otherwise).
"""

from __future__ import annotations

import numpy as np

from wmr_adrc.flatness.transform import apply_decoupling_cs, decouple_cs
from wmr_adrc.jit import njit
from wmr_adrc.observers.eso import observer_estimate, observer_update

#: Controller kinds (the ``controllers`` list of a scenario).
CONTROLLER_KINDS = {"fbtc": 0, "fsmc": 1, "fbadrc": 2}

# indices into the controller parameter vector cp
CP_KIND = 0
CP_LAM1 = 1  # lambda_1 = gamma_c^2             (22)
CP_LAM2 = 2  # lambda_2 = 2 xi gamma_c          (22)
CP_BETA = 3  # FSMC surface slope beta          (57)-(58)
CP_K = 4  # FSMC switching gain k               (59)
CP_BOUNDARY = 5  # gamma_s of sigma/(|sigma|+gamma_s); 0 = sign()
CP_VMIN = 6  # floor on |v| in B_r^-1
CP_SING = 7  # singularity mode (0 floor, 1 damped)
CP_T = 8  # sample time [s]
# actuator stage (see actuator_stage); inf = unlimited
CP_MAX_WHEEL = 9  # |omega_r|, |omega_l| <= max_wheel_speed [rad/s]
CP_MAX_WACC = 10  # wheel-speed change per sample <= max_wheel_accel * T [rad/s^2]
CP_MAX_V = 11  # |v| <= max_v [m/s]
CP_MAX_W = 12  # |w| <= max_w [rad/s]
CP_R = 13  # wheel radius r [m]
CP_B = 14  # half track b [m]
CP_ESO_REQ = 15  # 1: feed the ESO B_r u_requested (no anti-windup; for comparison only)
CP_SIZE = 16

# layout of the per-sample output vector of controller_step
OUT_U1, OUT_U2, OUT_NU1, OUT_NU2, OUT_V, OUT_VNEXT = 0, 1, 2, 3, 4, 5
OUT_ZX = 6  # 3 values: position, velocity, tau estimates of x
OUT_ZY = 9  # 3 values for y
OUT_SAT = 12  # 1.0 when the actuator stage changed the requested (u1, u2), else 0.0
OUT_U1_REQ = 13  # (u1, u2) requested by the law, before the actuator stage
OUT_U2_REQ = 14
OUT_SIZE = 15

#: relative margin by which the actuator stage stays inside its limits, so that
#: rounding never puts a command a few ulp beyond a limit
LIMIT_MARGIN = 1.0 - 1.0e-12


@njit(cache=True, inline="always")
def fbtc_virtual(e, e_dot, acc_d, lam1, lam2):
    """(18)-(19)/(23): ``nu = alpha_d'' + lambda_2 e' + lambda_1 e``."""
    return acc_d + lam2 * e_dot + lam1 * e


@njit(cache=True, inline="always")
def fsmc_virtual(e, e_dot, acc_d, beta, k, boundary):
    """(59): ``nu = alpha_d'' + beta e' + k sign(sigma)``, sigma = e' + beta e (57)-(58).

    With ``boundary = gamma_s > 0`` the sign is replaced by ``sigma / (|sigma| + gamma_s)``.
    """
    sigma = e_dot + beta * e  # (57)/(58)
    if boundary > 0.0:
        sw = sigma / (abs(sigma) + boundary)
    else:
        sw = np.sign(sigma)
    return acc_d + beta * e_dot + k * sw


@njit(cache=True, inline="always")
def fbadrc_virtual(e_hat, e_dot_hat, acc_d, lam1, lam2, tau_hat):
    """(45)-(46): ``nu = alpha_d'' + lambda_2 (alpha_d' - z_2) + lambda_1 (alpha_d - z_1) - z_3``."""
    return acc_d + lam2 * e_dot_hat + lam1 * e_hat - tau_hat


@njit(cache=True, inline="always")
def _dot(a, ax, b):
    acc = 0.0
    for i in range(b.shape[0]):
        acc += a[ax, i] * b[i]
    return acc


@njit(cache=True, inline="always")
def actuator_stage(cp, v, w_prev, u1, u2):
    """The one actuator stage of every controller: limit the requested ``(u1, u2)``.

    Over a sample the robot gets ``w = u2`` (held) and a speed ramping from v to
    ``v_next = v + T u1`` (13), i.e. wheel speeds (2)-(3) ``omega_{r,l} = (v +- b w) / r``
    moving linearly. With ``W = max_wheel_speed``, ``A = max_wheel_accel``:

    1. rate: ``T |u1| + b |w - w_prev| <= r A T``, i.e. each wheel's speed changes by at
       most ``A T`` per sample (the ramp of v over the sample plus the step of w at its
       start; also ``|u1| / r <= A`` inside the sample). A request beyond it is scaled
       back towards the hold point ``(u1, w) = (0, w_prev)`` along its own direction,
       so neither input starves the other.
    2. magnitude of w at the sample's start: ``|w| <= max_w``, ``|v| + b |w| <= r W``.
    3. magnitude at its end: ``|v_next| <= max_v``, ``|v_next| + b |w| <= r W`` (both
       wheels within W at both ends, hence all through the sample).

    Steps 2-3 only move w towards w_prev and u1 towards 0 (the hold point satisfies
    them whenever the previous command came from this stage), so the rate bound still
    holds. Limits are ``inf`` when absent, and then every clamp returns its input
    unchanged, bit for bit. Returns ``(u1, u2, v_next)`` applied.
    """
    b = cp[CP_B]
    T = cp[CP_T]
    if min(min(cp[CP_MAX_WHEEL], cp[CP_MAX_WACC]), min(cp[CP_MAX_V], cp[CP_MAX_W])) == np.inf:
        return u1, u2, v + T * u1  # unlimited: skip the arithmetic (same result, bit for bit)
    rW = cp[CP_R] * cp[CP_MAX_WHEEL]
    rAT = cp[CP_R] * cp[CP_MAX_WACC] * T * LIMIT_MARGIN
    dw = u2 - w_prev
    need = T * abs(u1) + b * abs(dw)
    a = u1
    w = u2
    if need > rAT:  # 1. rate: scale (T u1, dw) back towards the hold point
        sc = rAT / need
        a = u1 * sc
        w = w_prev + dw * sc
    m_w = min(max((rW - abs(v)) / b * LIMIT_MARGIN, 0.0), cp[CP_MAX_W] * LIMIT_MARGIN)
    w = min(max(w, -m_w), m_w)  # 2.
    v_max = max(min(cp[CP_MAX_V], rW - b * abs(w)) * LIMIT_MARGIN, 0.0)
    a = min(max(a, (-v_max - v) / T), (v_max - v) / T)  # 3.
    v_next = min(max(v + T * a, -v_max), v_max)  # (13) v' = u1 over the sample (u1 held)
    return a, w, v_next


@njit(cache=True, inline="always")
def controller_step(cp, cs, mx, my, mth, ref, obs_P, obs_q, obs_Phi, obs_gnu, obs_gy, obs_tau, zh, work, out):
    """One controller sample: measurement -> (u1, u2), state update. Returns nothing.

    :func:`controller_step_cs` with the measured heading's cos and sin computed here.
    """
    controller_step_cs(cp, cs, mx, my, np.cos(mth), np.sin(mth), ref, obs_P, obs_q, obs_Phi, obs_gnu, obs_gy,
                       obs_tau, zh, work, out)  # fmt: skip


@njit(cache=True, inline="always")
def controller_step_cs(cp, cs, mx, my, c, s, ref, obs_P, obs_q, obs_Phi, obs_gnu, obs_gy, obs_tau, zh, work, out):
    """One controller sample from the measured position and ``c, s`` = cos, sin of the measured heading.

    Parameters
    ----------
    cp : float64[CP_SIZE]   controller parameters (see module constants)
    cs : float64[1 + 2n]    controller state ``[v, z_x, z_y]``, updated in place
    mx, my : float          measured position [m]
    c, s : float            cos and sin of the measured heading
    ref : float64[6]        ``[x_d, y_d, x_d', y_d', x_d'', y_d'']`` at this sample
    obs_* : observer recursion matrices stacked per axis, shapes (2, n, n) / (2, n)
    zh, work : float64[n]   scratch
    out : float64[OUT_SIZE] ``u1, u2, nu1, nu2`` (nu actually applied, B_r u), ``v`` used
                            over this sample, ``v`` at the next sample, and the ESO
                            estimates (position, velocity, tau) per axis (for FBTC and
                            FSMC the ESO runs as a monitor, outside the loop), the
                            saturation flag and the requested (u1, u2).
                            On entry ``out[OUT_U2]`` must hold the previous sample's
                            applied w (the actuator stage's rate limit starts from it):
                            before the first sample set it to w0, the turn rate already
                            applied (0 from rest; bumpless start).

    The command (u1, u2) passes the one :func:`actuator_stage`; the dynamic-extension
    integrator and the ESO see the limited command (anti-windup), unless
    ``cp[CP_ESO_REQ]`` asks to feed the ESO the requested one (comparison only).
    """
    kind = int(cp[CP_KIND])
    lam1 = cp[CP_LAM1]
    lam2 = cp[CP_LAM2]
    v = cs[0]
    n = obs_P.shape[1]
    # The ESO (37)-(38) runs for every controller: FBADRC feeds back its estimates, for
    # FBTC and FSMC it is a passive monitor of the lumped disturbance. Running it
    # unconditionally also keeps this compiled hot path free of array-handling branches.
    observer_estimate(obs_P, obs_q, 0, cs, 1, mx, zh)
    px, vx, tx = zh[0], zh[1], _dot(obs_tau, 0, zh)
    observer_estimate(obs_P, obs_q, 1, cs, 1 + n, my, zh)
    py, vy, ty = zh[0], zh[1], _dot(obs_tau, 1, zh)
    if kind == 2:
        # FBADRC (45)-(47): only the measured position enters the feedback, through the ESO
        nu1 = fbadrc_virtual(ref[0] - px, ref[2] - vx, ref[4], lam1, lam2, tx)  # (45)
        nu2 = fbadrc_virtual(ref[1] - py, ref[3] - vy, ref[5], lam1, lam2, ty)  # (46)
    else:
        # FBTC and FSMC have no observer in the loop: nominal-model velocities from the
        # controller's own v and the measured heading (NOTES.md): x' = v cos, y' = v sin
        ex = ref[0] - mx
        ey = ref[1] - my
        exd = ref[2] - v * c
        eyd = ref[3] - v * s
        if kind == 0:
            nu1 = fbtc_virtual(ex, exd, ref[4], lam1, lam2)  # (23)
            nu2 = fbtc_virtual(ey, eyd, ref[5], lam1, lam2)
        else:
            nu1 = fsmc_virtual(ex, exd, ref[4], cp[CP_BETA], cp[CP_K], cp[CP_BOUNDARY])  # (59)
            nu2 = fsmc_virtual(ey, eyd, ref[5], cp[CP_BETA], cp[CP_K], cp[CP_BOUNDARY])
    # (16)/(23)/(47)/(59): u = B_r^-1 nu, regularised near v = 0
    u1r, u2r = decouple_cs(c, s, v, nu1, nu2, cp[CP_VMIN], int(cp[CP_SING]))
    # the one actuator stage: wheel-speed, wheel-acceleration, v and w limits
    u1, u2, v_next = actuator_stage(cp, v, out[OUT_U2], u1r, u2r)
    # the flat accelerations the applied input really commands in the nominal model (14);
    # equal to nu wherever |v| >= v_min and no limit is active. The ESO is fed these,
    # not the request, so it does not wind up.
    a1, a2 = apply_decoupling_cs(c, s, v, u1, u2)
    if cp[CP_ESO_REQ] != 0.0:
        a1, a2 = apply_decoupling_cs(c, s, v, u1r, u2r)
    observer_update(obs_Phi, obs_gnu, obs_gy, 0, cs, 1, a1, mx, work)
    observer_update(obs_Phi, obs_gnu, obs_gy, 1, cs, 1 + n, a2, my, work)
    out[OUT_ZX] = px
    out[OUT_ZX + 1] = vx
    out[OUT_ZX + 2] = tx
    out[OUT_ZY] = py
    out[OUT_ZY + 1] = vy
    out[OUT_ZY + 2] = ty
    cs[0] = v_next  # (13) v' = u1, integrated over the sample (u1 held)
    out[OUT_U1] = u1
    out[OUT_U2] = u2
    out[OUT_NU1] = a1
    out[OUT_NU2] = a2
    out[OUT_V] = v
    out[OUT_VNEXT] = v_next
    out[OUT_SAT] = 1.0 if (u1 != u1r or u2 != u2r) else 0.0
    out[OUT_U1_REQ] = u1r
    out[OUT_U2_REQ] = u2r
