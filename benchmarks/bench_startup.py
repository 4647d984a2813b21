"""Start-up of a fresh process: with the compiled kernels cached, and with an empty numba cache.

What a user waits for before the first result: a new Python process imports wmr_adrc,
loads the ``paper-hermite`` scenario (no planning) and simulates it with the three
controllers. Timed as whole processes (wall clock, from launch to exit):

- ``warm``: the kernels load from numba's on-disk cache (every run after the first);
- ``cold``: an empty cache (``NUMBA_CACHE_DIR`` set to a new temporary directory for the
  child process only), so every kernel the run needs compiles: what the first
  ``make demo`` / ``make test`` on a fresh machine, or the first run after an upgrade
  or an edit of the package's sources, pays.

``--against PYTHON`` runs the same processes with another interpreter (e.g. a baseline
checkout's ``.venv/bin/python``), alternated with ours in one run, and prints the ratios.

Usage: python benchmarks/bench_startup.py [--warm 5] [--cold 2] [--against PYTHON] [--repeats N] [--json PATH]
"""

from __future__ import annotations

import argparse
import os
import statistics
import subprocess
import sys
import tempfile
import time

from results import add_arguments, run_and_save

SNIPPET = (
    "from wmr_adrc.scenario import load_scenario\n"  # the submodules: a baseline before the front door has them
    "from wmr_adrc.simulation import simulate\n"
    "s = load_scenario('paper-hermite')\n"
    "for c in ('fbtc', 'fsmc', 'fbadrc'):\n"
    "    simulate(s, c)\n"
)


def one_process(python: str, cache_dir: str | None) -> float:
    """Wall time [s] of one fresh process running :data:`SNIPPET` (``cache_dir``: its NUMBA_CACHE_DIR)."""
    env = dict(os.environ)
    if cache_dir is not None:
        env["NUMBA_CACHE_DIR"] = cache_dir
    t0 = time.perf_counter()
    subprocess.run([python, "-c", SNIPPET], check=True, env=env, stdout=subprocess.DEVNULL)
    return time.perf_counter() - t0


def timings(python: str, warm: int, cold: int) -> dict:
    one_process(python, None)  # the user's cache, filled if it was not
    w = [one_process(python, None) for _ in range(warm)]
    c = []
    for _ in range(cold):
        with tempfile.TemporaryDirectory(prefix="numba-cold-") as d:
            c.append(one_process(python, d))
    return {"warm": w, "cold": c}


UNITS = {"warm_s": "s", "cold_s": "s", "base_warm_s": "s", "base_cold_s": "s", "ratio_warm": "x", "ratio_cold": "x"}


def measure(args) -> dict:
    """One run: median warm and cold process times (and the baseline's, with --against)."""
    ours = timings(sys.executable, args.warm, args.cold)
    res = {"warm_s": statistics.median(ours["warm"]), "cold_s": statistics.median(ours["cold"])}
    print(
        f"fresh process, kernels cached : {res['warm_s']:.3f} s median "
        f"({min(ours['warm']):.3f}-{max(ours['warm']):.3f}, {args.warm} processes)"
    )
    print(
        f"fresh process, empty cache    : {res['cold_s']:.2f} s median "
        f"({min(ours['cold']):.2f}-{max(ours['cold']):.2f}, {args.cold} processes)"
    )
    if args.against:
        base = timings(args.against, args.warm, args.cold)
        res["base_warm_s"] = statistics.median(base["warm"])
        res["base_cold_s"] = statistics.median(base["cold"])
        res["ratio_warm"] = res["warm_s"] / res["base_warm_s"]
        res["ratio_cold"] = res["cold_s"] / res["base_cold_s"]
        print(
            f"baseline ({args.against}): cached {res['base_warm_s']:.3f} s, empty cache {res['base_cold_s']:.2f} s; "
            f"ours / baseline: cached {res['ratio_warm']:.2f}x, empty cache {res['ratio_cold']:.2f}x"
        )
    print(f"load average now {os.getloadavg()[0]:.2f}")
    return res


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--warm", type=int, default=5, help="fresh processes with the kernels cached")
    ap.add_argument("--cold", type=int, default=2, help="fresh processes with an empty numba cache")
    ap.add_argument("--against", default=None, help="another interpreter to compare with (a baseline's python)")
    add_arguments(ap)
    a = ap.parse_args(argv)
    if a.warm < 1 or a.cold < 1:
        raise SystemExit("--warm and --cold: must be >= 1")
    run_and_save("bench_startup", measure, a, UNITS)
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
