"""Scenario helpers of the frequency analysis: where a scenario leaves the linear channel model."""

from __future__ import annotations

import math

import numpy as np

from wmr_adrc.observers.extended import observer_for
from wmr_adrc.settings import Scenario


def min_speed_along_reference(scenario: Scenario, t0: float | None = None) -> float:
    """Smallest |v| [m/s] the robot needs on the reference over [t0, duration] (t0: ``metrics.after``).

    With perfect tracking the flat velocity is the reference's, so ``v S (cos, sin) =
    p_d' - Delta`` (24)-(25), ``S`` the slip's scaled rotation: ``|v| = |p_d' - Delta| / |S|``.
    Where this comes near ``gains.v_min`` the inverse of B_r (15) is regularised and the
    channels are no longer the linear model of this module.
    """
    t0 = scenario.metrics.after if t0 is None else t0
    t = np.arange(t0, scenario.duration + 1e-12, scenario.period)
    d = scenario.reference.derivatives(t, 1)  # (2, 2, N)
    vx = d[1, 0] - np.asarray(scenario.disturbance_x(t))
    vy = d[1, 1] - np.asarray(scenario.disturbance_y(t))
    sl = scenario.slip
    return float(np.min(np.hypot(vx, vy)) / math.hypot(1.0 + sl.mu_t, sl.mu_s))


def model_caveats(
    scenario: Scenario, controller_bandwidth: float | None = None, observer_bandwidth: float | None = None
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
    n = observer_for(scenario.observer, wo, scenario.period).order
    settle = (n + 6) / wo + 6 / g  # rough: n-fold observer poles at -w_o, then the double pole at -gamma_c
    if scenario.metrics.after < settle:
        out.append(
            f"metrics.after = {scenario.metrics.after:g} s is short against the settling time ~{settle:.2g} s "
            f"((n + 6)/w_o + 6/gamma_c, n = {n}): start-up transients count in rmse_after"
        )
    return out
