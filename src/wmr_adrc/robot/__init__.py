"""Robot model: wheel maps (2)-(4), ideal (1) and uncertain (24) kinematics, plant and RK4 step, disturbances."""

from wmr_adrc.robot.kinematics import (
    body_to_wheels,
    flat_acceleration,
    ideal_rhs,
    nonholonomic_residual,
    uncertain_velocity,
    wheels_to_body,
)
from wmr_adrc.robot.params import Robot, RobotParams, Slip, SlipParams
from wmr_adrc.robot.plant import plant_rhs, rk4_step
from wmr_adrc.robot.signals import WIND_60, Signal
from wmr_adrc.robot.trig import cos_sin

__all__ = [
    "WIND_60",
    "Robot",
    "RobotParams",
    "Signal",
    "Slip",
    "SlipParams",
    "body_to_wheels",
    "cos_sin",
    "flat_acceleration",
    "ideal_rhs",
    "nonholonomic_residual",
    "plant_rhs",
    "rk4_step",
    "uncertain_velocity",
    "wheels_to_body",
]
