"""``wmr-adrc plan FILE.toml [--out DIR]``: plan an optimal reference and write it out.

Reads the file's ``[reference]`` table (``kind = "optimal"``; see
:func:`wmr_adrc.scenario.planning_io.reference_from_config` for its keys) and the
top-level ``duration``; ``plan paper`` plans the built-in paper problem. Writes
``spline.json`` (loadable by ``[reference] kind = "spline"``, ``file = ...``),
``report.json`` and ``plan.png`` into ``--out`` (default ``out/<file stem>``) and prints a
short summary. The three files are replaced together or not at all (:mod:`wmr_adrc.outputs`);
``--out`` is checked before the plan is computed. Errors of the project hierarchy propagate
to the CLI main, which prints them as one line (exit status 2).
"""

from __future__ import annotations

import argparse
import json
import math
import pathlib
from typing import TYPE_CHECKING

from wmr_adrc.errors import ConfigError
from wmr_adrc.outputs import OutputDir, write_text_atomic

#: what ``plan`` writes into ``--out``; a new plan replaces these and keeps any other file there
PLAN_OUTPUTS = ("spline.json", "report.json", "plan.png", "*.tmp")

if TYPE_CHECKING:
    from wmr_adrc.planning import PlannerOptions, PlanningProblem


def add_parser(subparsers: argparse._SubParsersAction) -> argparse.ArgumentParser:
    """Register the ``plan`` subcommand on an ``argparse`` subparsers object."""
    p = subparsers.add_parser(
        "plan",
        help="plan an optimal reference (flat B-spline, minimum energy, obstacles) and write it",
        description='Plan the [reference] kind = "optimal" of a scenario file (or the built-in paper problem) '
        "and write spline.json, report.json and plan.png.",
    )
    p.add_argument("file", metavar="FILE.toml", help='scenario file with a [reference] table, or "paper"')
    p.add_argument("--out", metavar="DIR", default=None, help="output directory (default out/<file stem>)")
    p.set_defaults(func=run)
    return p


def load_problem(file: str) -> tuple[PlanningProblem, PlannerOptions, str]:
    """``(problem, options, stem)`` for a scenario path or ``"paper"``."""
    from wmr_adrc.planning import PlannerOptions, paper_problem
    from wmr_adrc.scenario.planning_io import problem_from_config

    if file == "paper":
        return paper_problem(), PlannerOptions(), "paper"
    from wmr_adrc.scenario.io import read_toml  # the one TOML reader (one-line errors)

    path = pathlib.Path(file)
    data = read_toml(path)
    section = data.get("reference")
    if not isinstance(section, dict):
        raise ConfigError(f"{file}: no [reference] table")
    if section.get("kind") != "optimal":
        raise ConfigError(f'reference.kind: plan needs kind = "optimal", got {section.get("kind")!r}')
    section = {k: v for k, v in section.items() if k != "file"}  # plan always plans
    duration = data.get("duration", section.get("duration"))
    if duration is None:
        raise ConfigError("duration: missing (top level or reference.duration)")
    robot = None
    if isinstance(data.get("robot"), dict):
        from wmr_adrc.robot import RobotParams

        r = data["robot"]
        kw = {k: r[k] for k in ("wheel_radius", "half_track") if k in r}
        if kw:
            robot = RobotParams(**kw)
    problem, options = problem_from_config(section, duration, robot)
    return problem, options, path.stem


def _jsonable(obj):
    if isinstance(obj, float) and not math.isfinite(obj):
        return None
    if isinstance(obj, dict):
        return {k: _jsonable(v) for k, v in obj.items()}
    if isinstance(obj, list | tuple):
        return [_jsonable(v) for v in obj]
    return obj


def run(args: argparse.Namespace) -> int:
    """Run ``plan``; returns the exit status (0)."""
    from wmr_adrc.planning import plan
    from wmr_adrc.plotting.plan import plot_plan

    problem, options, stem = load_problem(args.file)
    out = pathlib.Path(args.out) if args.out else pathlib.Path("out") / stem
    outdir = OutputDir(out, produces=PLAN_OUTPUTS)  # checked before the plan; the three files appear together
    with outdir as tmp:
        ref = plan(problem, options)
        rep = ref.report
        ref.save(tmp / "spline.json")
        write_text_atomic(tmp / "report.json", json.dumps(_jsonable(rep.to_dict()), indent=1) + "\n")
        plot_plan(ref, problem, rep, tmp / "plan.png")
    clear = ", ".join(f"{o['name']} {o['min_distance']:.4f} m" for o in rep.obstacles) or "no obstacles"
    print(f"planned {stem}: {rep.status} ({rep.solver_status}) in {1e3 * rep.solve_time:.0f} ms, {rep.rounds} round(s)")
    print(
        f"  cost {rep.cost:.5g} (initial guess {rep.initial_cost:.5g}), boundary speeds {rep.start_speed:.3g}, "
        f"{rep.goal_speed:.3g} m/s"
    )
    print(f"  min distance: {clear} (required {problem.clearance:g} m)")
    print(
        f"  worst room violation {rep.worst_room_violation:.2g} m, worst limit violation "
        f"{rep.limits.get('worst_violation', 0.0):.2g}"
    )
    print(f"  wrote {out / 'spline.json'}, {out / 'report.json'}, {out / 'plan.png'}")
    return 0
