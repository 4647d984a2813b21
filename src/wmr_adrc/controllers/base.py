"""Stateful controller objects wrapping the compiled laws of :mod:`wmr_adrc.controllers.laws`.

The math lives in one compiled function, :func:`~wmr_adrc.controllers.laws.controller_step`;
these classes hold its state so it can be used sample by sample (the filterpy habit:
plain functions for the math, classes for stateful use, a test that the two agree).

Contract shared by :class:`FBTC`, :class:`FSMC` and :class:`FBADRC`:

- ``reset(pose, v0)``: start from a measured pose ``(x, y, theta)`` and the speed v0 of
  the dynamic extension (13);
- ``step(measurement, reference) -> (u1, u2)``: one sample, from the measured pose and
  the reference row ``[x_d, y_d, x_d', y_d', x_d'', y_d'']``;
- ``body_command -> (v, w)`` and ``wheel_speeds -> (omega_r, omega_l)`` of the last step.
"""

from __future__ import annotations

import math

import numpy as np

from wmr_adrc.controllers.laws import (
    OUT_SIZE,
    OUT_U1,
    OUT_U2,
    OUT_V,
    OUT_ZX,
    OUT_ZY,
    controller_step,
)
from wmr_adrc.errors import ConfigError
from wmr_adrc.robot.kinematics import body_to_wheels


class TrackingController:
    """Base class: a sampled flatness-based tracking controller.

    Parameters
    ----------
    scenario : Scenario
        Supplies gains, sample time, observer and robot geometry.
    """

    kind: str = ""

    def __init__(self, scenario):
        from wmr_adrc.simulation.setup import controller_params, observers

        self.scenario = scenario
        self.cp = controller_params(scenario, self.kind)
        self.obs = observers(scenario)
        self.sample_time = scenario.sample_time
        n = self.obs.order
        self.cs = np.zeros(1 + 2 * n)
        self._zh = np.zeros(n)
        self._work = np.zeros(n)
        self._out = np.zeros(OUT_SIZE)
        self._ref = np.zeros(6)
        self._ready = False

    def reset(self, pose, v0: float) -> None:
        """Start at measured ``pose = (x [m], y [m], theta [rad])`` with speed ``v0`` [m/s].

        The ESO starts at the measured position, the nominal velocity
        ``v0 (cos theta, sin theta)`` and zero disturbance.
        """
        from wmr_adrc.simulation.setup import InitialCondition, controller_state

        x, y, th = (float(a) for a in pose)
        if not all(math.isfinite(a) for a in (x, y, th, v0)):
            raise ConfigError("reset: pose and v0 must be finite")
        self.cs[:] = controller_state(InitialCondition(x, y, th, float(v0)), self.obs)
        self._out[:] = 0.0
        self._out[OUT_V] = v0
        self._ready = True

    def step(self, measurement, reference) -> tuple[float, float]:
        """One sample: measured pose ``(x, y, theta)`` and reference row -> ``(u1, u2)``.

        ``u1`` [m/s^2] drives the speed integrator (13), ``u2 = w`` [rad/s].
        """
        if not self._ready:
            raise RuntimeError("call reset(pose, v0) before step()")
        mx, my, mth = (float(a) for a in measurement)
        self._ref[:] = reference
        controller_step(self.cp, self.cs, mx, my, mth, self._ref, self._out[OUT_V], self._out[OUT_U2],
                        self.obs.as_tuple(), self._zh, self._work, self._out)  # fmt: skip
        return float(self._out[OUT_U1]), float(self._out[OUT_U2])

    @property
    def body_command(self) -> tuple[float, float]:
        """``(v, w)`` held over the last sample [m/s, rad/s] (v at the sample's start)."""
        return float(self._out[OUT_V]), float(self._out[OUT_U2])

    @property
    def wheel_speeds(self) -> tuple[float, float]:
        """``(omega_r, omega_l)`` [rad/s] of :attr:`body_command`, by (2)-(3)."""
        v, w = self.body_command
        r, b = self.scenario.robot.wheel_radius, self.scenario.robot.half_track
        wr, wl = body_to_wheels(v, w, r, b)
        return float(wr), float(wl)

    @property
    def speed(self) -> float:
        """The dynamic-extension state v [m/s] for the next sample."""
        return float(self.cs[0])

    @property
    def estimates(self) -> np.ndarray:
        """ESO estimates of the last step, shape (2, 3): per axis (position, velocity, tau)."""
        return np.array([self._out[OUT_ZX : OUT_ZX + 3], self._out[OUT_ZY : OUT_ZY + 3]])


class FBTC(TrackingController):
    """Flatness-based tracking control (23), gains (22); nominal-model velocities."""

    kind = "fbtc"


class FSMC(TrackingController):
    """Flatness sliding-mode control (59) with surfaces (57)-(58); nominal-model velocities."""

    kind = "fsmc"


class FBADRC(TrackingController):
    """Flatness-based ADRC (45)-(47): ESO (37)-(41) estimates, disturbance cancelled."""

    kind = "fbadrc"


CONTROLLERS = {"fbtc": FBTC, "fsmc": FSMC, "fbadrc": FBADRC}


def make_controller(name: str, scenario) -> TrackingController:
    """Controller object by name (``fbtc``, ``fsmc``, ``fbadrc``)."""
    try:
        return CONTROLLERS[name](scenario)
    except KeyError:
        raise ConfigError(f"controllers: unknown controller {name!r} (one of {', '.join(CONTROLLERS)})") from None
