"""The verification report a plan carries (``reference.report``)."""

from __future__ import annotations

from dataclasses import asdict, dataclass, field

__all__ = ["PlanReport"]


@dataclass(frozen=True)
class PlanReport:
    """Verification report of one planning run (all checks on the dense grid).

    Attributes
    ----------
    status : str
        ``"solved"``, ``"infeasible"`` (refused before solving, or IPOPT says so),
        ``"failed"`` (solver failure) or ``"unverified"`` (tolerances not met).
    solver_status : str
        IPOPT's return status of the last solve (``"not run"`` if none).
    rounds : int
        Number of NLP solves (1 + refinement rounds).
    iterations : int
        IPOPT iterations over all rounds.
    collocation_points : int
        Collocation points of the last solve.
    cost, initial_cost : float
        Cost of the result and of the initial guess (same quadrature).
    initial_guess : str
        ``"hermite"`` or ``"grid"``.
    start_speed, goal_speed : float
        Boundary speeds [m/s] of the result.
    obstacles : list of dict
        Per obstacle: ``name``, ``kind``, ``min_distance`` [m] (smallest distance of
        the path to it), ``required`` [m] (the clearance), ``penetration`` [m]
        (``max(0, required - min_distance)``), ``time`` [s] of the closest approach.
    worst_penetration : float
        [m], max over obstacles.
    worst_room_violation : float
        [m], how far the path leaves the room at worst (0 inside).
    limits : dict
        Extreme values on the grid: ``min_speed``, ``max_speed`` [m/s],
        ``max_angular_rate`` [rad/s], ``max_wheel_speed`` [rad/s], and ``worst_violation``.
    boundary_error : float
        Largest error of boundary positions [m] and velocities [m/s].
    check_step : float
        Spacing [s] of the verification grid.
    solve_time : float
        Wall time [s] of :func:`plan` (including NLP construction unless cached).
    built : bool
        True if an NLP was constructed in this call (not taken from a cache).
    loaded : bool
        True if an NLP was loaded from a compiled library on disk in this call.
    message : str
    routes : list of dict
        The route classes tried, in order: ``class`` (crossing-parity signature),
        ``guess``, ``length`` [m] of its grid route, ``bound`` (the estimate
        ``(0.9 L)^2 / T + turn_weight (0.5 Theta)^2 / T`` of its route), ``turns``
        (only for a route whose guess turns along an arc at a reversed end:
        ``[start, goal]``, each ``"left"``, ``"right"`` or ``""``), ``status``
        (``"solved"``, ``"unverified"``, ``"failed"``, ``"infeasible"``, ``"not refined"``
        (its screening cost, less the margin, could not beat the best verified cost) or
        ``"skipped (estimate)"``), ``first_cost`` (its screening solve's cost, on the
        coarser collocation; None when there was a single class and no screening), and
        for descended ones ``cost``, ``rounds`` and ``sides`` (``{obstacle: "left" |
        "right"}``: which side the path goes round). The result is the cheapest solved
        one; ``rounds`` and ``iterations`` above are totals (screening solves included).
    """

    status: str = "not run"
    solver_status: str = "not run"
    rounds: int = 0
    iterations: int = 0
    collocation_points: int = 0
    cost: float = float("nan")
    initial_cost: float = float("nan")
    initial_guess: str = ""
    start_speed: float = float("nan")
    goal_speed: float = float("nan")
    obstacles: list = field(default_factory=list)
    worst_penetration: float = float("nan")
    worst_room_violation: float = float("nan")
    limits: dict = field(default_factory=dict)
    boundary_error: float = float("nan")
    check_step: float = 1e-3
    solve_time: float = float("nan")
    built: bool = False
    loaded: bool = False
    message: str = ""
    routes: list = field(default_factory=list)

    def to_dict(self) -> dict:
        """Plain dict (JSON-ready; NaN stays NaN)."""
        return asdict(self)
