"""The physics plant chosen per scenario: [plant]/[physics] in files, --plant, wmr_adrc.simulate."""

from __future__ import annotations

import json
import tomllib

import pytest

import wmr_adrc as w
from wmr_adrc.cli.main import main
from wmr_adrc.scenario import scenario_from_dict, scenario_to_toml

CIRCLE = """
name = "circle"
duration = 2.0
controllers = ["fbtc"]
[reference]
kind = "circle"
center = [0.0, 0.0]
radius = 1.5
speed = 0.5
[metrics]
after = 1.0
[physics]
friction = 0.8
"""


def test_plant_and_physics_round_trip_and_dispatch():
    s = scenario_from_dict(tomllib.loads(CIRCLE + '[plant]\nkind = "mujoco"\n'))
    assert s.plant.kind == "mujoco" and s.physics == w.Physics(friction=0.8)
    back = scenario_from_dict(tomllib.loads(scenario_to_toml(s)))
    assert back.to_dict() == s.to_dict()
    r = w.simulate(s, "fbtc")
    assert "slip_ratio_max" in r.metrics and "robot_xml" in r.extra  # the physics plant ran
    k = w.simulate(s, "fbtc", plant="kinematic")
    assert "slip_ratio_max" not in k.metrics
    assert r.metrics["rmse_after"] < 0.01 and k.metrics["rmse_after"] < 1e-6  # on the circle, friction 0.8


def test_physics_plant_refuses_slip_from_file_and_from_flag(tmp_path):
    with pytest.raises(w.ConfigError, match=r"^slip\.mu_w: must be 0 with the physics plant"):
        scenario_from_dict(tomllib.loads(CIRCLE + '[plant]\nkind = "mujoco"\n[slip]\nmu_w = 0.1\n'))
    with pytest.raises(w.ConfigError, match=r"^physics\.friction: must be > 0, got -1"):
        scenario_from_dict(tomllib.loads(CIRCLE.replace("friction = 0.8", "friction = -1")))
    f = tmp_path / "slip.toml"
    f.write_text(CIRCLE + "[slip]\nmu_t = 0.5\n")
    assert main(["run", str(f), "--plant", "mujoco", "--out", str(tmp_path / "o"), "--no-figures"]) == 2
    assert not (tmp_path / "o").exists()


def test_run_with_plant_flag_writes_the_model_and_slip(tmp_path):
    f = tmp_path / "c.toml"
    f.write_text(CIRCLE)
    out = tmp_path / "out"
    assert main(["run", str(f), "--plant", "mujoco", "--out", str(out), "--no-figures"]) == 0
    xml = (out / "robot.xml").read_text()
    assert 'friction="0.8' in xml and "wheel_r" in xml
    m = json.loads((out / "metrics.json").read_text())["fbtc"]
    assert m["status"] == "ok" and m["slip_ratio_max"] < 0.05 and m["wall_s"] > 0
    header = (out / "timeseries_fbtc.csv").read_text().splitlines()[0].split(",")
    assert {"slip_ratio_r", "slip_ratio_l", "x", "y"} <= set(header)
