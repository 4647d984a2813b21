"""Steady-state prediction of FBADRC's errors for a wind and noise, and the sinusoid fit that measures them."""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass
from typing import Any

import numpy as np
from numpy.typing import ArrayLike

from wmr_adrc.analysis.frequency.loop import ChannelLoop, loop_from_scenario
from wmr_adrc.analysis.frequency.response import channel_response
from wmr_adrc.errors import ConfigError
from wmr_adrc.robot.signals import Signal
from wmr_adrc.settings import Scenario
from wmr_adrc.simulation.setup import metrics_start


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

    def waveform(self, t: ArrayLike) -> np.ndarray:
        """Predicted steady-state position error e(t) [m] at times t [s]."""
        return _wave(t, self.dc, self.frequencies, self.phasors)

    def tau_waveform(self, t: ArrayLike) -> np.ndarray:
        """Predicted steady-state estimate error tau_hat - tau [m/s^2] at times t [s]."""
        return _wave(t, self.tau_dc, self.frequencies, self.tau_phasors)


def _wave(t, dc, freqs, phasors):
    t = np.asarray(t, dtype=float)
    e = np.full(t.shape, float(dc))
    for w, p in zip(freqs, phasors):
        e = e + np.imag(p * np.exp(1j * w * t))
    return e


def predict_axis(loop: ChannelLoop, signal: Signal) -> AxisPrediction:
    """Steady-state error of one channel for a wind signal Delta(t) entering p' (24).

    ``signal`` is a :class:`~wmr_adrc.robot.signals.Signal` (offset + slope t + sinusoids).
    Exact for the linear channel: offset -> no steady-state effect, slope c -> constant
    tau = c, ``A sin(w t + phi)`` -> tau = ``A w cos(w t + phi)`` (``Delta' `` enters as
    tau, see the module docstring).
    """
    # phasor of tau per frequency, e = Im(P e^{jwt}): A sin(wt + phi) has P = A e^{j phi};
    # its derivative A w cos(wt + phi) = Im(j w A e^{j phi} e^{jwt})
    groups: dict[float, complex] = {}
    for a, w, phase in signal.sinusoids:
        if w == 0.0:
            continue  # a constant, no tau
        sgn = 1.0 if w > 0 else -1.0  # sin(-w t + ph) = -sin(w t - ph)
        wa = abs(w)
        groups[wa] = groups.get(wa, 0j) + 1j * wa * sgn * a * np.exp(1j * sgn * phase)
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
    loop: ChannelLoop,
    disturbance_x: Signal,
    disturbance_y: Signal,
    noise_xy: float = 0.0,
    times: ArrayLike | None = None,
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


def metric_times(scenario: Scenario) -> np.ndarray:
    """The controller sample instants the ``*_after`` metrics average over [s]."""
    return np.arange(metrics_start(scenario), scenario.n_samples) * scenario.period


def predict_scenario(
    scenario: Scenario, noise_xy: float = 0.0, *, window: bool = True, **loop_kwargs: Any
) -> SteadyStatePrediction:
    """:func:`predict` for a scenario's FBADRC loop and wind (slip is not modelled).

    ``window``: average over the scenario's metric window (:func:`metric_times`), so that
    ``rmse`` predicts ``rmse_after`` as the simulator measures it.
    """
    loop = loop_from_scenario(scenario, **loop_kwargs)
    return predict(
        loop, scenario.disturbance_x, scenario.disturbance_y, noise_xy, metric_times(scenario) if window else None
    )


def fit_sinusoids(t: ArrayLike, e: ArrayLike, frequencies: Sequence[float]) -> tuple[float, np.ndarray]:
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
