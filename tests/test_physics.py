"""The MuJoCo physics plant: settings, MJCF, conventions, agreement with simulate(), slip physics.

Tolerances are the acceptance figures of issue 10. Every run is deterministic: the
compared numbers are what this MuJoCo build computes, with margins that a wrong
convention (sign, radius, track, heading, disturbance frame) would blow through.
"""

from __future__ import annotations

import math

import numpy as np
import pytest

pytest.importorskip("mujoco")

from _physics_scenarios import FLOOR, circle, hermite  # noqa: E402
from wmr_adrc.errors import ConfigError  # noqa: E402
from wmr_adrc.physics import drive_wheels, robot_mjcf, simulate_physics  # noqa: E402
from wmr_adrc.physics.loop import COLUMNS  # noqa: E402
from wmr_adrc.robot.params import RobotParams  # noqa: E402
from wmr_adrc.settings.physics import Physics, Plant  # noqa: E402
from wmr_adrc.simulation.simulator import simulate  # noqa: E402

CONTROLLERS = ("fbtc", "fsmc", "fbadrc")
T = 0.001


# ------------------------------------------------------------------ settings
@pytest.mark.parametrize(
    "kwargs, message",
    [
        ({"friction": -1}, "physics.friction: must be > 0, got -1"),
        ({"chassis_mass": 0}, "physics.chassis_mass: must be > 0, got 0"),
        ({"wheel_width": float("nan")}, "physics.wheel_width: must be finite, got nan"),
        ({"drag": -0.5}, "physics.drag: must be >= 0, got -0.5"),
        ({"motor_torque": "1.5"}, "physics.motor_torque: must be a number, got '1.5'"),
        ({"wheel_loop": "pid"}, "physics.wheel_loop: must be one of pi, servo, got 'pid'"),
        ({"disturbance": "wind"}, "physics.disturbance: must be one of floor, force, got 'wind'"),
        ({"timestep": 0.02}, "physics.timestep: must be <= 0.01, got 0.02"),
        (
            {"mass": 4.0},
            "physics.mass: unknown key (allowed: chassis_mass, disturbance, drag, friction, motor_torque, "
            "timestep, wheel_ki, wheel_kp, wheel_kv, wheel_loop, wheel_mass, wheel_width)",
        ),
    ],
)
def test_physics_settings_refuse_bad_values_naming_the_key(kwargs, message):
    with pytest.raises(ConfigError) as exc:
        Physics(**kwargs)
    assert str(exc.value) == message


def test_physics_from_table_and_plant_kind():
    assert Physics(**{"friction": 0.1, "drag": 2}) == Physics(friction=0.1, drag=2.0)  # ints are numbers
    assert Plant().kind == "kinematic" and Plant(kind="mujoco").kind == "mujoco"
    with pytest.raises(ConfigError, match=r"^plant\.kind: must be one of kinematic, mujoco, got 'bullet'$"):
        Plant(kind="bullet")


# ------------------------------------------------------------------ MJCF
def test_mjcf_geometry_follows_robot_and_physics():
    import mujoco

    robot = RobotParams(wheel_radius=0.07, half_track=0.2)
    phys = Physics(chassis_mass=3.0, wheel_mass=0.2, wheel_width=0.02, timestep=0.002)
    m = mujoco.MjModel.from_xml_string(robot_mjcf(robot, phys))
    d = mujoco.MjData(m)
    mujoco.mj_forward(m, d)
    assert m.opt.timestep == 0.002
    assert m.opt.integrator == mujoco.mjtIntegrator.mjINT_IMPLICITFAST
    assert m.opt.cone == mujoco.mjtCone.mjCONE_ELLIPTIC
    assert math.isclose(m.body_subtreemass[m.body("chassis").id], 3.0 + 2 * 0.2 + 0.1)
    for side, y in (("r", -0.2), ("l", 0.2)):
        g = m.geom(f"wheel_{side}")
        assert np.allclose(g.size[:2], [0.07, 0.01])
        assert np.allclose(d.geom_xpos[g.id], [0.0, y, 0.07])  # centres 2 b apart, at the axle
    assert m.geom("caster_front").condim[0] == 1  # frictionless
    assert np.allclose(m.jnt_axis[m.joint("wheel_r").id], [0, 1, 0])


# ------------------------------------------------------------------ conventions
@pytest.mark.parametrize("loop", ["pi", "servo"])
def test_open_loop_wheel_speeds_give_nominal_v_and_w(loop):
    """(2)-(3): r (w_r + w_l)/2 and r (w_r - w_l)/(2b) of the measured wheel speeds, within 0.5 %.

    Once rolling steadily, with narrow (1 cm) wheels (3 cm wheels scrub in turns: next
    test). The PI loop holds the targets; the servo (proportional only) lags them.
    """
    r, b = 0.1, 0.15
    for wr, wl in ((6.0, 4.0), (4.0, 6.5)):
        S = drive_wheels(RobotParams(r, b), Physics(wheel_loop=loop, wheel_width=0.01), np.tile([wr, wl], (2001, 1)), T)
        sel = slice(1000, None)
        mr, ml = S["omega_r_meas"][sel].mean(), S["omega_l_meas"][sel].mean()
        if loop == "pi":
            assert abs(mr - wr) < 1e-3 and abs(ml - wl) < 1e-3
        v, w = 0.5 * r * (mr + ml), 0.5 * r * (mr - ml) / b
        assert abs(S["v_meas"][sel].mean() / v - 1) < 0.005
        assert abs(S["w_meas"][sel].mean() / w - 1) < 0.005


def test_wide_wheels_scrub_in_turns():
    """3 cm wheels touch the floor at both edges: the turn rate falls 0.5-2 % short of (3), the speed does not."""
    S = drive_wheels(RobotParams(), Physics(), np.tile([6.0, 4.0], (2001, 1)), T)
    sel = slice(1000, None)
    assert abs(S["v_meas"][sel].mean() / 0.5 - 1) < 0.005
    short = 1 - S["w_meas"][sel].mean() / (0.1 * 2.0 / 0.3)
    assert 0.005 < short < 0.02


def test_heading_and_heading_plus_two_pi_give_the_same_commands():
    a = simulate_physics(circle(duration=2.0, initial={"theta_deg": 20.0}), "fbadrc")
    b = simulate_physics(circle(duration=2.0, initial={"theta_deg": 380.0}), "fbadrc")
    for c in ("u1", "u2", "omega_r", "omega_l", "x", "y"):
        np.testing.assert_allclose(a.series[c], b.series[c], rtol=0, atol=1e-9)
    np.testing.assert_allclose(b.series["theta"] - a.series["theta"], 2 * math.pi, atol=1e-9)


def test_reruns_are_bit_identical():
    s = circle(duration=2.0, disturbance=FLOOR)
    a, b = simulate_physics(s, "fsmc"), simulate_physics(s, "fsmc")
    assert list(a.series) == list(COLUMNS)
    for c in COLUMNS:
        assert np.array_equal(a.series[c], b.series[c]), c
    same = {k: v for k, v in a.metrics.items() if k != "wall_s"}
    assert same == {k: v for k, v in b.metrics.items() if k != "wall_s"}


# ------------------------------------------------------------------ against the kinematic simulator
@pytest.fixture(scope="module")
def calm_runs():
    return {
        (name, c): (simulate_physics(s, c), simulate(s, c))
        for name, s in (("circle", circle()), ("hermite", hermite()))
        for c in CONTROLLERS
    }


@pytest.mark.parametrize("name", ["circle", "hermite"])
@pytest.mark.parametrize("controller", CONTROLLERS)
def test_friction_one_no_disturbance_follows_simulate(calm_runs, name, controller):
    phys, kin = calm_runs[name, controller]
    assert phys.metrics["status"] == "ok"
    gap = np.hypot(phys.series["x"] - kin.series["x"], phys.series["y"] - kin.series["y"])
    assert gap.max() <= 0.02
    assert phys.metrics["rmse_after"] <= 0.005
    assert phys.metrics["slip_ratio_rms"] < 0.1  # rolling, apart from the scrub of tight turns


@pytest.mark.parametrize("name", ["circle", "hermite"])
def test_moving_floor_matches_simulate_and_keeps_the_ranking(name):
    s = circle(disturbance=FLOOR) if name == "circle" else hermite(disturbance=FLOOR)
    rm = {}
    for c in CONTROLLERS:
        phys, kin = simulate_physics(s, c), simulate(s, c)
        assert phys.metrics["status"] == "ok"
        assert abs(phys.metrics["rmse_after"] / kin.metrics["rmse_after"] - 1) <= 0.10, c
        rm[c] = phys.metrics["rmse_after"]
    assert rm["fbadrc"] < rm["fsmc"] < rm["fbtc"]


# ------------------------------------------------------------------ slip physics
def test_cruise_does_not_slip_and_beyond_traction_it_does():
    S = drive_wheels(RobotParams(), Physics(), np.tile([5.0, 5.0], (2001, 1)), T)
    assert np.abs(S["slip_ratio_r"][1000:]).max() < 0.005
    assert np.abs(S["slip_ratio_l"][1000:]).max() < 0.005
    t = np.arange(1001) * T
    for accel, slips in ((0.25, False), (2.0, True)):  # traction limit at friction 0.1: about 0.98 m/s^2
        w = accel * t / 0.1
        S = drive_wheels(RobotParams(), Physics(friction=0.1), np.column_stack([w, w]), T)
        peak = np.abs(S["slip_ratio_r"][t > 0.2]).max()
        assert (peak > 0.2) if slips else (peak < 0.01), (accel, peak)


def test_low_friction_gusts_keep_every_command_finite_and_within_limits():
    wind = {
        "x": {"offset": 0.5, "amplitude": 1.5, "frequency": 4.0},
        "y": {"offset": -0.5, "amplitude": 1.0, "frequency": 3.0},
    }
    lim = {"max_wheel_speed": 12.0, "max_wheel_accel": 40.0}
    s = circle(duration=4.0, disturbance=wind, actuator=lim)
    phys = Physics(friction=0.1, disturbance="force", drag=2.0)
    for c in CONTROLLERS:
        S = simulate_physics(s, c, phys).series
        for col in ("u1", "u2", "omega_r", "omega_l", "torque_r", "torque_l"):
            assert np.all(np.isfinite(S[col])), (c, col)
        assert np.abs(np.r_[S["omega_r"], S["omega_l"]]).max() <= 12.0
        assert np.abs(np.r_[S["torque_r"], S["torque_l"]]).max() <= phys.motor_torque


# ------------------------------------------------------------------ refusals and files
def test_refuses_slip_and_a_timestep_that_does_not_divide_the_sample():
    with pytest.raises(ConfigError, match=r"^slip\.mu_s: must be 0 with the physics plant"):
        simulate_physics(circle(duration=1.0, slip={"mu_t": 0.0, "mu_s": 0.2, "mu_w": 0.0}), "fbtc")
    msg = r"^sample_time: must be a whole multiple of physics\.timestep = 0.0007, got 0.001$"
    with pytest.raises(ConfigError, match=msg):
        simulate_physics(circle(duration=1.0), "fbtc", Physics(timestep=0.0007))
    with pytest.raises(ConfigError, match=r"^sensor\.delay_samples: not supported by the physics plant, got 2$"):
        simulate_physics(circle(duration=1.0, sensor={"delay_samples": 2}), "fbtc")


def test_writes_the_model_it_used(tmp_path):
    import mujoco

    res = simulate_physics(circle(duration=0.5), "fbtc", Physics(friction=0.7), out_dir=tmp_path)
    xml = (tmp_path / "robot.xml").read_text()
    assert xml == res.extra["robot_xml"]
    m = mujoco.MjModel.from_xml_string(xml)
    assert math.isclose(m.geom_friction[m.geom("wheel_r").id][0], 0.7)
    head = (tmp_path / "fbtc.csv").read_text().splitlines()
    assert head[0].split(",") == list(COLUMNS) and len(head) == 1 + len(res.series["t"])
    assert set(res.metrics) >= {"rmse_after", "slip_ratio_rms", "slip_ratio_max", "wall_s"}


def test_a_robot_holding_its_wheels_rides_the_moving_floor():
    """Wheels held at zero speed: the robot moves with the floor, x(t) = int Delta = 0.3 t + 0.1 (1 - cos 2t).

    An independent check of the floor-frame construction (gravity tilted by -Delta').
    """
    n = 2001
    t = np.arange(n) * T
    delta = np.column_stack([0.3 + 0.2 * np.sin(2 * t), np.zeros(n)])
    S = drive_wheels(RobotParams(), Physics(), np.zeros((n, 2)), T, disturbance=delta)
    ride = 0.3 * t + 0.1 * (1 - np.cos(2 * t))
    np.testing.assert_allclose(S["floor_x"], ride, atol=1e-6)
    # the PI loop lets the wheels give by ~1 mm as the floor starts accelerating (0.4 m/s^2 at t = 0)
    np.testing.assert_allclose(S["x"], ride, atol=2.5e-3)
    assert np.abs(S["y"]).max() < 1e-3 and np.abs(S["v_meas"]).max() < 0.03  # at rest on the floor


def test_wind_pushes_along_delta_and_is_resisted_by_friction():
    """F = k (Delta - v): at friction 0.01 a 1 m/s wind along +x slides a robot with held wheels along +x.

    Net force k Delta - mu m g = 2 - 0.46 N at rest, so x(1 s) is near (2 - 0.46) / 4.7 / 2 = 0.16 m
    (less as v grows: F falls with v); at friction 1 the wheels hold it (2 N < mu m g).
    """
    n = 1001
    wind = np.tile([1.0, 0.0], (n, 1))
    S = drive_wheels(
        RobotParams(), Physics(friction=0.01, disturbance="force", drag=2.0), np.zeros((n, 2)), T, disturbance=wind
    )
    assert 0.10 < S["x"][-1] < 0.17 and abs(S["y"][-1]) < 1e-3
    S = drive_wheels(RobotParams(), Physics(disturbance="force", drag=2.0), np.zeros((n, 2)), T, disturbance=wind)
    assert abs(S["x"][-1]) < 0.005


def test_runs_in_threads_equal_runs_in_turn():
    """The compiled loop releases the GIL; each run has its own MjData, so threads change no number."""
    from concurrent.futures import ThreadPoolExecutor

    s = circle(duration=1.0, disturbance=FLOOR)
    alone = {c: simulate_physics(s, c).series for c in CONTROLLERS}
    with ThreadPoolExecutor(3) as pool:
        together = dict(zip(CONTROLLERS, pool.map(lambda c: simulate_physics(s, c).series, CONTROLLERS)))
    for c in CONTROLLERS:
        for col in COLUMNS:
            assert np.array_equal(alone[c][col], together[c][col]), (c, col)
