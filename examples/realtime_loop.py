"""Drive the simulator's plant through the real-time API, sample by sample.

The loop a robot runs: read the pose, ``cmd = controller.update(t, pose)``, send
``cmd.v`` / ``cmd.w`` (a ROS Twist's linear.x / angular.z) or the wheel speeds, wait for
the next sample. Here the "robot" is the simulator's own compiled plant step
(:func:`wmr_adrc.simulation.kernel.rk4_step`, the uncertain kinematics (24) with the
dynamic extension (13)) and its sensor is the scenario's ``[sensor]`` model (noise,
delay, measurement period, as the simulator applies them), so the run must reproduce
:func:`wmr_adrc.simulate`.

Run: ``python examples/realtime_loop.py [scenario] [controller]`` (default: paper fbadrc).
"""

from __future__ import annotations

import sys

import numpy as np

from wmr_adrc.realtime import RealtimeController
from wmr_adrc.robot import cos_sin
from wmr_adrc.robot.signals import signal_value
from wmr_adrc.scenario import load_scenario
from wmr_adrc.simulation import kernel as K
from wmr_adrc.simulation import simulate
from wmr_adrc.simulation.setup import initial_condition, sensor_noise


def measured_sample(k: int, delay: int, period: int) -> int:
    """The sample whose pose the sensor delivers at sample k (the simulator's sensor model).

    A new measurement is taken every ``period`` samples and arrives ``delay`` samples
    later; it is used until the next one arrives; before the first arrival, sample 0's.
    """
    if k < delay:
        return 0
    return (k - delay) - (k - delay) % period


def realtime_loop(scenario, controller: str = "fbadrc", *, outliers: dict | None = None, **options) -> dict:
    """Run the scenario's closed loop through :class:`RealtimeController`; per-sample arrays.

    The measurement is the scenario's ``[sensor]`` model of the true pose (noise, delay,
    period), as in :func:`wmr_adrc.simulate`. ``outliers`` maps a sample index to a
    position ``(x, y)`` the sensor reports there instead (to try the innovation gate).
    ``options`` go to :class:`RealtimeController`.
    """
    ctl = RealtimeController(scenario, controller, **options)
    ic = initial_condition(scenario)
    x, y, th, v = ic.x, ic.y, ic.theta, ic.v
    ctl.reset((x, y, th), v)
    T, dt, n_sub, N = scenario.sample_time, scenario.dt, scenario.substeps, scenario.n_samples
    sensor = scenario.sensor
    delay = sensor.delay_samples
    period = max(1, round(sensor.measurement_period / T)) if sensor.measurement_period else 1
    noise = sensor_noise(scenario)
    taken = np.zeros((N, 3))  # what the sensor measured at each sample
    outliers = outliers or {}
    sl = scenario.slip
    sigx, sigy = scenario.disturbance_x.pack(), scenario.disturbance_y.pack()
    log = {k: np.zeros(N) for k in ("t", "x", "y", "theta", "v", "w", "omega_r", "omega_l", "saturated", "gated")}
    for k in range(N):
        t = k * T
        taken[k] = (x, y, th)
        if noise.shape[0]:
            taken[k] += noise[k]
        j = measured_sample(k, delay, period)
        pose = (float(taken[j, 0]), float(taken[j, 1]), float(taken[j, 2]))
        if k in outliers:
            pose = (*outliers[k], pose[2])
        cmd = ctl.update(t, pose)  # ---- the controller sample
        for name, val in (
            ("t", t),
            ("x", x),
            ("y", y),
            ("theta", th),
            ("v", cmd.v),
            ("w", cmd.w),
            ("omega_r", cmd.omega_r),
            ("omega_l", cmd.omega_l),
            ("saturated", cmd.saturated),
            ("gated", cmd.gated),
        ):
            log[name][k] = val
        if k == N - 1:
            break
        # ---- the "robot": the plant over one sample with the command held
        d0x, d0y = signal_value(sigx, t), signal_value(sigy, t)
        for j in range(n_sub):
            x, y, th, v, d0x, d0y = K.rk4_step(
                x,
                y,
                th,
                v,
                *cos_sin(th),  # the kernel's cos, sin of the heading (bit for bit)
                t + j * dt,
                dt,
                cmd.accel,
                cmd.w,
                sl.mu_t,
                sl.mu_s,
                sl.mu_w,
                sigx,
                sigy,
                d0x,
                d0y,
            )
    return log


def main(argv=None) -> float:
    args = sys.argv[1:] if argv is None else argv
    scenario = load_scenario(args[0] if args else "paper")
    controller = args[1] if len(args) > 1 else "fbadrc"
    log = realtime_loop(scenario, controller)
    ref = simulate(scenario, controller).series
    dev = max(float(np.max(np.abs(log[c] - ref[c]))) for c in ("x", "y", "theta", "v", "w", "omega_r", "omega_l"))
    print(
        f"{scenario.name} / {controller}: {len(log['t'])} samples through RealtimeController.update(); "
        f"max |difference| from simulate() = {dev:.3g}"
    )
    return dev


if __name__ == "__main__":
    main()
