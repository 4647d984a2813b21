"""The command one real-time sample returns."""

from __future__ import annotations

from typing import NamedTuple


class Command(NamedTuple):
    """One sample's command, held until the next ``update``.

    Attributes
    ----------
    t : float          the sample time it was computed for [s]
    v : float          forward speed [m/s] over the sample (ROS Twist ``linear.x``)
    w : float          turn rate [rad/s] (ROS Twist ``angular.z``)
    omega_r, omega_l : float  wheel speeds [rad/s] of (v, w), (2)-(3)
    accel : float      u1 = v' [m/s^2] of the dynamic extension (13) over the sample
    v_next : float     the speed at the next sample, ``v + T accel`` [m/s]
    saturated : bool   the actuator stage limited this command
    degraded : bool    bad input: this is the held last safe command (or the stop ramp)
    off_rate : bool    the interval since the previous sample is not T (clock policy)
    stopping : bool    the hold timed out: this command ramps to a stop
    gated : bool       the innovation gate rejected the measured position
    reinitialised : bool  the ESO was re-initialised from this measurement (gap, timeout)
    slipping : bool    the slip detection (``actuator.slip_threshold``) flagged this sample:
                       the measured motion over the last sample differs from the wheels'
    """

    t: float
    v: float
    w: float
    omega_r: float
    omega_l: float
    accel: float
    v_next: float
    saturated: bool
    degraded: bool
    off_rate: bool = False
    stopping: bool = False
    gated: bool = False
    reinitialised: bool = False
    slipping: bool = False
