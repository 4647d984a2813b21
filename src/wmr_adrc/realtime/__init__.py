"""Real-time use of the tracking controllers: one sample per call, from a measured pose.

:class:`RealtimeController` takes what the controller knows
(:class:`~wmr_adrc.ControllerSettings`, or the part of a :class:`~wmr_adrc.Scenario`)
and calls the same compiled :func:`~wmr_adrc.controllers.laws.controller_step` (laws,
actuator stage, ESO) as the simulator, so a loop driving the simulator's plant through
it reproduces :func:`~wmr_adrc.simulate` (``examples/realtime_loop.py``).
:func:`check_controller` checks that contract for any controller and observer.
"""

from wmr_adrc.realtime.check import ContractError, check_controller
from wmr_adrc.realtime.command import Command
from wmr_adrc.realtime.controller import BAD_INPUT_POLICIES, RealtimeController
from wmr_adrc.realtime.sample import reference_table

__all__ = [
    "BAD_INPUT_POLICIES",
    "Command",
    "ContractError",
    "RealtimeController",
    "check_controller",
    "reference_table",
]
