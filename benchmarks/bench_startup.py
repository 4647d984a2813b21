"""Start-up of a fresh process: with the compiled kernels cached, and with an empty numba cache.

What a user waits for before the first result: a new Python process imports wmr_adrc,
loads the ``paper-hermite`` scenario (no planning) and simulates it with the three
controllers (``--cli``: runs ``wmr-adrc run paper-hermite --controllers fbadrc`` instead,
the command of issue 21, figures and files included). Timed as whole processes (wall
clock from launch to exit, and the CPU time the process used, user + system, which a
shared machine's load disturbs less):

- ``warm``: the kernels load from numba's on-disk cache (every run after the first);
- ``cold``: an empty cache (``NUMBA_CACHE_DIR`` set to a new temporary directory for the
  child process only), so every kernel the run needs compiles: what the first
  ``make demo`` / ``make test`` on a fresh machine, or the first run after an upgrade
  or an edit of the package's sources, pays.

``--against PYTHON`` (repeatable) runs the same processes with another interpreter (e.g.
a baseline checkout's ``.venv/bin/python``), alternated with ours process by process in
one run, and prints the ratios ours / baseline (of the medians).

Usage: python benchmarks/bench_startup.py [--warm 5] [--cold 2] [--cli] [--against PYTHON ...]
[--repeats N] [--json PATH]
"""

from __future__ import annotations

import argparse
import os
import resource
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
#: ``wmr-adrc run paper-hermite --controllers fbadrc --out OUT`` (the CLI's main, as the script calls it)
CLI = (
    "import sys\n"
    "from wmr_adrc.cli.main import main\n"
    "sys.exit(main(['run', 'paper-hermite', '--controllers', 'fbadrc', '--out', sys.argv[1]]))\n"
)


def _cpu() -> float:
    r = resource.getrusage(resource.RUSAGE_CHILDREN)
    return r.ru_utime + r.ru_stime


def one_process(python: str, cache_dir: str | None, cli: bool = False) -> tuple[float, float]:
    """Wall and CPU time [s] of one fresh process (``cache_dir``: its NUMBA_CACHE_DIR)."""
    env = dict(os.environ)
    if cache_dir is not None:
        env["NUMBA_CACHE_DIR"] = cache_dir
    with tempfile.TemporaryDirectory(prefix="startup-out-") as out:
        cmd = [python, "-c", CLI, out] if cli else [python, "-c", SNIPPET]
        c0 = _cpu()
        t0 = time.perf_counter()
        subprocess.run(cmd, check=True, env=env, stdout=subprocess.DEVNULL)
        return time.perf_counter() - t0, _cpu() - c0


def timings(pythons: list[str], warm: int, cold: int, cli: bool) -> list[dict]:
    """Per interpreter: wall and CPU times of ``warm`` cached and ``cold`` empty-cache processes, alternated."""
    res = [{"warm": [], "cold": [], "cold_cpu": []} for _ in pythons]
    for py in pythons:
        one_process(py, None, cli)  # the user's cache, filled if it was not
    for _ in range(warm):
        for py, r in zip(pythons, res):
            r["warm"].append(one_process(py, None, cli)[0])
    for _ in range(cold):
        for py, r in zip(pythons, res):
            with tempfile.TemporaryDirectory(prefix="numba-cold-") as d:
                w, c = one_process(py, d, cli)
            r["cold"].append(w)
            r["cold_cpu"].append(c)
    return res


UNITS = {
    "warm_s": "s",
    "cold_s": "s",
    "cold_cpu_s": "s",
    "base_warm_s": "s",
    "base_cold_s": "s",
    "base_cold_cpu_s": "s",
    "ratio_warm": "x",
    "ratio_cold": "x",
    "ratio_cold_cpu": "x",
}


def _spread(xs: list[float], fmt: str) -> str:
    return f"{statistics.median(xs):{fmt}} s median ({min(xs):{fmt}}-{max(xs):{fmt}}, {len(xs)} processes)"


def measure(args) -> dict:
    """One run: median warm and cold process times (and each baseline's, with --against)."""
    bases = args.against or []
    load_before = os.getloadavg()[0]
    allt = timings([sys.executable, *bases], args.warm, args.cold, args.cli)
    ours = allt[0]
    res = {
        "warm_s": statistics.median(ours["warm"]),
        "cold_s": statistics.median(ours["cold"]),
        "cold_cpu_s": statistics.median(ours["cold_cpu"]),
    }
    what = "wmr-adrc run paper-hermite --controllers fbadrc" if args.cli else "paper-hermite, 3 controllers"
    print(f"{what}; load average before {load_before:.2f}")
    print(f"fresh process, kernels cached : {_spread(ours['warm'], '.3f')}")
    print(f"fresh process, empty cache    : {_spread(ours['cold'], '.2f')}; CPU {_spread(ours['cold_cpu'], '.2f')}")
    for i, (py, b) in enumerate(zip(bases, allt[1:])):
        key = "base" if i == 0 else f"base{i + 1}"
        bw, bc, bcpu = (statistics.median(b[k]) for k in ("warm", "cold", "cold_cpu"))
        rw, rc, rcpu = res["warm_s"] / bw, res["cold_s"] / bc, res["cold_cpu_s"] / bcpu
        if i == 0:
            res.update(base_warm_s=bw, base_cold_s=bc, base_cold_cpu_s=bcpu)
            res.update(ratio_warm=rw, ratio_cold=rc, ratio_cold_cpu=rcpu)
        print(f"baseline {key} ({py}):")
        print(f"    cached {_spread(b['warm'], '.3f')}")
        print(f"    empty cache {_spread(b['cold'], '.2f')}; CPU {_spread(b['cold_cpu'], '.2f')}")
        print(f"    ours / {key}: cached {rw:.2f}x, empty cache {rc:.2f}x (wall), {rcpu:.2f}x (CPU)")
    print(f"load average now {os.getloadavg()[0]:.2f}")
    return res


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--warm", type=int, default=5, help="fresh processes with the kernels cached")
    ap.add_argument("--cold", type=int, default=2, help="fresh processes with an empty numba cache")
    ap.add_argument(
        "--against", action="append", help="another interpreter to compare with (a baseline's python); repeatable"
    )
    ap.add_argument("--cli", action="store_true", help="time `wmr-adrc run paper-hermite --controllers fbadrc`")
    add_arguments(ap)
    a = ap.parse_args(argv)
    if a.warm < 1 or a.cold < 1:
        raise SystemExit("--warm and --cold: must be >= 1")
    run_and_save("bench_startup", measure, a, UNITS)
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
