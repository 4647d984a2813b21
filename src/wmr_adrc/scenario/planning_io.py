"""Planning problems in scenario files (``[reference] kind = "optimal"`` / saved splines)."""

from wmr_adrc.trajectories.optimal import reference_from_config

__all__ = ["reference_from_config"]
