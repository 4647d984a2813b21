"""Benchmark results as data: repeated runs, their medians and spread, the machine, the load, the date.

Every ``benchmarks/bench_*.py`` takes ``--repeats N`` (whole runs of the benchmark) and
``--json PATH``: each run returns a dict of named numbers, and :func:`save` writes, under
the benchmark's name in the JSON file at PATH (other benchmarks' entries kept)::

    {"bench_simulator": {
        "date": "2026-12-16T14:30:00+00:00", "argv": [...], "repeats": 3,
        "machine": {"platform": ..., "python": ..., "cpu_count": 2, "cpus_available": 2, "cpu_model": ...},
        "load_before": [1.2, 0.9, 0.8], "load_after": [...],   # os.getloadavg(): 1, 5, 15 min
        "metrics": {"kernel_ms": {"median": 1.24, "min": 1.2, "max": 1.3, "values": [...], "unit": "ms"}, ...}}}

``benchmarks/report.py`` turns that file into the README's benchmark table.
"""

from __future__ import annotations

import datetime
import json
import os
import platform
import statistics
import sys
from pathlib import Path


def cpu_model() -> str:
    """The CPU's model name (Linux ``/proc/cpuinfo``; else what :mod:`platform` knows)."""
    try:
        for line in Path("/proc/cpuinfo").read_text().splitlines():
            if line.lower().startswith("model name"):
                return line.split(":", 1)[1].strip()
    except OSError:
        pass
    return platform.processor() or platform.machine()


def machine() -> dict:
    """Where the numbers were measured."""
    avail = len(os.sched_getaffinity(0)) if hasattr(os, "sched_getaffinity") else os.cpu_count()
    return {
        "platform": platform.platform(),
        "python": platform.python_version(),
        "cpu_count": os.cpu_count(),
        "cpus_available": avail,
        "cpu_model": cpu_model(),
    }


def load() -> list[float]:
    """1, 5 and 15 minute load averages (empty where the OS has none)."""
    try:
        return [round(x, 2) for x in os.getloadavg()]
    except (AttributeError, OSError):
        return []


def summarise(runs: list[dict], units: dict | None = None) -> dict:
    """Per metric over the runs: median, min, max and the values (a metric missing from a run is skipped)."""
    names = list(dict.fromkeys(k for r in runs for k in r))
    out = {}
    for name in names:
        vals = [float(r[name]) for r in runs if r.get(name) is not None]
        if not vals:
            continue
        out[name] = {"median": statistics.median(vals), "min": min(vals), "max": max(vals), "values": vals}
        if units and name in units:
            out[name]["unit"] = units[name]
    return out


def repeat(fn, repeats: int, *args) -> tuple[list[dict], list[float], list[float]]:
    """``fn(*args)`` ``repeats`` times (each returns a dict of numbers); with the load before and after."""
    if repeats < 1:
        raise SystemExit(f"--repeats: must be >= 1, got {repeats}")
    before = load()
    runs = []
    for i in range(repeats):
        if repeats > 1:
            print(f"--- run {i + 1} of {repeats}", flush=True)
        runs.append(fn(*args))
    return runs, before, load()


def save(
    path: str | Path, benchmark: str, runs: list[dict], load_before, load_after, units: dict | None = None, argv=None
) -> dict:
    """Write the entry of ``benchmark`` into the JSON file ``path`` (atomically; other entries kept)."""
    path = Path(path)
    entry = {
        "date": datetime.datetime.now(datetime.UTC).isoformat(timespec="seconds"),
        "argv": list(sys.argv if argv is None else argv),
        "repeats": len(runs),
        "machine": machine(),
        "load_before": list(load_before),
        "load_after": list(load_after),
        "metrics": summarise(runs, units),
    }
    data = {}
    if path.exists():
        try:
            data = json.loads(path.read_text())
        except json.JSONDecodeError:
            data = {}
    data[benchmark] = entry
    path.parent.mkdir(parents=True, exist_ok=True)
    tmp = path.with_suffix(path.suffix + ".tmp")
    tmp.write_text(json.dumps(data, indent=1, allow_nan=False) + "\n")
    tmp.replace(path)
    return entry


def add_arguments(ap) -> None:
    """``--repeats`` and ``--json`` for a benchmark's argparse parser."""
    ap.add_argument("--repeats", type=int, default=1, help="whole runs of this benchmark (medians and spread)")
    ap.add_argument("--json", metavar="PATH", help="write the runs' medians and spread, machine, load and date here")


def run_and_save(name: str, fn, args, units: dict | None = None) -> list[dict]:
    """The benchmark's runs per ``args.repeats``; the JSON entry when ``args.json`` is given."""
    runs, before, after = repeat(fn, args.repeats, args)
    if args.json:
        save(args.json, name, runs, before, after, units)
        print(f"wrote {name} ({len(runs)} run(s)) to {args.json}")
    return runs
