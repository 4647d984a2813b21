"""MuJoCo itself: import, the C ``mj_step`` for compiled loops, building and placing the robot.

MuJoCo is an optional heavy dependency (the ``mujoco`` extra): it is imported here, inside
functions, only when the physics plant is used, so ``import wmr_adrc`` works without it.
"""

from __future__ import annotations

import ctypes
import functools
import math
from pathlib import Path
from types import ModuleType
from typing import Any

import numpy as np

from wmr_adrc.errors import WmrAdrcError
from wmr_adrc.extras import require
from wmr_adrc.physics import loop as L
from wmr_adrc.physics.mjcf import GRAVITY, robot_mjcf
from wmr_adrc.settings.physics import steps_per_sample

#: seconds the robot rests on the floor before t = 0, so the contacts start in equilibrium
SETTLE_TIME = 0.3


def import_mujoco() -> ModuleType:
    """The ``mujoco`` module, or a one-line error saying how to install it."""
    return require("mujoco", "plant.kind = 'mujoco'")  # optional heavy dependency: only the physics plant


@functools.cache
def c_mj_step() -> Any:
    """MuJoCo's C ``mj_step(const mjModel*, mjData*)`` as a ctypes function numba can call.

    Loaded from the shared library the Python bindings ship (the same file, so the same
    loaded copy); pointers are passed as 64-bit integers (``MjModel._address``).
    """
    mujoco = import_mujoco()
    root = Path(str(mujoco.__file__)).parent
    libs = sorted(root.glob("libmujoco.so*")) + sorted(root.glob("libmujoco*.dylib")) + sorted(root.glob("mujoco.dll"))
    if not libs:
        raise WmrAdrcError(f"cannot find MuJoCo's shared library next to {mujoco.__file__}")
    fn = ctypes.CDLL(str(libs[0])).mj_step
    fn.argtypes = [ctypes.c_uint64, ctypes.c_uint64]
    fn.restype = None
    return fn


class PhysicsModel:
    """The compiled MuJoCo model of ``robot`` + ``physics`` and one ``MjData``.

    Attributes: ``xml`` (the MJCF text), ``model``, ``data``, ``pp`` (the loop's
    parameter vector, :mod:`wmr_adrc.physics.loop`).
    """

    def __init__(self, robot, physics, sample_time: float):
        mujoco = import_mujoco()
        h = physics.timestep
        n_sub = steps_per_sample(h, sample_time)
        self.robot = robot
        self.physics = physics
        self.xml = robot_mjcf(robot, physics)
        self.model = mujoco.MjModel.from_xml_string(self.xml)
        self.data = mujoco.MjData(self.model)
        m = self.model
        self.body = int(m.body("chassis").id)
        self.qw = int(m.jnt_qposadr[m.joint("wheel_r").id])
        self.vw = int(m.jnt_dofadr[m.joint("wheel_r").id])
        jl = m.joint("wheel_l").id
        assert m.jnt_qposadr[jl] == self.qw + 1 and m.jnt_dofadr[jl] == self.vw + 1  # the loop reads both as a pair
        pp = np.zeros(L.PP_SIZE)
        pp[L.PP_R] = robot.wheel_radius
        pp[L.PP_B] = robot.half_track
        pp[L.PP_NSUB] = n_sub
        pp[L.PP_H] = h
        pp[L.PP_LOOP] = L.LOOP_PI if physics.wheel_loop == "pi" else L.LOOP_SERVO
        pp[L.PP_KP] = physics.wheel_kp
        pp[L.PP_KI] = physics.wheel_ki
        pp[L.PP_TAU] = physics.motor_torque
        pp[L.PP_MODE] = L.MODE_FLOOR if physics.disturbance == "floor" else L.MODE_FORCE
        pp[L.PP_DRAG] = physics.drag
        pp[L.PP_BODY] = self.body
        pp[L.PP_QW_R] = self.qw
        pp[L.PP_VW_R] = self.vw
        pp[L.PP_T] = sample_time
        self.pp = pp
        self.n_sub = n_sub

    def place(self, x: float, y: float, theta: float, v: float) -> None:
        """Reset, let the robot settle at rest, then put its axle midpoint at (x, y), heading theta, speed v.

        The wheels spin at v / r (rolling), the chassis moves at v along its heading.
        """
        mujoco = import_mujoco()
        m, d = self.model, self.data
        mujoco.mj_resetData(m, d)
        mujoco.mj_step(m, d, nstep=int(round(SETTLE_TIME / m.opt.timestep)))
        q = np.array(d.qpos[3:7])  # settled attitude (heading 0, a small pitch onto the caster)
        qz = np.array([math.cos(0.5 * theta), 0.0, 0.0, math.sin(0.5 * theta)])
        out = np.zeros(4)
        mujoco.mju_mulQuat(out, qz, q)
        d.qpos[0] = x
        d.qpos[1] = y
        d.qpos[3:7] = out
        d.qvel[:] = 0.0
        d.qvel[0] = v * math.cos(theta)
        d.qvel[1] = v * math.sin(theta)
        d.qvel[self.vw] = d.qvel[self.vw + 1] = v / self.robot.wheel_radius
        d.ctrl[:] = 0.0
        d.xfrc_applied[:] = 0.0
        d.time = 0.0
        m.opt.gravity[:] = (0.0, 0.0, -GRAVITY)
        mujoco.mj_forward(m, d)

    def loop_arrays(self) -> tuple[Any, ...]:
        """``(step, m_address, d_address, qpos, qvel, ctrl, actuator_force, xfrc_applied, gravity)``."""
        m, d = self.model, self.data
        return (
            c_mj_step(),
            m._address,
            d._address,
            d.qpos,
            d.qvel,
            d.ctrl,
            d.actuator_force,
            d.xfrc_applied,
            m.opt.gravity,
        )

    def write(self, path: str | Path) -> Path:
        """Write the MJCF this model was built from (``robot.xml``)."""
        path = Path(path)
        tmp = path.with_suffix(path.suffix + ".tmp")
        tmp.write_text(self.xml)
        tmp.replace(path)
        return path
