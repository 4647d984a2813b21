"""``wmr-adrc sweep STUDY``: run a parameter study (Monte Carlo / grid), locally or on Dask."""

from __future__ import annotations

import time
from pathlib import Path

from wmr_adrc.errors import ConfigError


def add_parser(sub):
    p = sub.add_parser("sweep", help="run a parameter study (built-in name or study TOML file)")
    p.add_argument("study", help="built-in study (paper-robustness) or a study TOML file")
    p.add_argument("--out", help="output directory (default out/sweep-NAME)")
    p.add_argument("--engine", choices=("local", "dask"), default="local",
                   help="local threads (default) or a Dask distributed cluster")  # fmt: skip
    p.add_argument("--scheduler", help="address of an existing Dask scheduler (with --engine dask)")
    p.add_argument("--workers", type=int, help="local threads, or workers of a local Dask cluster (default: cores)")
    p.add_argument("--resume", action="store_true", help="complete an interrupted study in --out")
    p.add_argument("--no-figures", action="store_true", help="skip the summary figures")
    p.add_argument("--no-progress", action="store_true", help="no progress bar")
    p.add_argument("--max-runs", type=int, metavar="N",
                   help="refuse a study of more runs than this (default: the study's max_runs, else 1,000,000)")
    p.set_defaults(func=run)


def _duration(seconds: float) -> str:
    if seconds < 120:
        return f"{seconds:.1f} s"
    if seconds < 7200:
        return f"{seconds / 60:.1f} min"
    if seconds < 172800:
        return f"{seconds / 3600:.1f} h"
    return f"{seconds / 86400:.1f} days"


def estimate_wall_time(study, workers: int) -> float:
    """Seconds the study should take: one run of the base scenario per controller, timed here, x variants / workers.

    The second of two runs is timed (the first loads the compiled kernel). Variants that
    change the duration or rebuild the reference (a planned one) take longer or shorter.
    """
    from wmr_adrc.batch.study import base_scenario
    from wmr_adrc.simulation import simulate

    base = base_scenario(study.base, study.base_dir)
    per_variant = 0.0
    for c in study.controllers:
        simulate(base, c, record=False)
        t0 = time.perf_counter()
        simulate(base, c, record=False)
        per_variant += time.perf_counter() - t0
    return per_variant * study.n_variants / max(1, min(workers, study.n_chunks))


def run(args) -> int:
    import os

    from wmr_adrc.batch import load_study, run_study

    if args.max_runs is not None and args.max_runs < 1:
        raise ConfigError(f"--max-runs: must be >= 1, got {args.max_runs}")
    study = load_study(args.study, max_runs=args.max_runs)
    out = Path(args.out) if args.out else Path("out") / f"sweep-{study.name}"
    workers = args.workers or max(1, len(os.sched_getaffinity(0)) if hasattr(os, "sched_getaffinity") else 1)
    est = estimate_wall_time(study, workers)
    print(f"study {study.name}: {study.n_variants} variants x {len(study.controllers)} controllers = "
          f"{study.n_runs} runs; estimated wall time {_duration(est)} on {workers} worker(s)", flush=True)  # fmt: skip
    res = run_study(study, out, engine=args.engine, workers=args.workers, scheduler=args.scheduler,
                    resume=args.resume, progress=False if args.no_progress else None,
                    figures=not args.no_figures)  # fmt: skip
    rate = res.ran_runs / res.elapsed if res.elapsed > 0 else 0.0
    print(f"study {study.name}: {study.n_variants} variants x {len(study.controllers)} controllers = "
          f"{study.n_runs} runs; ran {res.ran_runs} in {res.elapsed:.1f} s ({rate:.0f} runs/s)")  # fmt: skip
    print(res.summary)
    print(f"wrote {out}/runs/*.parquet, summary.txt" + ("" if args.no_figures else ", figures/"))
    return 0
