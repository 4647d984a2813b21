"""The README's benchmark table, generated from a results file written by ``make bench``.

Usage: ``python benchmarks/report.py [RESULTS.json] [README.md] [--details DOCS.md]``
(defaults: ``benchmarks/results/latest.json``, ``README.md``, and ``docs/benchmarks.md``
beside the README when it exists). Replaces what stands between the marker comments
``<!-- bench-table:begin -->`` and ``<!-- bench-table:end -->`` in the README with the
headline table (medians, min-max over the repeated runs, median ratios against the
reference tools, the command of each benchmark as it was run, the machine, load averages
and date), and between the same markers in the details file with the full table (every
figure of every benchmark); ``--print`` only prints the headline table. A command is
shown without host paths: the baseline interpreter of ``--against`` is ``BASE_PYTHON``,
any other absolute path its file name.
"""

from __future__ import annotations

import argparse
import json
import shlex
from pathlib import Path

BEGIN, END = "<!-- bench-table:begin -->", "<!-- bench-table:end -->"
ROOT = Path(__file__).resolve().parents[1]


def _num(x: float) -> str:
    """3 significant digits, no exponent for the sizes met here."""
    if x == 0:
        return "0"
    if abs(x) >= 100:
        return f"{x:.0f}"
    return f"{x:.3g}"


def cell(entry: dict, name: str, scale: float = 1.0, unit: str | None = None) -> str:
    """``median unit (min-max)`` of one metric; ``n/a`` when it was not measured."""
    m = entry["metrics"].get(name)
    if m is None:
        return "n/a"
    u = unit if unit is not None else m.get("unit", "")
    u = "" if u in ("", "x") else f" {u}"
    med = _num(m["median"] * scale)
    if entry["repeats"] > 1 and m["min"] != m["max"]:
        return f"{med}{u} ({_num(m['min'] * scale)}-{_num(m['max'] * scale)})"
    return f"{med}{u}"


def ratio(entry: dict, name: str) -> str:
    """``**median x**`` of a per-run ratio, with its spread."""
    m = entry["metrics"].get(name)
    if m is None:
        return "n/a"
    spread = f" {_num(m['min'])}-{_num(m['max'])}" if entry["repeats"] > 1 and m["min"] != m["max"] else ""
    return f"**{_num(m['median'])}x**{spread}"


def _portable(arg: str, previous: str) -> str:
    """An argument as shown: no path of the machine it ran on."""
    if previous == "--against" or arg.startswith("--against="):
        return "--against=BASE_PYTHON" if arg.startswith("--against=") else "BASE_PYTHON"
    return Path(arg).name if arg.startswith(("/", "~")) else arg


def command(entry: dict) -> str:
    """The benchmark's command as it was run, without ``--json FILE`` and without host paths."""
    argv = list(entry.get("argv", []))
    argv = [a for i, a in enumerate(argv) if a != "--json" and (i == 0 or argv[i - 1] != "--json")]
    if argv:
        argv = ["benchmarks/" + Path(argv[0]).name] + [_portable(a, argv[i]) for i, a in enumerate(argv[1:])]
    return "`python " + shlex.join(argv) + "`"


ROWS = {
    "bench_simulator": lambda e: (
        "one paper run (10 s at 1 kHz), compiled kernel",
        f"kernel {cell(e, 'kernel_ms')}; `simulate()` with setup and recording {cell(e, 'simulate_ms')}; "
        f"fresh process start-up {cell(e, 'startup_s')}",
        f"python-control `input_output_response` {cell(e, 'python_control_ms')} ({ratio(e, 'ratio_python_control')}), "
        f"scipy `solve_ivp` {cell(e, 'scipy_ms')} ({ratio(e, 'ratio_scipy')})",
    ),
    "bench_startup": lambda e: (
        "fresh process: import, `paper-hermite`, simulate with the 3 controllers",
        f"kernels cached {cell(e, 'warm_s')}; empty numba cache (everything compiles) {cell(e, 'cold_s')}",
        f"baseline (`--against`): cached {cell(e, 'base_warm_s')} ({ratio(e, 'ratio_warm')}), empty cache "
        f"{cell(e, 'base_cold_s')} ({ratio(e, 'ratio_cold')})"
        if "base_cold_s" in e["metrics"]
        else "n/a (no `--against` baseline in this run)",
    ),
    "bench_planner": lambda e: (
        "planning the paper problem",
        f"{cell(e, 'ours_ms')} (first plan in a process {cell(e, 'ours_cold_s')}; in a fresh process, compiled NLP "
        f"on disk, {cell(e, 'fresh_plan_ms')} of plan time), worst penetration on the 1 ms grid "
        f"{cell(e, 'ours_penetration_m')}; doors of 0.5 m and 0.42 m: {cell(e, 'door_0.5_warm_s')} and "
        f"{cell(e, 'door_0.42_warm_s')} warm, {cell(e, 'door_0.5_fresh_s')} and {cell(e, 'door_0.42_fresh_s')} in a "
        "fresh process",
        f"python-control `flatsys.point_to_point` {cell(e, 'python_control_s')} ({ratio(e, 'ratio_python_control')}),"
        f" worst penetration {cell(e, 'python_control_penetration_m')}",
    ),
    "bench_batch": lambda e: (
        f"Monte Carlo, {int(e['metrics']['variants']['median']):,} paper runs, FBADRC, metrics only"
        if "variants" in e["metrics"]
        else "Monte Carlo, metrics only",
        f"{cell(e, 'wall_s')}, {cell(e, 'msteps_per_s', unit='M controller steps/s')}, "
        f"{cell(e, 'cores_busy', unit='cores busy')}, peak memory {cell(e, 'peak_mb')}",
        f"`simulate()` looped in Python: {cell(e, 'loop_ms_per_run')}/run ({ratio(e, 'ratio_loop')}); "
        f"hand-fused kernel of the same loop: time {ratio(e, 'ratio_fused')} of the pipeline's, "
        f"CPU {ratio(e, 'ratio_fused_cpu')}",
    ),
    "bench_realtime": lambda e: (
        "real-time `update()` (both channels, decoupling, limits)",
        f"{cell(e, 'update_us')} median per call",
        f"pyadrc `StateSpace`, one channel: {cell(e, 'pyadrc_us')} ({ratio(e, 'ratio_pyadrc')})",
    ),
    "bench_physics": lambda e: (
        "MuJoCo plant: one simulated second of the closed loop (1 ms steps)",
        f"{cell(e, 'loop_ms_per_sim_s')} wall time",
        f"1000 bare `mj_step` calls from Python: {cell(e, 'bare_ms_per_1000')} (loop / bare {ratio(e, 'ratio_bare')}, "
        "target <= 2)",
    ),
}


#: the README's rows: the headline figure of each benchmark and its ratio against the reference
HEADLINE = {
    "bench_simulator": lambda e: (
        "one paper run (10 s at 1 kHz)",
        f"compiled kernel {cell(e, 'kernel_ms')}; `simulate()` {cell(e, 'simulate_ms')}",
        f"python-control `input_output_response` {cell(e, 'python_control_ms')}, {ratio(e, 'ratio_python_control')} "
        f"slower; scipy `solve_ivp` {cell(e, 'scipy_ms')}, {ratio(e, 'ratio_scipy')} slower",
    ),
    "bench_startup": lambda e: (
        "fresh process: import, `paper-hermite`, 3 controllers",
        f"kernels cached {cell(e, 'warm_s')}; empty numba cache {cell(e, 'cold_s')}",
        f"baseline checkout (`--against`): cached {cell(e, 'base_warm_s')} (this / baseline {ratio(e, 'ratio_warm')}); "
        f"empty cache {cell(e, 'base_cold_s')} (this / baseline {ratio(e, 'ratio_cold')})"
        if "base_cold_s" in e["metrics"]
        else "n/a (no `--against` baseline in this run)",
    ),
    "bench_planner": lambda e: (
        "planning the paper problem",
        f"{cell(e, 'ours_ms')}; in a fresh process {cell(e, 'fresh_plan_ms')}; worst penetration "
        f"{cell(e, 'ours_penetration_m')}",
        f"python-control `flatsys.point_to_point` {cell(e, 'python_control_s')}, {ratio(e, 'ratio_python_control')} "
        f"slower, worst penetration {cell(e, 'python_control_penetration_m')}",
    ),
    "bench_batch": lambda e: (
        f"Monte Carlo, {int(e['metrics']['variants']['median']):,} paper runs, FBADRC"
        if "variants" in e["metrics"]
        else "Monte Carlo, metrics only",
        f"{cell(e, 'wall_s')}, {cell(e, 'msteps_per_s', unit='M controller steps/s')}",
        f"`simulate()` looped in Python {cell(e, 'loop_ms_per_run')}/run, {ratio(e, 'ratio_loop')} slower; a hand-fused"
        f" kernel of the same loop: time hand-fused / this {ratio(e, 'ratio_fused')}",
    ),
    "bench_realtime": ROWS["bench_realtime"],
    "bench_physics": lambda e: (
        "MuJoCo plant: one simulated second (1 ms steps)",
        f"{cell(e, 'loop_ms_per_sim_s')}",
        f"1000 bare `mj_step` calls from Python {cell(e, 'bare_ms_per_1000')} (this / bare {ratio(e, 'ratio_bare')})",
    ),
}


def table(results: dict, rows: dict | None = None) -> str:
    """The markdown table (``rows``: default the README's :data:`HEADLINE`) and where and when it was measured."""
    rows = HEADLINE if rows is None else rows
    lines = [
        "| benchmark | command | wmr-adrc: median (min-max of the runs) | reference tool (median ratio) |",
        "|---|---|---|---|",
    ]
    machines, notes = [], []
    for name, row in rows.items():
        e = results.get(name)
        if e is None:
            continue
        what, ours, theirs = row(e)
        lines.append(f"| {what} | {command(e)} | {ours} | {theirs} |")
        m = e["machine"]
        machines.append(
            f"{m['cpu_model']}, {m['cpus_available']} of {m['cpu_count']} CPUs, {m['platform']}, Python {m['python']}"
        )
        lb = "/".join(f"{x:g}" for x in e["load_before"]) or "n/a"
        la = "/".join(f"{x:g}" for x in e["load_after"]) or "n/a"
        date = e["date"][:16].replace("T", " ") + " UTC" if e["date"].endswith("+00:00") else e["date"]
        notes.append(f"`{name}` {date}, {e['repeats']} run(s), load average (1/5/15 min) {lb} before, {la} after")
    if len(lines) == 2:
        raise SystemExit("report.py: the results file has none of the benchmarks " + ", ".join(ROWS))
    where = "; ".join(dict.fromkeys(machines))
    out = [
        *lines,
        "",
        f"Medians of the runs (min-max of the runs; ratios per run). Measured on {where}. " + "; ".join(notes) + ".",
        "Generated by `python benchmarks/report.py` from `benchmarks/results/latest.json` (written by `make bench`)"
        + (
            "; `BASE_PYTHON` is the baseline checkout's interpreter (`make bench BENCH_BASE_PYTHON=...`)."
            if any("BASE_PYTHON" in line for line in lines)
            else "."
        ),
    ]
    return "\n".join(out)


def replace_between(text: str, new: str) -> str:
    """``text`` with what stands between the markers replaced by ``new`` (markers kept)."""
    i, j = text.find(BEGIN), text.find(END)
    if i < 0 or j < i:
        raise SystemExit(f"report.py: the README has no {BEGIN} ... {END} markers")
    return text[: i + len(BEGIN)] + "\n" + new + "\n" + text[j:]


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("results", nargs="?", default=str(ROOT / "benchmarks" / "results" / "latest.json"))
    ap.add_argument("readme", nargs="?", default=str(ROOT / "README.md"))
    ap.add_argument("--details", default=None, help="the full table's file (default: docs/benchmarks.md beside README)")
    ap.add_argument("--print", action="store_true", help="print the table, change nothing")
    args = ap.parse_args(argv)
    try:
        results = json.loads(Path(args.results).read_text())
    except (OSError, json.JSONDecodeError) as exc:
        raise SystemExit(f"report.py: cannot read {args.results}: {exc}") from None
    t = table(results)
    if args.print:
        print(t)
        return 0
    readme = Path(args.readme)
    readme.write_text(replace_between(readme.read_text(), t))
    print(f"wrote the benchmark table of {args.results} into {readme}")
    details = Path(args.details) if args.details else readme.parent / "docs" / "benchmarks.md"
    if args.details or details.exists():
        details.write_text(replace_between(details.read_text(), table(results, ROWS)))
        print(f"wrote the full benchmark table into {details}")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
