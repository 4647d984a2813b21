"""Figures of the frequency analysis and the tuner (matplotlib, Agg). Plotting never computes a loop.

- :func:`plot_channel_response`: magnitude and phase against frequency of the channel
  transfers (estimate, position error per wind, command per noise) for one or more
  observers, with the disturbance frequencies marked.
- :func:`plot_tradeoff`: predicted error and noise gain against w_o (the tuner's curve),
  with the target, the recommendation and the measured error.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from typing import TYPE_CHECKING, Any

import matplotlib
import numpy as np

from wmr_adrc.plotting.canvas import subplots

if TYPE_CHECKING:
    from matplotlib.figure import Figure

#: curve name -> axis label
CURVE_LABELS = {
    "tau_hat/tau": "tau_hat / tau",
    "estimate_error/tau": "(tau_hat - tau) / tau",
    "error/tau": "position error / tau  [m per m/s^2]",
    "error/wind": "position error / wind  [m per m/s]",
    "nu/tau": "nu / tau",
    "nu/noise": "nu / noise  [1/s^2]",
    "error/noise": "position error / noise",
}


def plot_channel_response(
    responses: dict,
    curves: Sequence[str] = ("tau_hat/tau", "error/wind", "nu/noise"),
    marks: Sequence[float] = (),
    title: str = "Flat channel under FBADRC (sampled)",
) -> Figure:
    """Bode-style figure: one column per curve, magnitude above phase.

    Parameters
    ----------
    responses : dict of label -> :class:`~wmr_adrc.analysis.frequency.ChannelResponse`
    curves : sequence of str
        Names from :data:`CURVE_LABELS`.
    marks : sequence of float
        Frequencies [rad/s] to mark (the disturbance's).
    """
    fig, axs = subplots(2, len(curves), (5.2 * len(curves), 6.5), sharex=True, squeeze=False)
    for j, name in enumerate(curves):
        am, ap = axs[0, j], axs[1, j]
        for label, r in responses.items():
            mag = r.magnitude(name)
            am.loglog(r.omega, np.maximum(mag, 1e-12), lw=1.3, label=label)
            ap.semilogx(r.omega, r.phase_deg(name), lw=1.1, label=label)
        for w in marks:
            for a in (am, ap):
                a.axvline(w, color="0.5", ls=":", lw=1)
        if name == "tau_hat/tau":
            am.axhline(1.0, color="k", lw=0.6)
        am.set_title(CURVE_LABELS.get(name, name), fontsize=10)
        am.set_ylabel("magnitude")
        ap.set_ylabel("phase [deg]")
        ap.set_xlabel("frequency [rad/s]")
        for a in (am, ap):
            a.grid(alpha=0.3, which="both")
    axs[0, 0].legend(fontsize=8, loc="best")
    fig.suptitle(title)
    return fig


def plot_tradeoff(result: Any, *, title: str | None = None) -> Figure:
    """The tuner's trade-off: predicted rmse and noise gain against w_o, per gamma_c.

    ``result`` is a :class:`~wmr_adrc.analysis.tuning.TuningResult`.
    """
    fig, (a1, a2) = subplots(2, 1, (8.5, 7.5), sharex=True)
    rec = result.recommendation
    gammas = sorted({p.controller_bandwidth for p in result.points})
    cmap = matplotlib.colormaps["viridis"]
    for i, g in enumerate(gammas):
        pts = [p for p in result.curve(g) if p.stable and math.isfinite(p.predicted_rmse)]
        if not pts:
            continue
        w = [p.observer_bandwidth for p in pts]
        strong = rec is not None and g == rec.controller_bandwidth
        kw = dict(color=cmap(i / max(1, len(gammas) - 1)), lw=2.0 if strong else 1.0, alpha=1.0 if strong else 0.6)
        a1.loglog(w, [p.predicted_rmse for p in pts], label=f"gamma_c = {g:g} rad/s", **kw)
        a2.loglog(w, [p.noise_gain for p in pts], **kw)
        unstable = [p.observer_bandwidth for p in result.curve(g) if not p.stable]
        if unstable:
            a1.axvspan(min(unstable), max(unstable), color="r", alpha=0.08)
    a1.axhline(result.target, color="k", ls="--", lw=1, label=f"target {result.target:g} m")
    if result.margin < 1:
        a1.axhline(result.margin * result.target, color="k", ls=":", lw=1, label="design target")
    if rec is not None:
        a1.plot(rec.observer_bandwidth, rec.predicted_rmse, "o", color="tab:red", ms=8, label="recommended (predicted)")
        a2.plot(rec.observer_bandwidth, rec.noise_gain, "o", color="tab:red", ms=8)
        m = result.measured
        if m and m.get("rmse_after") is not None:
            a1.plot(
                rec.observer_bandwidth,
                m["rmse_after"],
                "x",
                color="tab:red",
                ms=10,
                mew=2,
                label="recommended (simulated)",
            )
    a1.set_ylabel("predicted rmse_after [m]")
    a2.set_ylabel("noise gain ||noise -> nu||_2 [1/s^2]")
    a2.set_xlabel("observer bandwidth w_o [rad/s]")
    if result.noise_xy > 0:
        sec = a2.secondary_yaxis("right", functions=(lambda g: g * result.noise_xy, lambda c: c / result.noise_xy))
        sec.set_ylabel(f"command noise std [m/s^2] at {result.noise_xy:g} m")
    for a in (a1, a2):
        a.grid(alpha=0.3, which="both")
    a1.legend(fontsize=8, loc="best")
    fig.suptitle(title or "FBADRC tuning: error against noise amplification")
    return fig


def plot_estimates(results: dict, axis: str = "x", window: tuple[float, float] | None = None) -> Figure:
    """Estimate against truth in time: tau_<axis> and tau_hat_<axis> of one run per observer.

    ``results`` maps an observer label to a recorded FBADRC
    :class:`~wmr_adrc.simulation.SimulationResult`.
    """
    fig, axs = subplots(len(results), 1, (9, 2.3 * len(results) + 0.6), sharex=True, squeeze=False)
    for a, (label, r) in zip(axs[:, 0], results.items()):
        s = r.series
        t = s["t"]
        sel = np.ones(t.shape, bool) if window is None else (t >= window[0]) & (t <= window[1])
        a.plot(t[sel], s[f"tau_{axis}"][sel], "k", lw=1.0, label=f"true tau_{axis} (33)")
        a.plot(t[sel], s[f"tau_hat_{axis}"][sel], color="tab:green", lw=1.2, label="estimate")
        a.set_ylabel("[m/s^2]")
        a.set_title(label, fontsize=9, loc="left")
        a.grid(alpha=0.3)
    axs[0, 0].legend(fontsize=8, loc="upper right")
    axs[-1, 0].set_xlabel("t [s]")
    fig.suptitle(f"Lumped disturbance tau_{axis} and its estimate, FBADRC, same w_o")
    return fig


__all__ = ["CURVE_LABELS", "plot_channel_response", "plot_estimates", "plot_tradeoff"]
