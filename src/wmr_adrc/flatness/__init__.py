"""Flatness transformation: flat outputs (9)-(12), decoupling matrix B_r (15) and its inverse (16)."""

from wmr_adrc.flatness.transform import (
    SINGULARITY_MODES,
    apply_decoupling,
    decouple,
    decoupling_inverse,
    decoupling_matrix,
    flat_to_state,
    regularised_speed,
    speed_and_turn_rate,
    state_to_flat,
)

__all__ = [
    "SINGULARITY_MODES",
    "apply_decoupling",
    "decouple",
    "decoupling_inverse",
    "decoupling_matrix",
    "flat_to_state",
    "regularised_speed",
    "speed_and_turn_rate",
    "state_to_flat",
]
