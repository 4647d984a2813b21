"""The physics plant: the robot as a MuJoCo model (mass, contact friction, motors).

- :func:`robot_mjcf`: the MJCF generated from ``[robot]`` and ``[physics]``
  (:class:`wmr_adrc.settings.physics.Physics`);
- :func:`simulate_physics`: the closed loop of a controller on it, the same result,
  columns and metrics as :func:`wmr_adrc.simulation.simulate` plus measured slip;
- :func:`drive_wheels`: open-loop wheel-speed targets.

MuJoCo is an optional dependency (``pip install "wmr-adrc[physics]"``), imported only
when these functions run.
"""

from wmr_adrc.physics.mjcf import robot_mjcf
from wmr_adrc.physics.simulate import drive_wheels, simulate_physics

__all__ = ["drive_wheels", "robot_mjcf", "simulate_physics"]
