"""Where the study pipeline's calling thread spends its CPU (issue 12), beside the kernels.

Runs ``bench_batch.py``'s Monte Carlo through :func:`wmr_adrc.batch.run_study` (local
engine, all cores) and prints, per variant, the calling thread's CPU time in each of its
phases (``build_chunk``: building and packing; ``chunk_table``: the rows; writing the
Parquet chunks; reading the table back), its whole CPU time, the process's CPU time and
the cores kept busy. Compare ``build_chunk`` here with ``profile_variants.py``'s
``build() whole`` (the same work alone on an idle core): the difference is what sharing
the cores with the kernel threads costs the builder.

``--pieces 0`` runs each chunk's kernels as one piece (the executor before its pieces).

Usage: python benchmarks/profile_pipeline.py [--variants 6000] [--pieces 0]
"""

from __future__ import annotations

import argparse
import collections
import tempfile
import time
from pathlib import Path

import wmr_adrc.batch.engine as engine
import wmr_adrc.batch.executors as executors
from bench_batch import study_table
from wmr_adrc.batch import run_study, study_from_table


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--variants", type=int, default=6000)
    ap.add_argument("--pieces", type=int, default=1, help="0: one piece per chunk")
    a = ap.parse_args(argv)
    if a.pieces == 0:
        executors.PIECE_STEPS = 10**15
    cpu: dict = collections.defaultdict(float)

    def timed(mod, name):
        fn = getattr(mod, name)

        def wrapper(*args, **kw):
            t = time.thread_time()
            try:
                return fn(*args, **kw)
            finally:
                cpu[name] += time.thread_time() - t

        setattr(mod, name, wrapper)

    for name in ("build_chunk", "chunk_table"):
        timed(executors, name)
    for name in ("write_chunk", "read_results"):
        timed(engine, name)
    n = a.variants
    with tempfile.TemporaryDirectory() as tmp:
        run_study(
            study_from_table(study_table(50, "fbadrc", 10.0, 0)), Path(tmp) / "warm", figures=False, progress=False
        )
        cpu.clear()
        t0, c0, p0 = time.perf_counter(), time.thread_time(), time.process_time()
        run_study(study_from_table(study_table(n, "fbadrc", 10.0, 0)), Path(tmp) / "run", figures=False, progress=False)
        wall, me, proc = time.perf_counter() - t0, time.thread_time() - c0, time.process_time() - p0
    print(
        f"{n} variants, {'one piece per chunk' if a.pieces == 0 else 'pieces'}: wall {wall:.2f} s, "
        f"{proc / wall:.2f} cores busy; CPU per variant (us):"
    )
    for name, s in cpu.items():
        print(f"  calling thread, {name:14s} {s / n * 1e6:7.1f}")
    print(f"  calling thread, all            {me / n * 1e6:7.1f}")
    print(f"  process (all threads)          {proc / n * 1e6:7.1f}")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
