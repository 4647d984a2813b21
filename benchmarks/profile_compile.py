"""What a cold start compiles: numba's compile events, per function and per specialisation.

Runs ``wmr-adrc run paper-hermite --controllers fbadrc --no-figures`` (or the CLI
arguments given) in this process with an empty numba cache (a new temporary
``NUMBA_CACHE_DIR``, set here before numba is imported) and listens to numba's
``numba:compile`` events. Each compile's CPU time (``time.process_time``: a shared
machine's load disturbs it less than the wall clock) is printed inclusive (with the
callees it compiled) and exclusive (without), largest exclusive first, with its
argument types: a function compiled once per literal constant shows as several rows.

Usage: python benchmarks/profile_compile.py [--top 25] [CLI ARGS ...]
(e.g. ``run paper-hermite --controllers fbtc,fsmc,fbadrc --no-figures``). Works with a
baseline checkout's interpreter too (its own ``wmr_adrc``).
"""

from __future__ import annotations

import argparse
import contextlib
import io
import os
import tempfile
import time


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--top", type=int, default=25, help="rows to print")
    ap.add_argument("cli", nargs=argparse.REMAINDER, help="wmr-adrc arguments (default: the paper-hermite run)")
    a = ap.parse_args(argv)
    with tempfile.TemporaryDirectory(prefix="numba-cold-") as cache, tempfile.TemporaryDirectory() as out:
        os.environ["NUMBA_CACHE_DIR"] = cache  # this process only, before numba is imported
        from numba.core import event

        cli = a.cli or ["run", "paper-hermite", "--controllers", "fbadrc", "--no-figures", "--out", out]
        rows: list[tuple[str, str, float, float]] = []
        stack: list[list] = []

        class Listener(event.Listener):
            def on_start(self, ev):
                d = ev.data["dispatcher"]
                stack.append([d.py_func.__qualname__, str(ev.data["args"]), time.process_time(), 0.0])

            def on_end(self, ev):
                name, args, t0, child = stack.pop()
                dt = time.process_time() - t0
                if stack:
                    stack[-1][3] += dt
                rows.append((name, args, dt, dt - child))

        event.register("numba:compile", Listener())
        from wmr_adrc.cli.main import main as wmr_main

        c0 = time.process_time()
        with contextlib.redirect_stdout(io.StringIO()):
            rc = wmr_main(cli)
        total = time.process_time() - c0
    rows.sort(key=lambda r: -r[3])
    print(f"wmr-adrc {' '.join(cli)}: exit {rc}")
    print(f"CPU {total:.2f} s in all; {len(rows)} compiles, {sum(r[3] for r in rows):.2f} s of them (exclusive)")
    print(f"{'excl s':>7} {'incl s':>7}  function  (argument types)")
    for name, args, inc, exc in rows[: a.top]:
        print(f"{exc:7.2f} {inc:7.2f}  {name}  {args if len(args) < 160 else args[:157] + '...'}")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
