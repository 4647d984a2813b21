"""Studies over the physics plant (``plant.kind``, ``physics.*``) and the ``cases`` / ``scale`` parameters."""

from __future__ import annotations

import math

import numpy as np
import pytest

from wmr_adrc.batch import run_study, run_variants, study_from_table
from wmr_adrc.batch.bounds import PHYSICS_STEP_COST
from wmr_adrc.errors import ConfigError
from wmr_adrc.physics import simulate_physics
from wmr_adrc.scenario import load_scenario
from wmr_adrc.settings.scenario import signal_from_config, signal_to_config
from wmr_adrc.simulation import simulate

pytest.importorskip("mujoco")

NO_SLIP = {"mu_t": 0.0, "mu_s": 0.0, "mu_w": 0.0}
CIRCLE = {"kind": "circle", "center": [0.0, 1.5], "radius": 1.5, "speed": 0.5, "start_angle_deg": -90.0}
FLOOR = {"offset": 0.3, "amplitude": 0.2, "frequency": 2.0}  # the moving floor of issue 10, not the paper's gale
SET = {
    "duration": 1.0,
    "reference.duration": 10.0,
    "slip": NO_SLIP,
    "initial": {},
    "metrics": {"after": 0.5},
    "gains.smc_boundary": 0.3,
}
SET |= {"disturbance": {"x": FLOOR, "y": FLOOR}}


@pytest.fixture(scope="module")
def base():
    """paper-hermite, 1 s, no slip model, started on its reference (a scenario either plant accepts)."""
    return load_scenario("paper-hermite").replace(
        duration=1.0, slip=NO_SLIP, initial={}, metrics={"after": 0.5}, gains={"smc_boundary": 0.3}
    )


def _study(extra: dict) -> dict:
    return {"name": "p", "scenario": "paper-hermite", "controllers": ["fbtc", "fbadrc"], "set": SET, **extra}


def test_physics_variants_are_the_physics_plant_run_alone(base):
    """A variant with ``plant.kind = "mujoco"`` gives exactly simulate_physics's metrics (wall time
    aside); a kinematic variant beside it exactly simulate()'s; a slip the plant refuses is invalid."""
    variants = [
        {"plant.kind": "mujoco", "physics.friction": 0.3, "physics.disturbance": "force", "physics.drag": 1.0},
        {"disturbance.x.offset": 0.5},
        {"plant.kind": "mujoco", "slip.mu_s": 0.2},
    ]
    rows = run_variants(base, variants, ["fbtc", "fbadrc"], workers=2)
    assert [r["variant"] for r in rows] == [0, 0, 1, 1, 2, 2]
    phys = base.replace(plant={"kind": "mujoco"}, physics={"friction": 0.3, "disturbance": "force", "drag": 1.0})
    kin = base.replace(disturbance_x=signal_from_config("x", {**signal_to_config(base.disturbance_x), "offset": 0.5}))
    for r, c in zip(rows[:2], ["fbtc", "fbadrc"]):
        alone = simulate_physics(phys, c).metrics
        assert r["status"] == alone["status"] == "ok"
        for k, v in alone.items():
            if k != "wall_s":
                assert r[k] == v, k  # bit for bit: the same loop, deterministic
        assert r["slip_ratio_max"] >= r["slip_ratio_rms"] > 0.0 and r["wall_s"] > 0.0
    for r, c in zip(rows[2:4], ["fbtc", "fbadrc"]):
        alone = simulate(kin, c).metrics
        assert r["rmse_after"] == alone["rmse_after"] and "slip_ratio_rms" not in r
    assert rows[4]["status"] == rows[5]["status"] == "invalid"
    assert rows[4]["error"].startswith("slip.mu_s: must be 0 with the physics plant")


def test_study_over_plant_friction_and_cases(tmp_path):
    """One study varies the plant, the friction (with a scaled second key) and named cases;
    the table has the physics columns, null on the kinematic runs; 1 or 2 workers agree."""
    d = _study(
        {
            "chunk_size": 2,
            "param": [
                {"name": "plant", "key": "plant.kind", "values": ["kinematic", "mujoco"]},
                {
                    "name": "friction",
                    "keys": ["physics.friction", "actuator.max_wheel_accel"],
                    "scale": [1.0, 98.1],
                    "values": [0.2, 1.0],
                },
                {"name": "path", "cases": {"hermite": {}, "circle": {"reference": CIRCLE}}},
                {"name": "limits", "cases": {"on": {}, "off": {"actuator.max_wheel_accel": 1e9}}},
            ],
        }
    )
    st = study_from_table(d)
    assert st.uses_physics and st.n_variants == 16
    over = st.overrides(["mujoco", 0.2, "circle", "on"])
    assert over["physics.friction"] == 0.2 and math.isclose(over["actuator.max_wheel_accel"], 19.62)
    assert over["reference"] == CIRCLE and over["plant.kind"] == "mujoco"
    assert st.overrides(["mujoco", 0.2, "circle", "off"])["actuator.max_wheel_accel"] == 1e9  # the later case wins
    a = run_study(st, tmp_path / "a", workers=1, figures=False).table
    b = run_study(st, tmp_path / "b", workers=2, figures=False).table
    assert a.column_names == b.column_names and "slip_ratio_max" in a.column_names
    assert a.column("path").to_pylist()[:8] == ["hermite"] * 4 + ["circle"] * 4
    for col in a.column_names:
        if col != "wall_s":
            assert a.column(col).to_pylist() == b.column(col).to_pylist(), col
    plant = np.array(a.column("plant").to_pylist())
    slip = np.array(a.column("slip_ratio_rms").to_pylist(), dtype=float)
    assert np.all(np.isnan(slip[plant == "kinematic"])) and np.all(np.isfinite(slip[plant == "mujoco"]))
    assert set(a.column("status").to_pylist()) == {"ok"}
    # with the limit off, the friction matters on the physics plant only: a kinematic run ignores [physics]
    rm = np.array(a.column("rmse_after").to_pylist())
    fr = np.array(a.column("friction").to_pylist())
    off = np.array(a.column("limits").to_pylist()) == "off"
    kin, phys = (plant == "kinematic") & off, (plant == "mujoco") & off
    assert np.array_equal(rm[kin & (fr == 0.2)], rm[kin & (fr == 1.0)])
    assert not np.array_equal(rm[phys & (fr == 0.2)], rm[phys & (fr == 1.0)])
    lim = ~off & (plant == "kinematic")  # the scaled key: 0.2 x 98.1 rad/s^2 binds the wheels, 98.1 hardly
    assert not np.array_equal(rm[lim & (fr == 0.2)], rm[lim & (fr == 1.0)])


@pytest.mark.parametrize(
    "param, message",
    [
        ({"name": "f", "key": "physics.friction", "scale": [1.0, 2.0], "values": [0.5]}, "scale: must be a list of 1"),
        ({"name": "f", "key": "plant.kind", "scale": [2.0], "values": ["mujoco"]}, "scale: needs numeric values"),
        ({"name": "c", "cases": {"a": 1.0}}, "param c.cases.a: must be a table"),
        ({"name": "c", "cases": {}}, "param c.cases: must be a table of named cases"),
        ({"cases": {"a": {}}}, "a cases parameter needs a name"),
        ({"name": "c", "key": "duration", "cases": {"a": {}}}, "param[0].key: a cases parameter takes name and cases"),
        ({"name": "c", "cases": {"a": {"bogus.key": 1.0}}}, "bogus.key"),
        ({"name": "c", "cases": {"a": {"physics.friction": -1.0}}}, "param c = 'a': physics.friction"),
    ],
)
def test_cases_and_scale_errors_name_the_key(param, message):
    with pytest.raises(ConfigError, match=message.replace("[", r"\[").replace(".", r"\.")) as e:
        study_from_table(_study({"param": [param]}))
    assert "\n" not in str(e.value)


def test_a_key_varied_twice_is_refused_unless_a_later_case_sets_it():
    twice = [{"key": "physics.friction", "values": [0.1]}, {"name": "g", "key": "physics.friction", "values": [0.2]}]
    with pytest.raises(ConfigError, match="key 'physics.friction' is varied twice"):
        study_from_table(_study({"param": twice}))
    before = [{"name": "c", "cases": {"a": {"physics.friction": 0.3}}}, {"key": "physics.friction", "values": [0.1]}]
    with pytest.raises(ConfigError, match="varied twice"):
        study_from_table(_study({"param": before}))


def test_physics_work_is_bounded_before_anything_runs():
    """Each MuJoCo step counts PHYSICS_STEP_COST kernel samples: a study the kinematic plant would
    run is refused on the physics plant at the same max_steps, naming the bound."""
    grid = {"param": [{"name": "p", "key": "plant.kind", "values": ["kinematic", "mujoco"]}]}
    steps = 2 * 2 * 1001  # 2 variants x 2 controllers x samples of 1 s at 1 ms
    study_from_table(_study(grid), max_steps=steps * PHYSICS_STEP_COST)
    with pytest.raises(ConfigError, match=r"MuJoCo steps x 130\) = .* exceeds max_steps") as e:
        study_from_table(_study(grid), max_steps=steps * PHYSICS_STEP_COST - 1)
    assert "\n" not in str(e.value)


def test_the_built_in_physics_robustness_study():
    """360 runs on the MuJoCo plant; the paper's settings drop every actuator limit, the traction
    ones keep max_accel = 0.7 mu g, traction-hold adds slip detection and the hold."""
    from wmr_adrc.batch import load_study
    from wmr_adrc.batch.variants import VariantBuilder

    st = load_study("physics-robustness")
    assert st.n_runs == 5 * 4 * 2 * 3 * 3 and st.uses_physics and st.facet == ("path", "settings")
    b = VariantBuilder(st.base, st.base_dir, st.controllers)
    names = [p.name for p in st.params]
    for values in st.variant_values():
        row = dict(zip(names, values))
        if row["friction"] != 0.1 or row["drag"] != 1.0:
            continue
        s = b.build(st.overrides(values)).scenario
        assert s.plant.kind == "mujoco" and s.physics.friction == 0.1 and s.physics.drag == 1.0
        assert s.physics.disturbance == "force" and s.initial.x is None and s.slip.mu_t == 0.0
        assert s.reference.to_config()["kind"] == {"hermite": "hermite", "circle": "circle"}[row["path"]]
        if row["settings"] == "paper":
            assert s.actuator.max_accel is None and s.actuator.slip_threshold is None
        else:
            assert s.actuator.max_accel == pytest.approx(0.7 * 9.81 * 0.1)
            assert s.observer.hold_on_slip is (row["settings"] == "traction-hold")
