"""Speed of the MuJoCo closed loop (issue 10 item 5), against bare ``mj_step`` in the same run.

Measures, per repeat:

- ``loop_s_per_sim_s``: ``wall_s`` of :func:`wmr_adrc.physics.simulate_physics` (the
  compiled loop alone: controller sample, wheel PI, disturbance, recording, one
  ``mj_step`` per millisecond) divided by the simulated duration;
- ``bare_s_per_1000``: 1000 ``mujoco.mj_step(m, d)`` calls in a tight Python loop on the
  model loaded from the ``robot.xml`` that run wrote, the robot rolling at 0.6 m/s.

and prints the medians over the repeats with their spread (min - max) and the ratio of
the medians (target: <= 2). Scenario: ``paper-hermite`` started on its reference, no slip,
no disturbance, FBADRC (``--controller`` to change), 1 ms control and physics steps.

Run: ``python benchmarks/bench_physics.py [--samples 7] [--repeats 3] [--controller fbadrc] [--json PATH]``.
"""

from __future__ import annotations

import argparse
import sys
import tempfile
import time
from pathlib import Path

import numpy as np

from results import add_arguments, run_and_save


def bare_steps(xml_path: Path, n: int = 1000) -> float:
    """Seconds for ``n`` bare ``mj_step`` calls from Python, the robot settled and rolling."""
    import mujoco

    m = mujoco.MjModel.from_xml_path(str(xml_path))
    d = mujoco.MjData(m)
    mujoco.mj_step(m, d, nstep=300)  # settle on the floor
    d.qvel[0] = 0.6
    jr, jl = m.joint("wheel_r"), m.joint("wheel_l")
    d.qvel[m.jnt_dofadr[jr.id]] = d.qvel[m.jnt_dofadr[jl.id]] = 6.0
    step = mujoco.mj_step
    t0 = time.perf_counter()
    for _ in range(n):
        step(m, d)
    return time.perf_counter() - t0


UNITS = {"loop_ms_per_sim_s": "ms", "bare_ms_per_1000": "ms", "ratio_bare": "x"}


def measure(a) -> dict:
    """One run: the loop's wall time per simulated second and 1000 bare mj_step, each the median of ``--samples``."""
    from wmr_adrc.physics import simulate_physics
    from wmr_adrc.scenario import load_scenario, scenario_from_dict

    d = load_scenario("paper-hermite").to_dict()
    d.update(
        initial={},
        slip={"mu_t": 0.0, "mu_s": 0.0, "mu_w": 0.0},
        disturbance={"x": {"offset": 0.0}, "y": {"offset": 0.0}},
    )
    d["gains"]["smc_boundary"] = 0.3
    scenario = scenario_from_dict(d)
    loop, bare = [], []
    with tempfile.TemporaryDirectory() as tmp:
        simulate_physics(scenario, a.controller, out_dir=tmp)  # compile, write robot.xml
        xml = Path(tmp) / "robot.xml"
        bare_steps(xml, 1000)  # warm up
        for _ in range(a.samples):
            res = simulate_physics(scenario, a.controller)
            loop.append(res.metrics["wall_s"] / scenario.duration)
            bare.append(bare_steps(xml, 1000))
    lm, bm = float(np.median(loop)), float(np.median(bare))
    print(f"physics loop, one simulated second : {lm * 1e3:8.2f} ms  ({min(loop) * 1e3:.2f} - {max(loop) * 1e3:.2f})")
    print(f"1000 bare mj_step from Python      : {bm * 1e3:8.2f} ms  ({min(bare) * 1e3:.2f} - {max(bare) * 1e3:.2f})")
    print(f"ratio (target <= 2)                : {lm / bm:8.3f}   medians of {a.samples} samples")
    return {"loop_ms_per_sim_s": lm * 1e3, "bare_ms_per_1000": bm * 1e3, "ratio_bare": lm / bm}


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--samples", type=int, default=7, help="timed loops (and bare-step loops) per run")
    ap.add_argument("--controller", default="fbadrc", choices=("fbtc", "fsmc", "fbadrc"))
    add_arguments(ap)
    runs = run_and_save("bench_physics", measure, ap.parse_args(argv), UNITS)
    return 0 if all(r["ratio_bare"] > 0 for r in runs) else 1


if __name__ == "__main__":
    sys.exit(main())
