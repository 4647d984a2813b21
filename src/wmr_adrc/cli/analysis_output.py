"""The ``--analysis`` part of ``wmr-adrc run``: observer comparison, frequency responses, figures.

Writes ``analysis.json`` (per observer: |tau_hat/tau| and phase at the wind frequencies,
predicted and simulated rmse_after / tau_rmse_after, noise gain), ``frequency.csv`` (the
scenario observer's channel responses), and unless figures are off ``frequency.png``
(Bode-style, every candidate observer) and ``estimates.png`` (tau_x and its estimate for
each observer in time).
"""

from __future__ import annotations

from pathlib import Path
from typing import TYPE_CHECKING

if TYPE_CHECKING:
    from wmr_adrc.settings import Scenario


def write_analysis(
    scenario: Scenario, out: Path, *, figures: bool = True, noise_xy: float = 0.0
) -> tuple[list[str], str]:
    """Compute, write and plot the analysis of ``scenario`` into ``out``. Returns (file names, table text)."""
    from wmr_adrc.analysis.frequency.caveats import model_caveats
    from wmr_adrc.analysis.frequency.loop import loop_from_scenario
    from wmr_adrc.analysis.frequency.response import channel_response, default_omega
    from wmr_adrc.analysis.report import compare_observers, comparison_table, observer_responses, wind_frequencies
    from wmr_adrc.cli.run import write_json
    from wmr_adrc.cli.tune import write_csv

    rows = compare_observers(scenario, noise_xy, record=figures)
    w_o = scenario.gains.observer_bandwidth
    write_json(
        out / "analysis.json",
        {
            "observer_bandwidth": w_o,
            "controller_bandwidth": scenario.gains.controller_bandwidth,
            "sample_time": scenario.sample_time,
            "noise_xy": noise_xy,
            "wind_frequencies": wind_frequencies(scenario),
            "observers": [r.as_dict() for r in rows],
            "model_caveats": model_caveats(scenario),
        },
    )
    own = channel_response(loop_from_scenario(scenario), default_omega(scenario.period))
    write_csv(out / "frequency.csv", *own.rows())
    files = ["analysis.json", "frequency.csv"]
    if figures:
        from wmr_adrc.plotting.frequency import plot_channel_response, plot_estimates

        fig = plot_channel_response(
            observer_responses(scenario),
            marks=wind_frequencies(scenario),
            title=f"{scenario.name}: flat channel under FBADRC, w_o = {w_o:g} rad/s, T = {scenario.sample_time:g} s",
        )
        fig.savefig(out / "frequency.png", dpi=110)
        t1 = scenario.duration
        fig = plot_estimates(
            {r.label: r.result for r in rows if r.result is not None},
            window=(max(scenario.metrics.after, t1 - 4.0), t1),
        )
        fig.savefig(out / "estimates.png", dpi=110)
        files += ["frequency.png", "estimates.png"]
    caveats = model_caveats(scenario)
    return files, "\n".join([comparison_table(rows, w_o), *(f"note: {c}" for c in caveats)])
