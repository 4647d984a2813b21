"""Robot geometry and slip coefficients: frozen settings that check themselves."""

from __future__ import annotations

from wmr_adrc.validation import Positive, settings


@settings("robot")
class Robot:
    """``[robot]``: differential-drive geometry.

    Parameters
    ----------
    wheel_radius : float
        r [m], (2)-(3).
    half_track : float
        b [m], half the distance between the wheels (ROS ``wheel_separation = 2 b``).

    Examples
    --------
    >>> Robot(wheel_radius=0.1, half_track=0.15).half_track
    0.15
    >>> Robot(wheel_radius=-1.0)
    Traceback (most recent call last):
    wmr_adrc.errors.ConfigError: robot.wheel_radius: must be > 0, got -1.0
    """

    wheel_radius: Positive = 0.1
    half_track: Positive = 0.15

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
