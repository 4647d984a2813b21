"""The ``[reference] kind = "optimal"`` / ``"spline"`` tables and the ``plan`` CLI command."""

from __future__ import annotations

import argparse
import json
import math
import tomllib

import numpy as np
import pytest

from wmr_adrc.errors import ConfigError, PlanningError
from wmr_adrc.planning import PAPER_OBSTACLES, CircleObstacle, RectangleObstacle
from wmr_adrc.scenario.planning_io import problem_from_config, reference_from_config
from wmr_adrc.trajectories.bspline import BSplineReference

SCENARIO = """
duration = 10.0

[robot]
wheel_radius = 0.1
half_track = 0.15

[reference]
kind = "optimal"
start_deg = [0.0, 0.0, 45.0]
goal_deg = [3.5, 5.0, -90.0]
start_speed = 0.5
goal_speed = "free"
min_speed = 0.1
room = [0.0, 4.0, 0.0, 6.0]
clearance = 0.2
degree = 5
intervals = 10
cost = "energy"

[[reference.obstacles]]
kind = "circle"
name = "pillar"
center = [1.2, 1.6]
radius = 0.45

[[reference.obstacles]]
kind = "rectangle"
name = "table"
xmin = 2.0
xmax = 2.9
ymin = 3.0
ymax = 3.7
"""


def section():
    return tomllib.loads(SCENARIO)["reference"]


def test_problem_from_config():
    problem, options = problem_from_config(section(), 10.0)
    assert problem.start == pytest.approx((0.0, 0.0, math.radians(45.0)))
    assert problem.goal[2] == pytest.approx(math.radians(-90.0))
    assert problem.start_speed == 0.5 and problem.goal_speed is None
    assert problem.room.xmax == 4.0 and problem.room.ymax == 6.0
    assert problem.obstacles == (
        CircleObstacle((1.2, 1.6), 0.45, "pillar"),
        RectangleObstacle(2.0, 2.9, 3.0, 3.7, "table"),
    )
    assert options.degree == 5 and options.intervals == 10


def test_defaults_and_paper_obstacles():
    problem, options = problem_from_config(
        {"kind": "optimal", "start_deg": [0, 0, 45], "goal_deg": [3.5, 5, -90], "obstacles": "paper"}, 10.0
    )
    assert problem.obstacles == PAPER_OBSTACLES
    assert problem.start_speed is None and problem.goal_speed is None
    assert problem.min_speed == 0.1 and problem.clearance == 0.2 and problem.room is None
    assert problem.duration == 10.0
    assert options.cost == "energy"


@pytest.mark.parametrize(
    "change, key",
    [
        ({"bogus": 1}, "reference.bogus"),
        ({"start": [0, 0]}, "reference.start"),
        ({"goal_speed": "fast"}, "reference.goal_speed"),
        ({"start_speed": 0.0}, "reference.start_speed"),
        ({"min_speed": -1}, "reference.min_speed"),
        ({"room": [0, 4, 0]}, "reference.room"),
        ({"room": [4, 0, 0, 6]}, "reference.room"),
        ({"clearance": -0.1}, "reference.clearance"),
        ({"degree": 2}, "reference.degree"),
        ({"intervals": 2.5}, "reference.intervals"),
        ({"cost": "time"}, "reference.cost"),
        ({"duration": 0}, "reference.duration"),
        ({"obstacles": [{"kind": "circle", "center": [1, 1]}]}, r"reference.obstacles\[0\].radius"),
        ({"obstacles": [{"kind": "circle", "center": [1, 1], "radius": -1}]}, r"reference.obstacles\[0\].radius"),
        ({"obstacles": [{"kind": "circle", "center": [1, 1], "radius": 1, "colour": "red"}]}, "colour"),
        ({"obstacles": [{"kind": "triangle"}]}, r"reference.obstacles\[0\].kind"),
        ({"obstacles": "many"}, "reference.obstacles"),
    ],
)
def test_bad_keys_name_the_key(change, key, tmp_path):
    sec = section()
    sec.update(change)
    with pytest.raises(ConfigError, match=key) as err:
        reference_from_config(sec, 10.0, tmp_path)
    assert "\n" not in str(err.value)


def test_plans_and_loads(tmp_path):
    ref = reference_from_config(section(), 10.0, tmp_path)
    assert isinstance(ref, BSplineReference) and ref.duration == 10.0
    ref.save(tmp_path / "saved.json")
    # kind = "optimal" with file: loads, does not plan
    sec = section()
    sec["file"] = "saved.json"
    again = reference_from_config(sec, 10.0, tmp_path)
    t = np.linspace(0, 10, 101)
    np.testing.assert_allclose(again.derivatives(t), ref.derivatives(t), rtol=0, atol=1e-12)
    # kind = "spline"
    spl = reference_from_config({"kind": "spline", "file": "saved.json"}, 10.0, tmp_path)
    np.testing.assert_allclose(spl(t), ref(t), rtol=0, atol=1e-12)


@pytest.mark.parametrize(
    "sec, key",
    [
        ({"kind": "spline"}, "reference.file"),
        ({"kind": "spline", "file": "missing.json"}, "reference.file"),
        ({"kind": "spline", "file": "x.json", "degree": 3}, "reference.degree"),
        ({"kind": "polynomial"}, "reference.kind"),
    ],
)
def test_spline_kind_errors(sec, key, tmp_path):
    with pytest.raises(ConfigError, match=key):
        reference_from_config(sec, 10.0, tmp_path)


def test_bad_spline_file(tmp_path):
    (tmp_path / "bad.json").write_text(json.dumps({"kind": "bspline", "degree": 3, "knots": [0, 1]}))
    with pytest.raises(ConfigError, match="reference.file"):
        reference_from_config({"kind": "spline", "file": "bad.json"}, 10.0, tmp_path)


def test_infeasible_config_raises_planning_error(tmp_path):
    sec = section()
    sec["obstacles"].append({"kind": "rectangle", "xmin": 3.0, "xmax": 3.8, "ymin": 4.6, "ymax": 5.3})
    with pytest.raises(PlanningError, match="goal"):
        reference_from_config(sec, 10.0, tmp_path)


# ---------------------------------------------------------------------------------------
# CLI
# ---------------------------------------------------------------------------------------


def parser():
    from wmr_adrc.cli import plan as cli_plan

    ap = argparse.ArgumentParser(prog="wmr-adrc")
    cli_plan.add_parser(ap.add_subparsers())
    return ap


def test_cli_plan_writes_outputs(tmp_path, capsys):
    scen = tmp_path / "room.toml"
    scen.write_text(SCENARIO)
    args = parser().parse_args(["plan", str(scen), "--out", str(tmp_path / "out")])
    assert args.func(args) == 0
    out = tmp_path / "out"
    for name in ("spline.json", "report.json", "plan.png"):
        assert (out / name).is_file()
    rep = json.loads((out / "report.json").read_text())
    assert rep["status"] == "solved" and rep["worst_penetration"] <= 1e-4
    assert BSplineReference.load(out / "spline.json").duration == 10.0
    assert "planned room: solved" in capsys.readouterr().out


def test_cli_plan_errors(tmp_path):
    bad = tmp_path / "bad.toml"
    bad.write_text('duration = 5.0\n[reference]\nkind = "optimal"\nstart = [0, 0, 0]\ngoal = [1, 0, 0]\nspeed = 3\n')
    args = parser().parse_args(["plan", str(bad)])
    with pytest.raises(ConfigError, match="reference.speed"):
        args.func(args)
    args = parser().parse_args(["plan", str(tmp_path / "nothere.toml")])
    with pytest.raises(ConfigError, match="cannot read"):
        args.func(args)


def test_example_file_plans(tmp_path):
    """docs/planner_example.toml stays valid and plannable (it is the test file's OTHER problem)."""
    from pathlib import Path

    example = Path(__file__).resolve().parents[1] / "docs" / "planner_example.toml"
    args = parser().parse_args(["plan", str(example), "--out", str(tmp_path)])
    assert args.func(args) == 0
    rep = json.loads((tmp_path / "report.json").read_text())
    assert rep["status"] == "solved"
    assert rep["limits"]["max_angular_rate"] <= 0.6 + 1e-4
