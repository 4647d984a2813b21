"""Batch engine throughput: a Monte Carlo of the paper scenario, against the single-run simulator.

Usage::

    .venv/bin/python benchmarks/bench_batch.py --variants 10000 [--controller fbadrc] [--workers N]
                                               [--loop 200] [--duration 10]

Runs ``--variants`` random variants of the paper scenario (10 s at 1 kHz by default:
slip mu_t = mu_s = mu_w ~ U(0, 0.8), wind amplitude ~ U(0, 4) m/s on both axes, start
x, y ~ N(1, 0.2) m) with one controller through the whole study pipeline
(:func:`wmr_adrc.batch.run_study`: variant building, compiled kernel, metrics, Parquet
chunks), then the single-run simulator ``simulate(scenario, controller, record=False)``
looped in Python over the first ``--loop`` of the same variants, and prints controller
steps per second, wall time, peak memory (max RSS of this process) and the ratio.
``--repeats R`` runs it all R times (medians and spread); ``--json PATH`` writes them.
"""

from __future__ import annotations

import argparse
import os
import resource
import sys
import tempfile
import time

from results import add_arguments, run_and_save
from wmr_adrc.batch import run_study, study_from_table
from wmr_adrc.batch.engine import _run_packed
from wmr_adrc.batch.study import apply_overrides
from wmr_adrc.batch.variants import VariantBuilder
from wmr_adrc.scenario import scenario_from_dict
from wmr_adrc.simulation import simulate


def study_table(n: int, controller: str, duration: float, seed: int) -> dict:
    return {
        "name": "bench",
        "scenario": "paper",
        "controllers": [controller],
        "seed": seed,
        "samples": n,
        "set": {"duration": duration},
        "param": [
            {"name": "slip", "keys": ["slip.mu_t", "slip.mu_s", "slip.mu_w"], "uniform": [0.0, 0.8]},
            {"name": "wind", "keys": ["disturbance.x.amplitude", "disturbance.y.amplitude"], "uniform": [0.0, 4.0]},
            {"name": "x0", "key": "initial.x", "normal": [1.0, 0.2]},
            {"name": "y0", "key": "initial.y", "normal": [1.0, 0.2]},
        ],
    }


def _cpu(fn) -> float:
    t = time.thread_time()
    fn()
    return time.thread_time() - t


def peak_mb() -> float:
    return resource.getrusage(resource.RUSAGE_SELF).ru_maxrss / 1024.0


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--variants", type=int, default=10000)
    ap.add_argument("--controller", default="fbadrc", choices=("fbtc", "fsmc", "fbadrc"))
    ap.add_argument("--workers", type=int, default=None, help="threads (default: the cores available)")
    ap.add_argument("--loop", type=int, default=200, help="variants for the single-run Python loop")
    ap.add_argument("--duration", type=float, default=10.0, help="scenario duration [s] (paper: 10)")
    ap.add_argument("--seed", type=int, default=0)
    add_arguments(ap)
    runs = run_and_save("bench_batch", measure, ap.parse_args(argv), UNITS)
    return 0 if all(r["same_as_loop"] for r in runs) else 1


UNITS = {"wall_s": "s", "msteps_per_s": "M/s", "cores_busy": "cores", "peak_mb": "MB", "loop_ms_per_run": "ms",
         "ratio_loop": "x", "kernel_ms_per_run_one_core": "ms"}  # fmt: skip


def measure(args) -> dict:
    """One run of the benchmark; the numbers of the README table."""
    load0 = os.getloadavg()[0]
    study = study_from_table(study_table(args.variants, args.controller, args.duration, args.seed))
    steps = study.n_runs * scenario_from_dict(study.base).n_samples
    # warm-up: compile / load the cached kernels outside the timing
    warm = study_from_table(study_table(4, args.controller, 2.5, args.seed))
    with tempfile.TemporaryDirectory() as tmp:
        run_study(warm, os.path.join(tmp, "warm"), workers=args.workers, progress=False, figures=False)
        mem0 = peak_mb()
        t0, c0 = time.perf_counter(), time.process_time()
        res = run_study(study, os.path.join(tmp, "bench"), workers=args.workers, progress=None, figures=False)
        wall, cpu = time.perf_counter() - t0, time.process_time() - c0
    mem = peak_mb()
    status = res.table.column("status").to_pylist()
    ok = sum(s == "ok" for s in status)

    # the single-run simulator, looped in Python over the first variants of the same study
    n_loop = min(args.loop, study.n_variants)
    vals = study.variant_values(range(n_loop))
    scns = [scenario_from_dict(apply_overrides(study.base, study.overrides(v))) for v in vals]
    simulate(scns[0], args.controller, record=False)
    t1 = time.perf_counter()
    loop_metrics = [simulate(s, args.controller, record=False).metrics for s in scns]
    loop_wall = time.perf_counter() - t1
    per_run = loop_wall / n_loop
    rows = res.table.slice(0, n_loop).column("rmse_after").to_pylist()
    same = all(a == b["rmse_after"] for a, b in zip(rows, loop_metrics))

    # per core, free of the machine's other load: the compiled driver on 50 of the variants, one
    # thread, best of 5 (thread CPU time)
    b = VariantBuilder(study.base, study.base_dir, study.controllers)
    chunk = [(b.build(study.overrides(v)), 0) for v in study.variant_values(range(min(50, study.n_variants)))]
    best = min(_cpu(lambda: _run_packed(chunk)) for _ in range(5)) / len(chunk)
    build = _cpu(lambda: [b.build(study.overrides(v)) for v in vals[:50]]) / min(50, n_loop)

    workers = args.workers or len(os.sched_getaffinity(0))
    print(f"batch: {study.n_runs} runs x {steps // study.n_runs} controller steps ({args.controller}, "
          f"{args.duration:g} s at 1 kHz), {workers} threads, {ok} ok / {study.n_runs - ok} failed")  # fmt: skip
    print(f"  wall {wall:.2f} s   {steps / wall / 1e6:.2f} M controller steps/s   {study.n_runs / wall:.0f} runs/s")
    print(f"  CPU {cpu:.2f} s ({cpu / wall:.2f} cores busy; {steps / cpu / 1e6:.2f} M steps per CPU-second; "
          f"load average before: {load0:.2f})")  # fmt: skip
    print(f"  peak memory (max RSS) {mem:.0f} MB (after warm-up {mem0:.0f} MB)")
    print(f"simulate(record=False) looped in Python over {n_loop} of the same variants:")
    print(f"  {per_run * 1e3:.2f} ms/run   {steps / study.n_runs / per_run / 1e6:.2f} M controller steps/s   "
          f"(whole study: {per_run * study.n_runs:.1f} s)")  # fmt: skip
    print(f"per core (one thread, best of 5): kernel {best * 1e3:.3f} ms/run = "
          f"{steps / study.n_runs / best / 1e6:.2f} M controller steps/s, variant building {build * 1e3:.3f} ms; "
          f"on {workers} idle cores: ~{study.n_runs * (best + build) / workers:.1f} s")  # fmt: skip
    print(f"ratio batch / loop: {per_run * study.n_runs / wall:.1f}x   (same rmse_after bit for bit: {same})")
    return {"variants": args.variants, "runs": study.n_runs, "wall_s": wall, "msteps_per_s": steps / wall / 1e6,
            "cores_busy": cpu / wall, "peak_mb": mem, "loop_ms_per_run": per_run * 1e3,
            "ratio_loop": per_run * study.n_runs / wall, "kernel_ms_per_run_one_core": best * 1e3,
            "same_as_loop": same}  # fmt: skip


if __name__ == "__main__":
    sys.exit(main())
