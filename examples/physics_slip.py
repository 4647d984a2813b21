"""Open-loop slip physics of the MuJoCo robot (issue 10): scrub in turns, the traction threshold.

1. Wheels held at constant speeds (PI loop) for 2 s: measured v, w over the last second
   against (2)-(3) of the measured wheel speeds, for 3 cm and 1 cm wide wheels.
2. Straight cruise at 5 rad/s (0.5 m/s): peak |slip ratio| over the last second.
3. Acceleration from rest at friction 0.1 with ramp targets a t / r for 1 s: peak |slip
   ratio| once past 0.2 s, for a = 0.25 ... 4 m/s^2 (traction limit mu g = 0.98 m/s^2).

Run: ``python examples/physics_slip.py``.
"""

from __future__ import annotations

import numpy as np

from wmr_adrc.physics import drive_wheels
from wmr_adrc.robot.params import RobotParams
from wmr_adrc.settings.physics import Physics

T = 0.001


def main() -> None:
    rb = RobotParams()
    r, b = rb.wheel_radius, rb.half_track
    print("1. constant wheel speeds: measured / nominal - 1")
    for width in (0.03, 0.01):
        for wr, wl in ((6.0, 4.0), (5.5, 4.5)):
            S = drive_wheels(rb, Physics(wheel_width=width), np.tile([wr, wl], (2001, 1)), T)
            sel = slice(1000, None)
            mr, ml = S["omega_r_meas"][sel].mean(), S["omega_l_meas"][sel].mean()
            v, w = 0.5 * r * (mr + ml), 0.5 * r * (mr - ml) / b
            print(
                f"   width {width * 100:.0f} cm, wheels ({wr}, {wl}) rad/s: v {S['v_meas'][sel].mean() / v - 1:+.4f}"
                f"  w {S['w_meas'][sel].mean() / w - 1:+.4f}"
            )
    S = drive_wheels(rb, Physics(), np.tile([5.0, 5.0], (2001, 1)), T)
    peak = max(np.abs(S["slip_ratio_r"][1000:]).max(), np.abs(S["slip_ratio_l"][1000:]).max())
    print(f"2. straight cruise 0.5 m/s: peak |slip ratio| {peak:.4f}")
    print("3. acceleration from rest at friction 0.1: peak |slip ratio| after 0.2 s")
    t = np.arange(1001) * T
    for accel in (0.25, 0.5, 1.0, 2.0, 4.0):
        w = accel * t / r
        S = drive_wheels(rb, Physics(friction=0.1), np.column_stack([w, w]), T)
        print(f"   {accel:4.2f} m/s^2: {np.abs(S['slip_ratio_r'][t > 0.2]).max():.3f}")


if __name__ == "__main__":
    main()
