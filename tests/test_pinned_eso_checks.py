"""The ESO design's input checks and its disturbance read-out, pinned (issue 13: mutants of
the bandwidth and sample-time checks, of the observability check of Ackermann's formula
and of ``tau_out`` survived the observer tests, which reach them only with valid input)."""

from __future__ import annotations

import math

import numpy as np
import pytest

from wmr_adrc.errors import ConfigError
from wmr_adrc.observers.eso import (
    OBSERVER_FORMS,
    ackermann_gain,
    continuous_gains,
    design_eso,
    half_gain_poles,
)


@pytest.mark.parametrize("bad", [0.0, -2.0, math.nan])
def test_the_gain_formulas_refuse_a_bandwidth_that_is_not_positive(bad):
    with pytest.raises(ConfigError, match="gains.observer_bandwidth"):
        continuous_gains(bad)
    with pytest.raises(ConfigError, match="gains.observer_bandwidth"):
        half_gain_poles(bad)


def test_half_gain_poles_of_a_tiny_bandwidth_are_not_refused():
    assert np.allclose(half_gain_poles(1e-9, 3).real, -0.5e-9)


@pytest.mark.parametrize("bad", [0.0, -1e-3, math.nan, math.inf])
def test_the_design_refuses_a_sample_time_that_is_not_positive_and_finite(bad):
    with pytest.raises(ConfigError, match="sample_time: must be > 0"):
        design_eso(6.0, bad)


def test_a_small_sample_time_is_accepted():
    assert design_eso(6.0, 1e-6).sample_time == 1e-6


def test_ackermann_refuses_an_unobservable_pair_and_places_the_poles_of_an_observable_one():
    Ad = np.eye(2)  # y = x_1 never sees x_2: O = [[1, 0], [1, 0]]
    with pytest.raises(ConfigError, match="unobservable: cond = inf|unobservable: cond = [0-9.e+]+"):
        ackermann_gain(Ad, np.array([1.0, 0.0]), [0.5, 0.5], unobservable="unobservable: cond = {cond:g}")
    near = np.array([[1.0, 1e-13], [0.0, 1.0]])  # observable on paper, cond(O) ~ 1e13 > 1e12
    with pytest.raises(ConfigError, match="unobservable"):
        ackermann_gain(near, np.array([1.0, 0.0]), [0.5, 0.5], unobservable="unobservable {cond:g}")
    Ad = np.array([[1.0, 0.1], [0.0, 1.0]])  # cond(O) ~ 400: fine
    H = np.array([1.0, 0.0])
    L = ackermann_gain(Ad, H, [0.5, 0.6], unobservable="unobservable {cond:g}")
    assert np.allclose(np.sort(np.linalg.eigvals(Ad - np.outer(L, H)).real), [0.5, 0.6], atol=1e-12)
    # without the check, the same formula: the gain of the observable pair is unchanged
    assert np.array_equal(L, ackermann_gain(Ad, H, [0.5, 0.6]))


@pytest.mark.parametrize("form", OBSERVER_FORMS)
@pytest.mark.parametrize("n", [3, 4])
def test_tau_out_reads_the_third_state(form, n):
    """tau_hat = tau_out @ zhat is the state after alpha and alpha' (35): e_3, whatever the order."""
    obs = design_eso(6.0, 1e-3, form, n=n)
    want = np.zeros(n)
    want[2] = 1.0
    assert np.array_equal(obs.tau_out, want)
