"""The physics-robustness study of issue 10 (item 4): the built-in study, run, and its tables.

Runs ``wmr-adrc sweep physics-robustness`` (the study file
``src/wmr_adrc/batch/builtin/physics-robustness.toml``: friction x wind drag x circle and
paper-hermite x the paper's settings, the friction circle ``max_accel = mu g``, and that
with slip detection holding the observer's estimate, on the MuJoCo plant) through
:func:`wmr_adrc.batch.run_study`, then prints, as Markdown:

1. per (settings, path), the median rmse_after [m] of each controller and its lost runs;
2. FBADRC against FBTC on the same cells, per settings and friction: cells where FBADRC's
   rmse_after <= FBTC's, and cells where FBADRC lost the path (diverged or rmse_after >
   0.5 m) where FBTC held it; the issue's target, per settings, in the last lines.

Run: ``python examples/physics_robustness.py [--out DIR] [--workers N] [--resume]``
(figures: DIR/figures/heatmap-<path>-<settings>.png).
"""

from __future__ import annotations

import argparse

import numpy as np

from wmr_adrc.batch import load_study, run_study
from wmr_adrc.batch.summary import paired_comparison

LOST = 0.5  # rmse_after [m] beyond which a run has lost the path


def _fmt(x: float) -> str:
    return "-" if not np.isfinite(x) else f"{x:.3f}"


def main(argv: list[str] | None = None) -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--out", default="out/physics-robustness")
    ap.add_argument("--workers", type=int, default=None)
    ap.add_argument("--resume", action="store_true")
    a = ap.parse_args(argv)
    study = load_study("physics-robustness")
    res = run_study(study, a.out, workers=a.workers, resume=a.resume)
    t = res.table
    print(f"{study.n_runs} runs in {res.elapsed:.1f} s ({a.out})\n")
    ctrl = np.asarray(t.column("controller").to_pylist(), dtype=object)
    status = np.asarray(t.column("status").to_pylist(), dtype=object)
    rm = t.column("rmse_after").to_numpy(zero_copy_only=False).astype(float)
    held = (status == "ok") & (rm <= LOST)
    sets = np.asarray(t.column("settings").to_pylist(), dtype=object)
    path = np.asarray(t.column("path").to_pylist(), dtype=object)
    print("| settings | path | " + " | ".join(f"{c.upper()} median (lost)" for c in study.controllers) + " |")
    print("| --- | --- | " + " | ".join("---:" for _ in study.controllers) + " |")
    for s in dict.fromkeys(sets):
        for p in dict.fromkeys(path):
            cells = []
            for c in study.controllers:
                sel = (sets == s) & (path == p) & (ctrl == c)
                ok = sel & (status == "ok")
                cells.append(f"{_fmt(np.median(rm[ok]) if ok.any() else np.nan)} ({int(np.sum(sel & ~held))})")
            print(f"| {s} | {p} | " + " | ".join(cells) + " |")
    print(f"\nFBADRC against FBTC, paired (lost: diverged or rmse_after > {LOST} m):\n")
    print("| settings | friction | cells | FBADRC <= FBTC | FBADRC lost, FBTC held | FBTC lost |")
    print("| --- | ---: | ---: | ---: | ---: | ---: |")
    for r in paired_comparison(t, "fbadrc", "fbtc", by=("settings", "friction"), lost=LOST):
        print(
            f"| {r['settings']} | {r['friction']:g} | {r['cells']} | {r['a_le_b']} | {r['a_lost_b_held']} |"
            f" {r['b_lost']} |"
        )
    print()
    for r in paired_comparison(t, "fbadrc", "fbtc", by=("settings",), lost=LOST):
        share = r["a_le_b"] / r["cells"]
        verdict = "met" if r["a_lost_b_held"] == 0 and share >= 0.9 else "not met"
        print(
            f"{r['settings']}: FBADRC <= FBTC in {r['a_le_b']}/{r['cells']} cells ({100 * share:.0f} %; "
            f"{r['a_le_b_held']}/{r['b_held']} of those where FBTC held), lost where FBTC held in "
            f"{r['a_lost_b_held']}: target (0 and >= 90 % of the cells) {verdict}"
        )


if __name__ == "__main__":
    main()
