"""``[plant]`` and ``[physics]``: which plant closes the loop, and the MuJoCo robot's parameters.

Constructor keywords are the TOML keys (``Physics(friction=0.1, drag=1.0)``); every value
is checked in ``__post_init__`` with a one-line :class:`~wmr_adrc.errors.ConfigError`
naming the key as in TOML (``physics.friction: must be > 0, got -1``).

The defaults are the robot measured in issue 10: box chassis 4 kg, two cylinder wheels
0.3 kg and 3 cm wide, two frictionless casters of 0.05 kg (4.7 kg in all), 1 ms step, wheel
speeds held by a 1 kHz PI loop on torque motors of at most 1.5 N m.
"""

from __future__ import annotations

from dataclasses import dataclass

from wmr_adrc.errors import ConfigError
from wmr_adrc.validation import number

PLANT_KINDS = ("kinematic", "mujoco")
WHEEL_LOOPS = ("pi", "servo")
DISTURBANCE_MODES = ("floor", "force")


def _choice(key: str, value, choices) -> str:
    if not isinstance(value, str) or value not in choices:
        raise ConfigError(f"{key}: must be one of {', '.join(choices)}, got {value!r}")
    return value


@dataclass(frozen=True)
class Plant:
    """``[plant]``: ``kind = "kinematic"`` (the paper's model (24)-(25), default) or ``"mujoco"``."""

    kind: str = "kinematic"

    def __post_init__(self):
        _choice("plant.kind", self.kind, PLANT_KINDS)


@dataclass(frozen=True)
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
        [s] MuJoCo step; the scenario's ``sample_time`` must be a whole multiple of it.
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

    friction: float = 1.0
    chassis_mass: float = 4.0
    wheel_mass: float = 0.3
    wheel_width: float = 0.03
    timestep: float = 0.001
    wheel_loop: str = "pi"
    wheel_kp: float = 1.0
    wheel_ki: float = 20.0
    wheel_kv: float = 10.0
    motor_torque: float = 1.5
    disturbance: str = "floor"
    drag: float = 1.0

    def __post_init__(self):
        for key in ("friction", "chassis_mass", "wheel_mass", "wheel_width", "timestep", "wheel_kp", "wheel_kv",
                    "motor_torque"):  # fmt: skip
            object.__setattr__(self, key, number(f"physics.{key}", getattr(self, key), positive=True))
        for key in ("wheel_ki", "drag"):
            object.__setattr__(self, key, number(f"physics.{key}", getattr(self, key), nonneg=True))
        _choice("physics.wheel_loop", self.wheel_loop, WHEEL_LOOPS)
        _choice("physics.disturbance", self.disturbance, DISTURBANCE_MODES)
        if self.timestep > 0.01:
            raise ConfigError(f"physics.timestep: must be <= 0.01 s for stable wheel contact, got {self.timestep!r}")

    @classmethod
    def from_dict(cls, d: dict) -> Physics:
        """From a ``[physics]`` table; an unknown key is refused naming it."""
        if not isinstance(d, dict):
            raise ConfigError(f"physics: must be a table, got {d!r}")
        allowed = cls.__dataclass_fields__
        for k in d:
            if k not in allowed:
                raise ConfigError(f"physics.{k}: unknown key (allowed: {', '.join(sorted(allowed))})")
        return cls(**d)
