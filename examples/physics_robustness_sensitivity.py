"""How the physics-robustness study's "traction-hold" result depends on its two settings.

Reruns the built-in study (``physics-robustness``) with only the traction-hold settings,
``max_accel = SCALE x mu`` and the slip threshold ``THRESHOLD`` [m/s], for each pair given,
and prints FBADRC against FBTC on the same cells (paired; lost: diverged or rmse_after >
0.5 m). Each pair is 120 runs of 10 s on the MuJoCo plant (~15 s on 2 cores).

Run: ``python examples/physics_robustness_sensitivity.py SCALE,THRESHOLD [...]``, e.g.
``6.867,0.05`` (the built-in's: 0.7 g, 0.05 m/s) ``9.81,0.05`` (the friction circle mu g).
"""

from __future__ import annotations

import copy
import shutil
import sys
import tempfile
import tomllib
from pathlib import Path

from wmr_adrc.batch import run_study, study_from_table
from wmr_adrc.batch.study import builtin_study_path
from wmr_adrc.batch.summary import paired_comparison


def main(argv: list[str]) -> None:
    path = builtin_study_path("physics-robustness")
    with open(path, "rb") as fh:
        d0 = tomllib.load(fh)
    for arg in argv:
        scale, thr = (float(x) for x in arg.split(","))
        d = copy.deepcopy(d0)
        d["param"][0]["scale"] = [1.0, scale]
        d["param"][3]["cases"] = {"traction-hold": {"actuator.slip_threshold": thr, "observer.hold_on_slip": True}}
        st = study_from_table(d, path.parent, str(path))
        out = Path(tempfile.mkdtemp(prefix="wmr-adrc-sensitivity-"))
        try:
            res = run_study(st, out / "study", figures=False)
        finally:
            shutil.rmtree(out, ignore_errors=True)
        (r,) = paired_comparison(res.table, "fbadrc", "fbtc", by=("settings",))
        print(
            f"max_accel {scale:.4g} mu, slip threshold {thr:g} m/s: FBADRC <= FBTC in {r['a_le_b']}/{r['cells']} "
            f"cells ({r['a_le_b_held']}/{r['b_held']} where FBTC held), lost where FBTC held in "
            f"{r['a_lost_b_held']} ({res.elapsed:.0f} s)",
            flush=True,
        )


if __name__ == "__main__":
    main(sys.argv[1:] or ["6.867,0.05"])
