"""Frequency analysis of one flat channel under FBADRC, sampled exactly as it runs.

The model
---------
After the decoupling (16), each flat channel of the robot without slip is exactly

    p' = w + Delta(t),   w' = nu + a(t),   y_k = p(kT) + n_k

where p is the flat output (x or y), w the nominal velocity ``v cos(theta)`` (or
``v sin``), Delta the wind entering p' directly (24), a an acceleration disturbance and
n the measurement noise. The lumped disturbance of (33) is ``tau = a + Delta'``: a wind
Delta is the same as the acceleration disturbance ``a = Delta'`` (with ``w~ = w + Delta``
the loop is identical), so a constant wind offset contributes nothing in steady state,
a wind slope c is a constant tau = c, and a wind sinusoid ``A sin(w t)`` is a tau of
amplitude ``A w``. Slip (25) adds ``(S - I) nu`` and ``mu_w v^2`` terms to tau that
depend on the loop itself; this model does not contain them (see ``docs/analysis.md``).

The loop is the one the compiled laws run: nu held over each sample (ZOH), the
observer recursion of :mod:`wmr_adrc.observers` with its own ``(P, q, Phi, g_nu, g_y,
tau_out)`` (any kind, form and order), and the FBADRC law (45)-(46) with zero reference
(the channel is linear, so errors about any reference obey the same equations):

    zhat_k  = P z_k + q y_k
    nu_k    = -(lambda_1 zhat_1 + lambda_2 zhat_2 + tau_out . zhat)          (45)-(46)
    z_{k+1} = Phi z_k + g_nu nu_k + g_y y_k
    x_{k+1} = Ad x_k + Bd nu_k + d_k        (x = [p, w], exact ZOH of the double integrator)

The disturbance is continuous: a sinusoid ``e^{j w t}`` entering the plant along b adds
``d_k = Gamma(w) e^{j w k T}`` with ``Gamma(w) = int_0^T exp(A (T - s)) b e^{j w s} ds``
(exact, no hold approximation). The discrete closed loop is a ``control.StateSpace``
with ``dt = T`` whose inputs are the two plant-state increments and the noise; its
frequency response (python-control) times Gamma(w) gives the sampled steady state.

Transfer functions returned (complex, per frequency): ``tau_hat/tau``, ``estimate
error/tau`` ``= tau_hat/tau - 1``, ``error/tau`` (position error e = p_d - p),
``error/wind`` (Delta entering p'), ``nu/noise`` and ``error/noise``.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field

import control
import numpy as np
from scipy.linalg import solve_discrete_lyapunov

from wmr_adrc.controllers.laws import tracking_gains
from wmr_adrc.errors import ConfigError
from wmr_adrc.observers.eso import DiscreteObserver, chain_matrices, continuous_gains
from wmr_adrc.observers.extended import observer_for
from wmr_adrc.simulation.setup import metrics_start

#: inputs and outputs of :attr:`ChannelLoop.system`
CHANNEL_INPUTS = ("dp", "dw", "noise")
CHANNEL_OUTPUTS = ("error", "nu", "tau_hat", "pos_hat", "vel_hat")

ENTRY = {"velocity": np.array([1.0, 0.0]), "acceleration": np.array([0.0, 1.0])}


@dataclass(frozen=True)
class ChannelLoop:
    """The sampled closed loop of one flat channel under FBADRC.

    Attributes
    ----------
    system : control.StateSpace
        Discrete (``dt = T``), states ``[p, w, z (n)]``, inputs :data:`CHANNEL_INPUTS`
        (increments of p and w over a sample, measurement noise [m]), outputs
        :data:`CHANNEL_OUTPUTS` (position error [m], command nu [m/s^2], tau_hat
        [m/s^2], position and velocity estimates).
    observer : DiscreteObserver
    controller_bandwidth : float
        gamma_c [rad/s] of (22).
    damping : float
        xi of (22).
    """

    system: control.StateSpace = field(repr=False)
    observer: DiscreteObserver = field(repr=False)
    controller_bandwidth: float
    damping: float

    @property
    def sample_time(self) -> float:
        return self.observer.sample_time

    @property
    def spectral_radius(self) -> float:
        """max |eigenvalue| of the closed loop (< 1: stable)."""
        return float(np.max(np.abs(np.linalg.eigvals(self.system.A))))

    @property
    def stable(self) -> bool:
        return self.spectral_radius < 1.0

    def noise_gains(self) -> dict:
        """RMS of each output per unit RMS of white measurement noise (H2 norms, per sample).

        ``noise_gains()["nu"]`` [1/s^2] is the *noise gain* used throughout: the command's
        standard deviation is ``noise_gain * sigma`` for noise of standard deviation sigma [m].
        """
        if not self.stable:
            return {k: math.inf for k in CHANNEL_OUTPUTS}
        A, B, C, D = (np.asarray(M) for M in (self.system.A, self.system.B, self.system.C, self.system.D))
        # scale the states by powers of T (p, w T, z_i T^i) and solve through the bilinear
        # map: the eigenvalues sit close to 1 and the raw states span ~T^-n
        T = self.sample_time
        sc = np.array([1.0, T] + [T**i for i in range(self.observer.order)])
        A = sc[:, None] * A / sc[None, :]
        b = (sc * B[:, 2])[:, None]
        C = C / sc[None, :]
        W = solve_discrete_lyapunov(A, b @ b.T, method="bilinear")
        var = np.einsum("ij,jk,ik->i", C, W, C) + D[:, 2] ** 2
        return {k: float(np.sqrt(max(v, 0.0))) for k, v in zip(CHANNEL_OUTPUTS, var)}


def channel_loop(observer: DiscreteObserver, controller_bandwidth: float, damping: float = 1.0) -> ChannelLoop:
    """Build the sampled closed loop of one channel (see the module docstring).

    Parameters
    ----------
    observer : DiscreteObserver
        Any observer of :mod:`wmr_adrc.observers` (its recursion is used as is).
    controller_bandwidth : float
        gamma_c [rad/s]: lambda_1 = gamma_c^2, lambda_2 = 2 xi gamma_c (22).
    damping : float
        xi.
    """
    if not (np.isfinite(controller_bandwidth) and controller_bandwidth > 0):
        raise ConfigError(f"gains.controller_bandwidth: must be > 0, got {controller_bandwidth!r}")
    T = observer.sample_time
    n = observer.order
    lam1, lam2 = tracking_gains(controller_bandwidth, damping)  # (22)
    K = np.asarray(observer.tau_out, dtype=float).copy()
    K[0] += lam1
    K[1] += lam2  # nu = -K zhat                                    (45)-(46)
    Ad = np.array([[1.0, T], [0.0, 1.0]])
    Bd = np.array([0.5 * T * T, T])
    P, q, Phi, g_nu, g_y = observer.P, observer.q, observer.Phi, observer.g_nu, observer.g_y
    KP = K @ P
    Kq = float(K @ q)
    Cp = np.array([1.0, 0.0])
    A = np.zeros((2 + n, 2 + n))
    A[:2, :2] = Ad - Kq * np.outer(Bd, Cp)
    A[:2, 2:] = -np.outer(Bd, KP)
    A[2:, :2] = np.outer(g_y - Kq * g_nu, Cp)
    A[2:, 2:] = Phi - np.outer(g_nu, KP)
    B = np.zeros((2 + n, 3))
    B[0, 0] = 1.0
    B[1, 1] = 1.0
    B[:2, 2] = -Kq * Bd
    B[2:, 2] = g_y - Kq * g_nu
    C = np.zeros((5, 2 + n))
    D = np.zeros((5, 3))
    C[0, 0] = -1.0  # e = p_d - p with p_d = 0
    C[1, 0], C[1, 2:], D[1, 2] = -Kq, -KP, -Kq  # nu
    zc = np.column_stack([q, P])  # zhat = P z + q (p + n)
    C[2, 0], C[2, 2:], D[2, 2] = observer.tau_out @ q, observer.tau_out @ P, observer.tau_out @ q
    for row, i in ((3, 0), (4, 1)):
        C[row, 0], C[row, 2:], D[row, 2] = zc[i, 0], zc[i, 1:], q[i]
    sys = control.ss(A, B, C, D, dt=T, inputs=list(CHANNEL_INPUTS), outputs=list(CHANNEL_OUTPUTS))
    return ChannelLoop(sys, observer, float(controller_bandwidth), float(damping))


def loop_from_scenario(
    scenario, *, controller_bandwidth: float | None = None, observer_bandwidth: float | None = None, observer=None
) -> ChannelLoop:
    """The channel loop of a scenario's FBADRC (its gains, sample time and observer)."""
    g = scenario.gains
    if observer is None:
        wo = g.observer_bandwidth if observer_bandwidth is None else observer_bandwidth
        observer = observer_for(scenario.observer, wo, scenario.sample_time)
    gc = g.controller_bandwidth if controller_bandwidth is None else controller_bandwidth
    return channel_loop(observer, gc, g.damping)


def sample_entry(omega, T: float, entry: str = "acceleration") -> np.ndarray:
    """``Gamma(w) = int_0^T exp(A (T - s)) b e^{j w s} ds``, shape (2, len(omega)), complex.

    The exact increment of the plant state over one sample for the input ``e^{j w t}``.
    For the double integrator, with ``x = j w T``: ``int_0^T e^{j w s} ds = T sum x^k/(k+1)!``
    and ``int_0^T (T - s) e^{j w s} ds = T^2 sum x^k/(k+2)!`` (power series: the closed
    forms cancel most of their digits when w T is small). Valid for ``|w T| <= 10``.
    """
    if entry not in ENTRY:
        raise ConfigError(f"entry: must be one of {', '.join(ENTRY)}, got {entry!r}")
    om = np.atleast_1d(np.asarray(omega, dtype=float))
    if np.any(np.abs(om) * T > 10.0):
        raise ConfigError(f"omega: the sampled response is for |omega| * T <= 10, got max {np.max(np.abs(om)):g} rad/s")
    x = 1j * om * T
    k = np.arange(40)
    xk = x[None, :] ** k[:, None]
    fact = np.array([math.factorial(i) for i in range(42)], dtype=float)
    i1 = T * np.sum(xk / fact[k + 1, None], axis=0)  # int_0^T e^{jws} ds
    i2 = T * T * np.sum(xk / fact[k + 2, None], axis=0)  # int_0^T (T - s) e^{jws} ds
    if entry == "velocity":
        return np.vstack([i1, np.zeros_like(i1)])
    return np.vstack([i2, i1])


@dataclass(frozen=True)
class ChannelResponse:
    """Complex frequency responses of one channel loop.

    Attributes
    ----------
    omega : ndarray, shape (m,)   frequencies [rad/s]
    curves : dict of str -> ndarray, shape (m,), complex
        ``tau_hat/tau``, ``estimate_error/tau``, ``error/tau`` [m per m/s^2],
        ``error/wind`` [m per m/s], ``nu/tau``, ``nu/noise`` [1/s^2 per ... m],
        ``error/noise``.
    """

    omega: np.ndarray
    curves: dict

    def magnitude(self, name: str) -> np.ndarray:
        return np.abs(self.curves[name])

    def phase_deg(self, name: str) -> np.ndarray:
        """Unwrapped phase [deg]."""
        return np.degrees(np.unwrap(np.angle(self.curves[name])))

    def rows(self):
        """(header, rows) for CSV: omega, then |.| and phase [deg] of each curve."""
        names = list(self.curves)
        head = ["omega"] + [f"{c}{k}" for k in names for c in ("mag:", "phase_deg:")]
        cols = [self.omega] + [x for k in names for x in (self.magnitude(k), self.phase_deg(k))]
        return head, np.column_stack(cols).tolist()


def _fresp(sys, omega) -> np.ndarray:
    """``H(e^{j w T})`` (python-control's evaluation of the discrete system), shape (outputs, inputs, m).

    Evaluated point by point rather than through ``control.frequency_response``, which
    reads a two-element frequency list as limits of a grid and sorts the frequencies.
    """
    z = np.exp(1j * np.asarray(omega, dtype=float) * sys.dt)
    return np.asarray(sys(z, squeeze=False, warn_infinite=False)).reshape(sys.noutputs, sys.ninputs, z.size)


def channel_response(loop: ChannelLoop, omega) -> ChannelResponse:
    """Frequency responses of the sampled loop at ``omega`` [rad/s] (below pi / T)."""
    om = np.atleast_1d(np.asarray(omega, dtype=float))
    T = loop.sample_time
    H = _fresp(loop.system, om)
    Ga = sample_entry(om, T, "acceleration")
    Gv = sample_entry(om, T, "velocity")
    acc = np.einsum("oim,im->om", H[:, :2, :], Ga)  # per unit tau = e^{jwt}
    vel = np.einsum("oim,im->om", H[:, :2, :], Gv)  # per unit Delta = e^{jwt}
    o = {k: i for i, k in enumerate(CHANNEL_OUTPUTS)}
    curves = {
        "tau_hat/tau": acc[o["tau_hat"]],
        "estimate_error/tau": acc[o["tau_hat"]] - 1.0,
        "error/tau": acc[o["error"]],
        "error/wind": vel[o["error"]],
        "nu/tau": acc[o["nu"]],
        "nu/noise": H[o["nu"], 2, :],
        "error/noise": H[o["error"], 2, :],
    }
    return ChannelResponse(om, curves)


def default_omega(T: float, lo: float = 0.05, n: int = 400) -> np.ndarray:
    """Log-spaced frequencies from ``lo`` to 0.9 of the Nyquist frequency pi / T [rad/s]."""
    return np.logspace(math.log10(lo), math.log10(0.9 * math.pi / T), n)


# ------------------------------------------------------------------ continuous reference
def continuous_estimate_system(bandwidth: float, n: int = 3) -> control.StateSpace:
    """Continuous LESO (37)-(41) on the double integrator (33), input tau, output tau_hat.

    The observer knows nu, so tau_hat/tau does not depend on the controller; for n = 3
    it is ``w_o^3 / (s + w_o)^3``.
    """
    A, B, C = chain_matrices(n)
    L = continuous_gains(bandwidth, n)
    # states [p, w, z]: p' = w, w' = tau (nu = 0), z' = A z + L (p - z_1)
    M = np.zeros((2 + n, 2 + n))
    M[0, 1] = 1.0
    M[2:, 0] = L
    M[2:, 2:] = A - np.outer(L, C)
    Bc = np.zeros((2 + n, 1))
    Bc[1, 0] = 1.0
    Cc = np.zeros((1, 2 + n))
    Cc[0, 4] = 1.0
    return control.ss(M, Bc, Cc, np.zeros((1, 1)), inputs=["tau"], outputs=["tau_hat"])


# ------------------------------------------------------------------ steady-state prediction
@dataclass(frozen=True)
class AxisPrediction:
    """Predicted steady state of one channel for a disturbance signal.

    Attributes
    ----------
    dc : float                         constant position error [m]
    frequencies : tuple of float       distinct sinusoid frequencies [rad/s]
    phasors : tuple of complex         position error phasor per frequency [m] (e = Im(P e^{jwt}))
    amplitudes : tuple of float        ``|phasor|`` [m]
    error_rms : float                  RMS position error from the disturbance [m]
    tau_dc : float                     constant estimate error [m/s^2]
    tau_phasors : tuple of complex     estimate-error phasors [m/s^2]
    tau_error_rms : float              RMS of tau_hat - tau [m/s^2] (disturbance part)
    nu_rms : float                     RMS of nu about its mean [m/s^2] (disturbance part)
    """

    dc: float
    frequencies: tuple
    phasors: tuple
    amplitudes: tuple
    error_rms: float
    tau_dc: float
    tau_phasors: tuple
    tau_error_rms: float
    nu_rms: float

    def waveform(self, t) -> np.ndarray:
        """Predicted steady-state position error e(t) [m] at times t [s]."""
        return _wave(t, self.dc, self.frequencies, self.phasors)

    def tau_waveform(self, t) -> np.ndarray:
        """Predicted steady-state estimate error tau_hat - tau [m/s^2] at times t [s]."""
        return _wave(t, self.tau_dc, self.frequencies, self.tau_phasors)


def _wave(t, dc, freqs, phasors):
    t = np.asarray(t, dtype=float)
    e = np.full(t.shape, float(dc))
    for w, p in zip(freqs, phasors):
        e = e + np.imag(p * np.exp(1j * w * t))
    return e


def predict_axis(loop: ChannelLoop, signal) -> AxisPrediction:
    """Steady-state error of one channel for a wind signal Delta(t) entering p' (24).

    ``signal`` is a :class:`~wmr_adrc.robot.signals.Signal` (offset + slope t + sinusoids).
    Exact for the linear channel: offset -> no steady-state effect, slope c -> constant
    tau = c, ``A sin(w t + phi)`` -> tau = ``A w cos(w t + phi)`` (``Delta' `` enters as
    tau, see the module docstring).
    """
    # phasor of tau per frequency, e = Im(P e^{jwt}): A sin(wt + phi) has P = A e^{j phi};
    # its derivative A w cos(wt + phi) = Im(j w A e^{j phi} e^{jwt})
    groups: dict[float, complex] = {}
    for a, w, ph in signal.sinusoids:
        if w == 0.0:
            continue  # a constant, no tau
        sgn = 1.0 if w > 0 else -1.0  # sin(-w t + ph) = -sin(w t - ph)
        wa = abs(w)
        groups[wa] = groups.get(wa, 0j) + 1j * wa * sgn * a * np.exp(1j * sgn * ph)
    freqs = tuple(sorted(groups))
    dc_resp = channel_response(loop, [0.0])
    c = signal.slope
    dc = float(np.real(dc_resp.curves["error/tau"][0])) * c
    tau_dc = float(np.real(dc_resp.curves["estimate_error/tau"][0])) * c
    if freqs:
        r = channel_response(loop, freqs)
        ph = tuple(complex(r.curves["error/tau"][i] * groups[w]) for i, w in enumerate(freqs))
        tph = tuple(complex(r.curves["estimate_error/tau"][i] * groups[w]) for i, w in enumerate(freqs))
        nph = [complex(r.curves["nu/tau"][i] * groups[w]) for i, w in enumerate(freqs)]
    else:
        ph, tph, nph = (), (), []
    rms = math.sqrt(dc * dc + sum(abs(p) ** 2 / 2 for p in ph))
    trms = math.sqrt(tau_dc * tau_dc + sum(abs(p) ** 2 / 2 for p in tph))
    nrms = math.sqrt(sum(abs(p) ** 2 / 2 for p in nph))
    return AxisPrediction(dc, freqs, ph, tuple(abs(p) for p in ph), rms, tau_dc, tph, trms, nrms)


@dataclass(frozen=True)
class SteadyStatePrediction:
    """Predicted steady state of FBADRC on both channels (x, y) with measurement noise.

    Attributes
    ----------
    x, y : AxisPrediction        disturbance parts
    noise_xy : float             measurement noise standard deviation per axis [m]
    noise_gain : float           ||noise -> nu||_2 [1/s^2] (command std per m of noise)
    noise_error_gain : float     ||noise -> e||_2 per axis (position error std per m of noise)
    rmse : float                 predicted RMS of the 2-D position error [m] (disturbance + noise),
                                 over the metric window when one was given (``times``), else
                                 the long-run RMS
    rmse_disturbance : float     the disturbance part [m]
    max_error : float            predicted peak of the 2-D error without noise [m] (same window)
    tau_rmse_x, tau_rmse_y : float   predicted RMS of tau_hat - tau [m/s^2] (with noise, same window)
    rmse_steady : float          long-run RMS of the 2-D error [m] (all periods averaged)
    command_noise : float        std of nu from noise [m/s^2]
    """

    x: AxisPrediction
    y: AxisPrediction
    noise_xy: float
    noise_gain: float
    noise_error_gain: float
    rmse: float
    rmse_disturbance: float
    max_error: float
    tau_rmse_x: float
    tau_rmse_y: float
    command_noise: float
    rmse_steady: float

    def as_dict(self) -> dict:
        return {
            "rmse_after": self.rmse,
            "rmse_disturbance": self.rmse_disturbance,
            "max_error_after": self.max_error,
            "tau_rmse_after_x": self.tau_rmse_x,
            "tau_rmse_after_y": self.tau_rmse_y,
            "amplitude_x": list(self.x.amplitudes),
            "amplitude_y": list(self.y.amplitudes),
            "noise_gain": self.noise_gain,
            "command_noise": self.command_noise,
        }


def predict(
    loop: ChannelLoop, disturbance_x, disturbance_y, noise_xy: float = 0.0, times=None
) -> SteadyStatePrediction:
    """Predict FBADRC's steady-state errors for winds on x and y and white noise on y_k.

    ``times`` [s]: the sample instants a metric averages over (e.g. ``t >= metrics.after``);
    the windowed RMS is what ``rmse_after`` measures when the window holds few periods of
    a slow component. Without it, long-run RMS and a peak over several periods.
    """
    if not (np.isfinite(noise_xy) and noise_xy >= 0):
        raise ConfigError(f"sensor.noise_xy: must be >= 0, got {noise_xy!r}")
    px = predict_axis(loop, disturbance_x)
    py = predict_axis(loop, disturbance_y)
    ng = loop.noise_gains()
    noise_e2 = 2.0 * (noise_xy * ng["error"]) ** 2
    nt2 = (noise_xy * ng["tau_hat"]) ** 2
    steady = math.sqrt(px.error_rms**2 + py.error_rms**2)
    if times is not None and np.size(times):
        t = np.asarray(times, dtype=float)
        e2 = px.waveform(t) ** 2 + py.waveform(t) ** 2
        rd = math.sqrt(float(np.mean(e2)))
        peak = math.sqrt(float(np.max(e2)))
        tx = math.sqrt(float(np.mean(px.tau_waveform(t) ** 2)))
        ty = math.sqrt(float(np.mean(py.tau_waveform(t) ** 2)))
    else:
        rd = steady
        tx, ty = px.tau_error_rms, py.tau_error_rms
        ws = [w for w in px.frequencies + py.frequencies if w > 0]
        if ws:  # peak over several periods of the slowest sinusoid
            span = 8 * math.pi / min(ws)
            t = np.linspace(0.0, span, int(min(40000, max(2000, span * max(ws) * 20))))
            peak = float(np.max(np.hypot(px.waveform(t), py.waveform(t))))
        else:
            peak = math.hypot(px.dc, py.dc)
    return SteadyStatePrediction(
        x=px,
        y=py,
        noise_xy=float(noise_xy),
        noise_gain=ng["nu"],
        noise_error_gain=ng["error"],
        rmse=math.sqrt(rd * rd + noise_e2),
        rmse_disturbance=rd,
        max_error=peak,
        tau_rmse_x=math.sqrt(tx * tx + nt2),
        tau_rmse_y=math.sqrt(ty * ty + nt2),
        command_noise=noise_xy * ng["nu"],
        rmse_steady=math.sqrt(steady * steady + noise_e2),
    )


def metric_times(scenario) -> np.ndarray:
    """The controller sample instants the ``*_after`` metrics average over [s]."""
    return np.arange(metrics_start(scenario), scenario.n_samples) * scenario.sample_time


def predict_scenario(scenario, noise_xy: float = 0.0, *, window: bool = True, **loop_kwargs) -> SteadyStatePrediction:
    """:func:`predict` for a scenario's FBADRC loop and wind (slip is not modelled).

    ``window``: average over the scenario's metric window (:func:`metric_times`), so that
    ``rmse`` predicts ``rmse_after`` as the simulator measures it.
    """
    loop = loop_from_scenario(scenario, **loop_kwargs)
    return predict(
        loop, scenario.disturbance_x, scenario.disturbance_y, noise_xy, metric_times(scenario) if window else None
    )


def min_speed_along_reference(scenario, t0: float | None = None) -> float:
    """Smallest |v| [m/s] the robot needs on the reference over [t0, duration] (t0: ``metrics.after``).

    With perfect tracking the flat velocity is the reference's, so ``v S (cos, sin) =
    p_d' - Delta`` (24)-(25), ``S`` the slip's scaled rotation: ``|v| = |p_d' - Delta| / |S|``.
    Where this comes near ``gains.v_min`` the inverse of B_r (15) is regularised and the
    channels are no longer the linear model of this module.
    """
    t0 = scenario.metrics.after if t0 is None else t0
    t = np.arange(t0, scenario.duration + 1e-12, scenario.sample_time)
    d = scenario.reference.derivatives(t, 1)  # (2, 2, N)
    vx = d[1, 0] - np.asarray(scenario.disturbance_x(t))
    vy = d[1, 1] - np.asarray(scenario.disturbance_y(t))
    sl = scenario.slip
    return float(np.min(np.hypot(vx, vy)) / math.hypot(1.0 + sl.mu_t, sl.mu_s))


def model_caveats(
    scenario, controller_bandwidth: float | None = None, observer_bandwidth: float | None = None
) -> list[str]:
    """Where the scenario leaves the linear channel model, one sentence each (empty: none)."""
    out = []
    sl = scenario.slip
    if sl.mu_t or sl.mu_s or sl.mu_w:
        out.append(
            f"slip (25) is not in the linear model (mu = {sl.mu_t:g}, {sl.mu_s:g}, {sl.mu_w:g}): "
            "it adds (S - I) nu and mu_w v^2 terms to tau; the prediction is approximate"
        )
    vmin = min_speed_along_reference(scenario)
    if vmin < 2.0 * scenario.gains.v_min:
        out.append(
            f"the speed the reference needs against the wind drops to {vmin:.3g} m/s "
            f"(v_min = {scenario.gains.v_min:g}): B_r^-1 is regularised there"
        )
    g = scenario.gains.controller_bandwidth if controller_bandwidth is None else controller_bandwidth
    wo = scenario.gains.observer_bandwidth if observer_bandwidth is None else observer_bandwidth
    n = observer_for(scenario.observer, wo, scenario.sample_time).order
    settle = (n + 6) / wo + 6 / g  # rough: n-fold observer poles at -w_o, then the double pole at -gamma_c
    if scenario.metrics.after < settle:
        out.append(
            f"metrics.after = {scenario.metrics.after:g} s is short against the settling time ~{settle:.2g} s "
            f"((n + 6)/w_o + 6/gamma_c, n = {n}): start-up transients count in rmse_after"
        )
    return out


def fit_sinusoids(t, e, frequencies) -> tuple[float, np.ndarray]:
    """Least-squares ``e ~ c + sum Im(P_k e^{j w_k t})``: returns (c, phasors P_k).

    Used to measure the steady-state amplitude of a simulated error.
    """
    t = np.asarray(t, dtype=float)
    cols = [np.ones_like(t)]
    for w in frequencies:
        cols += [np.sin(w * t), np.cos(w * t)]
    coef, *_ = np.linalg.lstsq(np.column_stack(cols), np.asarray(e, dtype=float), rcond=None)
    # Im(P e^{jwt}) = Re(P) sin + Im(P) cos
    return float(coef[0]), np.array([coef[1 + 2 * i] + 1j * coef[2 + 2 * i] for i in range(len(frequencies))])


__all__ = [
    "CHANNEL_INPUTS",
    "CHANNEL_OUTPUTS",
    "AxisPrediction",
    "ChannelLoop",
    "ChannelResponse",
    "SteadyStatePrediction",
    "channel_loop",
    "channel_response",
    "continuous_estimate_system",
    "default_omega",
    "fit_sinusoids",
    "loop_from_scenario",
    "metric_times",
    "min_speed_along_reference",
    "model_caveats",
    "predict",
    "predict_axis",
    "predict_scenario",
    "sample_entry",
]
