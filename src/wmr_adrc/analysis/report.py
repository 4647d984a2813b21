"""What the observer can reject: a comparison of observers on one scenario, predicted and simulated.

For the scenario's FBADRC gains and sample time, each candidate observer at the same
bandwidth w_o — the paper's LESO, GPI of degree 1 and 2, a resonant ESO at the wind's
frequencies, and the scenario's own observer — gets:

- ``|tau_hat/tau|`` and its phase at each wind frequency (what the estimate does there),
- the predicted steady-state ``rmse_after`` and ``tau_rmse_after`` of the linear channel
  (no slip, :mod:`wmr_adrc.analysis.frequency`) and its noise gain ``||noise -> nu||_2``,
- the measured ``rmse_after`` and ``tau_rmse_after_x/y`` of a simulation of the scenario
  with that observer (the nonlinear plant, slip and all).

Used by ``wmr-adrc run --analysis``.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass, field

import numpy as np

from wmr_adrc.analysis.frequency.loop import loop_from_scenario
from wmr_adrc.analysis.frequency.prediction import metric_times, predict
from wmr_adrc.analysis.frequency.response import channel_response, default_omega
from wmr_adrc.settings import Scenario


@dataclass(frozen=True)
class ObserverRow:
    """One observer of the comparison (``measured`` is None when not simulated)."""

    label: str
    observer: dict
    order: int
    gain_at: tuple  # (frequency [rad/s], |tau_hat/tau|, phase [deg]) per wind frequency
    predicted: dict
    noise_gain: float
    measured: dict | None
    result: object = field(default=None, repr=False, compare=False)  # the SimulationResult, if recorded

    def as_dict(self) -> dict:
        return {
            "label": self.label,
            "observer": self.observer,
            "states": self.order,
            "tau_hat_over_tau": [{"frequency": w, "magnitude": m, "phase_deg": p} for w, m, p in self.gain_at],
            "predicted": self.predicted,
            "noise_gain": self.noise_gain,
            "measured": self.measured,
        }


def wind_frequencies(scenario: Scenario) -> list[float]:
    """Distinct nonzero frequencies [rad/s] of the wind on x and y."""
    ws = {abs(w) for s in (scenario.disturbance_x, scenario.disturbance_y) for _, w, _ in s.sinusoids if w != 0}
    return sorted(ws)


def candidate_observers(scenario: Scenario) -> dict:
    """label -> ``[observer]`` table: LESO, GPI 1 and 2, resonant at the wind, the scenario's own."""
    form = scenario.observer.form if scenario.observer.form != "euler" else "current"
    c = {
        "leso (paper)": {"kind": "leso", "form": form},
        "gpi degree 1": {"kind": "gpi", "degree": 1, "form": form},
        "gpi degree 2": {"kind": "gpi", "degree": 2, "form": form},
    }
    ws = [w for w in wind_frequencies(scenario) if w * scenario.period < math.pi]
    if ws:
        c["resonant " + ",".join(f"{w:g}" for w in ws)] = {"kind": "resonant", "frequency": ws, "form": form}
    own = {"kind": scenario.observer.kind, "form": scenario.observer.form}
    if scenario.observer.kind != "leso":
        own["degree"] = scenario.observer.degree
    if scenario.observer.frequency:
        own["frequency"] = list(scenario.observer.frequency)
    if not any(_same(own, v) for v in c.values()):
        c["scenario's"] = own
    return c


def _same(a: dict, b: dict) -> bool:
    def norm(d):
        return (
            d.get("kind", "leso"),
            d.get("form", "current"),
            d.get("degree", 1 if d.get("kind") == "gpi" else 0),
            tuple(d.get("frequency", ())),
        )

    return norm(a) == norm(b)


def _with_observer(scenario, obs: dict):
    d = scenario.to_dict()
    d["observer"] = obs
    d["controllers"] = ["fbadrc"]
    from wmr_adrc.scenario import scenario_from_dict

    return scenario_from_dict(d, scenario.base_dir)


def compare_observers(
    scenario: Scenario, noise_xy: float = 0.0, *, simulate: bool = True, record: bool = False
) -> list[ObserverRow]:
    """Predicted and (optionally) simulated figures of each candidate observer at the scenario's w_o.

    ``record`` keeps each run's time series (``row.result``) for the estimate figure.
    """
    from wmr_adrc.simulation import simulate as run

    ws = wind_frequencies(scenario)
    rows = []
    for label, obs in candidate_observers(scenario).items():
        s = _with_observer(scenario, obs)
        loop = loop_from_scenario(s)
        pr = predict(loop, s.disturbance_x, s.disturbance_y, noise_xy, metric_times(s))
        gains = []
        if ws:
            h = channel_response(loop, ws).curves["tau_hat/tau"]
            gains = [(w, float(abs(x)), float(np.degrees(np.angle(x)))) for w, x in zip(ws, h)]
        measured = res = None
        if simulate:
            res = run(s, "fbadrc", record=record)
            m = res.metrics
            measured = {
                k: m.get(k) for k in ("status", "rmse_after", "max_error_after", "tau_rmse_after_x", "tau_rmse_after_y")
            }
        rows.append(
            ObserverRow(
                label,
                obs,
                loop.observer.order,
                tuple(gains),
                {
                    "rmse_after": pr.rmse,
                    "max_error_after": pr.max_error,
                    "tau_rmse_after_x": pr.tau_rmse_x,
                    "tau_rmse_after_y": pr.tau_rmse_y,
                },
                pr.noise_gain,
                measured,
                res if record else None,
            )
        )
    return rows


def observer_responses(scenario: Scenario) -> dict:
    """label -> ChannelResponse of each candidate observer over the default frequency grid."""
    om = default_omega(scenario.period, lo=0.05, n=300)
    om = om[om <= max(200.0, 20 * max(wind_frequencies(scenario) or [1.0]))]
    return {
        label: channel_response(loop_from_scenario(_with_observer(scenario, obs)), om)
        for label, obs in candidate_observers(scenario).items()
    }


def comparison_table(rows: Sequence[ObserverRow], w_o: float) -> str:
    """Plain-text table of :func:`compare_observers`."""

    def f(v, spec=".4g"):
        return "-" if v is None else format(v, spec)

    ws = [w for w, _, _ in rows[0].gain_at] if rows else []
    freq_head = "".join(f" {'|th/t|@' + format(w, 'g'):>10} {'phase':>7}" for w in ws)
    head = (
        f"{'observer (w_o = ' + format(w_o, 'g') + ')':<22} {'n':>2}{freq_head} {'pred rmse':>10} {'sim rmse':>10}"
        f" {'pred tau_x':>10} {'sim tau_x':>9} {'pred tau_y':>10} {'sim tau_y':>9} {'noise gain':>10}"
    )
    lines = [head, "-" * len(head)]
    for r in rows:
        fr = "".join(f" {m:>10.3f} {p:>7.1f}" for _, m, p in r.gain_at)
        m = r.measured or {}
        lines.append(
            f"{r.label:<22} {r.order:>2}{fr} {f(r.predicted['rmse_after']):>10} {f(m.get('rmse_after')):>10}"
            f" {f(r.predicted['tau_rmse_after_x']):>10} {f(m.get('tau_rmse_after_x')):>9}"
            f" {f(r.predicted['tau_rmse_after_y']):>10} {f(m.get('tau_rmse_after_y')):>9} {r.noise_gain:>10.4g}"
        )
    return "\n".join(lines)


__all__ = [
    "ObserverRow",
    "candidate_observers",
    "compare_observers",
    "comparison_table",
    "observer_responses",
    "wind_frequencies",
]
