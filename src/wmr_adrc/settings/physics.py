"""``[plant]`` and ``[physics]``: which plant closes the loop, and the MuJoCo robot's parameters.

Constructor keywords are the TOML keys (``Physics(friction=0.1, drag=1.0)``); like every
settings object (:func:`wmr_adrc.validation.settings`) they check themselves, with a
one-line :class:`~wmr_adrc.errors.ConfigError` naming the key as in TOML
(``physics.friction: must be > 0, got -1``).

The defaults are the robot measured in issue 10: box chassis 4 kg, two cylinder wheels
0.3 kg and 3 cm wide, two frictionless casters of 0.05 kg (4.7 kg in all), 1 ms step, wheel
speeds held by a 1 kHz PI loop on torque motors of at most 1.5 N m.
"""

from __future__ import annotations

from typing import TYPE_CHECKING, Annotated, Literal

from pydantic import Field

from wmr_adrc.errors import ConfigError
from wmr_adrc.validation import NonNegative, Positive, settings, whole_multiple

if TYPE_CHECKING:  # the scenario module imports this one
    from wmr_adrc.settings.scenario import Scenario

PLANT_KINDS = ("kinematic", "mujoco")
WHEEL_LOOPS = ("pi", "servo")
DISTURBANCE_MODES = ("floor", "force")


@settings("plant")
class Plant:
    """``[plant]``: ``kind = "kinematic"`` (the paper's model (24)-(25), default) or ``"mujoco"``."""

    kind: Literal[PLANT_KINDS] = "kinematic"  # type: ignore[valid-type]


@settings("physics")
class Physics:
    """``[physics]``: the MuJoCo robot and its world (used when the plant is ``"mujoco"``).

    Parameters
    ----------
    friction : float
        Wheel-floor sliding friction coefficient mu (> 0). The caster is frictionless.
    chassis_mass, wheel_mass : float
        [kg] of the box chassis and of each cylinder wheel.
    wheel_width : float
        [m] width of each wheel (its radius is ``robot.wheel_radius``, the wheel centres
        are ``2 robot.half_track`` apart).
    timestep : float
        [s] MuJoCo step (<= 10 ms for stable wheel contact); the scenario's
        ``sample_time`` must be a whole multiple of it.
    wheel_loop : {"pi", "servo"}
        "pi": a PI loop at 1/timestep on torque motors, ``tau = wheel_kp e + wheel_ki int e``
        (e = target - measured wheel speed [rad/s]; conditional integration when the
        torque saturates). "servo": MuJoCo velocity servos ``tau = wheel_kv e``.
    wheel_kp [N m s/rad], wheel_ki [N m/rad], wheel_kv [N m s/rad] : float
        Gains of the chosen wheel loop (the other loop's gains are unused).
    motor_torque : float
        [N m] |tau| <= motor_torque on each wheel.
    disturbance : {"floor", "force"}
        How ``[disturbance.x/y]`` enters: "floor" moves the floor at (Delta_x, Delta_y)
        (a conveyor under the wheels: the exact physical form of (24)); "force" is wind,
        ``F = drag (Delta(t) - v_body)`` on the chassis.
    drag : float
        k [N s/m] of the "force" mode (>= 0).
    """

    friction: Positive = 1.0
    chassis_mass: Positive = 4.0
    wheel_mass: Positive = 0.3
    wheel_width: Positive = 0.03
    timestep: Annotated[float, Field(gt=0, le=0.01)] = 0.001
    wheel_loop: Literal[WHEEL_LOOPS] = "pi"  # type: ignore[valid-type]
    wheel_kp: Positive = 1.0
    wheel_ki: NonNegative = 20.0
    wheel_kv: Positive = 10.0
    motor_torque: Positive = 1.5
    disturbance: Literal[DISTURBANCE_MODES] = "floor"  # type: ignore[valid-type]
    drag: NonNegative = 1.0


def check_physics_plant(scenario: Scenario) -> None:
    """Refuse what the physics plant cannot honour, naming the key: slip comes from contact, not (25)."""
    for k in ("mu_t", "mu_s", "mu_w"):
        val = getattr(scenario.slip, k)
        if val != 0.0:
            raise ConfigError(f"slip.{k}: must be 0 with the physics plant (slip comes from contact), got {val:g}")
    s = scenario.sensor
    if s.delay_samples:
        raise ConfigError(f"sensor.delay_samples: not supported by the physics plant, got {s.delay_samples}")
    if s.measurement_period is not None and abs(s.measurement_period - scenario.period) > 1e-12:
        raise ConfigError(
            f"sensor.measurement_period: not supported by the physics plant (it measures every sample), "
            f"got {s.measurement_period:g}"
        )
    steps_per_sample(scenario.physics.timestep, scenario.period)


def steps_per_sample(timestep: float, sample_time: float) -> int:
    """MuJoCo steps per controller sample; ConfigError unless sample_time is a whole multiple of the timestep."""
    return whole_multiple("sample_time", sample_time, timestep, "physics.timestep")
