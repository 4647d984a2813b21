"""A TurtleBot-sized robot on a 1 m circle at 0.15 m/s through RealtimeController, as a new user writes it.

r = 0.033 m, wheel_separation 0.16 m (half_track 0.08), wheel limit 6.67 rad/s; the
"robot" is a unicycle moved exactly along its arc with the command held between calls.
Each line is one way of getting the loop wrong or right: the controller's default
``sample_time`` (1 ms) driven at 50 or 100 Hz, the right one (20 ms at 50 Hz), and an
epoch clock with and without ``reset(..., t0=)``. Prints what happened over 20 s
(docs/realtime.md, "Mistakes this refuses").

Run: ``python examples/turtlebot_loop.py``.
"""

from __future__ import annotations

import math

import wmr_adrc as w
from wmr_adrc.realtime import RealtimeController

EPOCH = 1.77e9


def turtlebot_settings(sample_time: float | None = None) -> w.ControllerSettings:
    ref = w.Circle(center=(0.0, 1.0), radius=1.0, speed=0.15, start_angle=-math.pi / 2, duration=20.0)
    extra = {} if sample_time is None else {"sample_time": sample_time}
    return w.ControllerSettings(
        reference=ref,
        robot=w.Robot(wheel_radius=0.033, half_track=0.08),
        actuator=w.Actuator(max_wheel_speed=6.67),
        **extra,
    )


def run(sample_time=None, rate=50.0, policy="raise", t0=0.0, pass_t0=True, duration=20.0) -> str:
    """One 20 s loop at ``rate`` [Hz]; a line saying how it ended."""
    ctl = RealtimeController(turtlebot_settings(sample_time), "fbadrc", on_bad_input=policy)
    x, y, th = 0.0, 0.0, 0.0
    if pass_t0:
        ctl.reset((x, y, th), 0.15, t0=t0)
    else:
        ctl.reset((x, y, th), 0.15)
    dt = 1.0 / rate
    off, worst = 0, 0.0
    for k in range(int(round(duration * rate)) + 1):
        t = t0 + k * dt
        try:
            c = ctl.update(t, (x, y, th))
        except w.WmrAdrcError as e:
            return f"refused at call {k}: {type(e).__name__}: {e}"
        off += c.off_rate
        xd, yd = ctl.reference(t)[:2]  # the reference at this call (t - t0), on the caller's clock
        err = math.hypot(x - xd, y - yd)
        worst = max(worst, err) if k * dt >= 2.0 else worst
        v, om = c.v, c.w
        if abs(om) > 1e-12:  # exactly along the arc
            x += v / om * (math.sin(th + om * dt) - math.sin(th))
            y -= v / om * (math.cos(th + om * dt) - math.cos(th))
        else:
            x += v * dt * math.cos(th)
            y += v * dt * math.sin(th)
        th += om * dt
    stop = ", stopped (stop ramp)" if c.stopping else ""
    return (
        f"ran {k + 1} calls, {off} off_rate, off the path by {err:.4f} m at 20 s, at most {worst:.4f} m after 2 s{stop}"
    )


def main() -> None:
    cases = [
        ("sample_time 1 ms (default) at 50 Hz, raise", {}),
        ("sample_time 1 ms (default) at 100 Hz, raise", {"rate": 100.0}),
        ("sample_time 1 ms (default) at 50 Hz, hold", {"policy": "hold"}),
        ("sample_time 20 ms at 50 Hz", {"sample_time": 0.02}),
        ("sample_time 20 ms, epoch clock, no t0", {"sample_time": 0.02, "t0": EPOCH, "pass_t0": False}),
        ("sample_time 20 ms, epoch clock, reset(..., t0=)", {"sample_time": 0.02, "t0": EPOCH}),
    ]
    for label, kw in cases:
        print(f"{label}: {run(**kw)}")


if __name__ == "__main__":
    main()
