"""Robot geometry and slip coefficients: frozen settings that check themselves."""

from __future__ import annotations

from typing import ClassVar

from wmr_adrc.validation import Alias, Positive, settings


@settings("robot")
class Robot:
    """``[robot]``: differential-drive geometry.

    Parameters
    ----------
    wheel_radius : float
        r [m], (2)-(3).
    half_track : float
        b [m], half the distance between the wheels.
    wheel_separation : float
        2 b [m], the distance between the wheels (the ROS / Nav2 name): instead of
        ``half_track``, never with it.

    Examples
    --------
    >>> Robot(wheel_radius=0.1, half_track=0.15).half_track
    0.15
    >>> Robot(wheel_radius=0.033, wheel_separation=0.16).half_track
    0.08
    >>> Robot(wheel_separation=0)
    Traceback (most recent call last):
    wmr_adrc.errors.ConfigError: robot.wheel_separation: must be > 0, got 0
    >>> Robot(wheel_radius=-1.0)
    Traceback (most recent call last):
    wmr_adrc.errors.ConfigError: robot.wheel_radius: must be > 0, got -1.0
    """

    wheel_radius: Positive = 0.1
    half_track: Positive = 0.15

    __aliases__: ClassVar = (Alias("wheel_separation", "half_track", "wheel_separation / 2", lambda s: 0.5 * s),)

    @property
    def wheel_separation(self) -> float:
        """2 b [m], the distance between the wheels (ROS ``wheel_separation``)."""
        return 2.0 * self.half_track

    @classmethod
    def from_ros(cls, wheel_radius: float, wheel_separation: float) -> Robot:
        """Build from ROS diff_drive_controller parameters (``wheel_separation = 2 b``)."""
        return cls(wheel_radius=wheel_radius, half_track=0.5 * wheel_separation)


@settings("slip")
class Slip:
    """``[slip]``: slip coefficients of (25): v_t = mu_t v, v_s = mu_s v, w_s = mu_w v (mu_w in 1/m)."""

    mu_t: float = 0.0
    mu_s: float = 0.0
    mu_w: float = 0.0


#: former names
RobotParams = Robot
SlipParams = Slip
