"""Tracking controllers FBTC (23), FSMC (59), FBADRC (47): the compiled laws and the actuator stage.

:data:`CONTROLLER_KINDS` is the one registry of controllers (name -> code of the compiled
step). The one stateful wrapper is :class:`wmr_adrc.RealtimeController`.
"""

from wmr_adrc.controllers.laws import CONTROLLER_KINDS, controller_step

__all__ = ["CONTROLLER_KINDS", "controller_step"]
