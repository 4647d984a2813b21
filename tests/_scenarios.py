"""Small scenarios shared by the real-time, actuator and sensor tests."""

from wmr_adrc.scenario import load_scenario, scenario_from_dict


def paper(**sections):
    """The paper scenario (Hermite reference) with sections replaced (e.g. actuator={...}, duration=3.0).

    The Hermite variant keeps these mechanics tests free of planning and of its start
    speed (0.6 m/s whatever the duration).
    """
    d = load_scenario("paper-hermite").to_dict()
    d.update(sections)
    return scenario_from_dict(d)


def catchup(anti_windup=True, limited=True, **extra):
    """Straight reference at 0.5 m/s; the robot starts 1 m behind, 0.3 m aside, against a light wind.

    With max_wheel_speed = 8 rad/s (0.8 m/s) it must catch up at the limit for ~2 s.
    """
    d = {
        "name": "catchup",
        "duration": 12.0,
        "dt": 0.01,
        "sample_time": 0.01,
        "controllers": ["fbadrc"],
        "initial": {"x": -1.0, "y": 0.3, "theta_deg": 0.0, "v": 0.5},
        "reference": {"kind": "polynomial", "x": [0.0, 0.5], "y": [0.0]},
        "disturbance": {"x": {"offset": 0.1}, "y": {"offset": -0.1}},
        "gains": {"observer_bandwidth": 10.0},
        "metrics": {"after": 6.0},
    }
    if limited:
        d["actuator"] = {"max_wheel_speed": 8.0, "max_wheel_accel": 20.0, "anti_windup": anti_windup}
    d.update(extra)
    return scenario_from_dict(d)


def rest_to_rest(**extra):
    """x = 2 (3 s^2 - 2 s^3), y = 3 s^2 - 2 s^3, s = t / 10: starts and ends at rest (v = 0)."""
    c = [0.0, 0.0, 3e-2, -2e-3]
    d = {
        "name": "rest",
        "duration": 10.0,
        "dt": 0.01,
        "sample_time": 0.01,
        "reference": {"kind": "polynomial", "x": [2 * x for x in c], "y": c},
        "metrics": {"after": 2.0},
    }
    d.update(extra)
    return scenario_from_dict(d)
