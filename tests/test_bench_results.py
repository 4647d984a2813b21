"""The benchmark results pipeline: repeated runs -> JSON (medians, spread, machine, load, date) -> README table."""

import json
import statistics
import subprocess
import sys
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT / "benchmarks"))

import report  # noqa: E402
import results  # noqa: E402


def test_summarise_gives_median_and_spread():
    runs = [{"a": 3.0, "b": 1.0}, {"a": 1.0, "b": None}, {"a": 2.5}, {"a": 10.0, "c": 7}]
    s = results.summarise(runs, {"a": "ms"})
    assert s["a"] == {
        "median": statistics.median([3.0, 1.0, 2.5, 10.0]),
        "min": 1.0,
        "max": 10.0,
        "values": [3.0, 1.0, 2.5, 10.0],
        "unit": "ms",
    }
    assert s["b"]["values"] == [1.0] and s["c"]["median"] == 7.0


def test_save_keeps_the_other_benchmarks(tmp_path):
    p = tmp_path / "r" / "latest.json"
    results.save(p, "one", [{"x": 1.0}], [0.5, 0.4, 0.3], [0.6, 0.4, 0.3], argv=["one.py"])
    results.save(p, "two", [{"y": 2.0}, {"y": 4.0}], [], [], argv=["two.py", "--repeats", "2"])
    d = json.loads(p.read_text())
    assert set(d) == {"one", "two"} and d["two"]["repeats"] == 2 and d["two"]["metrics"]["y"]["median"] == 3.0
    m = d["one"]["machine"]
    assert {"platform", "python", "cpu_count", "cpus_available", "cpu_model"} <= set(m) and m["cpu_count"] >= 1
    assert d["one"]["load_before"] == [0.5, 0.4, 0.3] and d["one"]["date"].endswith("+00:00")


def _entry(metrics, repeats=3, argv=("bench_realtime.py", "--repeats", "3", "--json", "x.json")):
    return {
        "date": "2026-12-16T12:00:00+00:00",
        "argv": list(argv),
        "repeats": repeats,
        "machine": {"platform": "Linux", "python": "3.11", "cpu_count": 4, "cpus_available": 2, "cpu_model": "CPU"},
        "load_before": [0.1, 0.2, 0.3],
        "load_after": [0.4, 0.2, 0.3],
        "metrics": {k: {"median": v[0], "min": v[1], "max": v[2], "values": []} for k, v in metrics.items()},
    }


def test_report_table_and_readme_markers(tmp_path):
    res = {
        "bench_realtime": _entry(
            {"update_us": (2.04, 1.9, 2.4), "pyadrc_us": (3.9, 3.9, 4.6), "ratio_pyadrc": (1.9, 1.8, 2.0)}
        )
    }
    t = report.table(res)
    row = [line for line in t.splitlines() if "update()" in line][0]
    assert "`python benchmarks/bench_realtime.py --repeats 3`" in row  # the command as run, without --json
    assert "2.04 (1.9-2.4)" in row and "3.9 (3.9-4.6)" in row and "**1.9x** 1.8-2" in row
    assert "2 of 4 CPUs" in t and "0.1/0.2/0.3 before, 0.4/0.2/0.3 after" in t and "3 run(s)" in t
    readme = tmp_path / "README.md"
    readme.write_text(f"# x\nbefore\n{report.BEGIN}\nold table\n{report.END}\nafter\n")
    (tmp_path / "r.json").write_text(json.dumps(res))
    assert report.main([str(tmp_path / "r.json"), str(readme)]) == 0
    once = readme.read_text()
    assert "old table" not in once and once.startswith("# x\nbefore\n") and once.endswith(f"{report.END}\nafter\n")
    report.main([str(tmp_path / "r.json"), str(readme)])
    assert readme.read_text() == once  # idempotent
    readme.write_text("no markers")
    with pytest.raises(SystemExit, match="markers"):
        report.main([str(tmp_path / "r.json"), str(readme)])


def test_the_readme_has_the_markers():
    text = (ROOT / "README.md").read_text()
    assert text.count(report.BEGIN) == 1 and text.count(report.END) == 1


def test_a_tiny_benchmark_run_writes_the_file(tmp_path):
    pytest.importorskip("pyadrc")
    out = tmp_path / "latest.json"
    r = subprocess.run(
        [sys.executable, str(ROOT / "benchmarks" / "bench_realtime.py"), "200", "--repeats", "2", "--json", str(out)],
        capture_output=True,
        text=True,
        cwd=tmp_path,
    )
    assert r.returncode == 0, r.stderr
    e = json.loads(out.read_text())["bench_realtime"]
    assert e["repeats"] == 2 and len(e["metrics"]["update_us"]["values"]) == 2
    m = e["metrics"]["update_us"]
    assert m["min"] <= m["median"] <= m["max"] and m["median"] > 0
    assert "update()" in report.table({"bench_realtime": e})


def test_report_shows_no_host_path_and_writes_the_full_table(tmp_path):
    argv = ("/home/u/wt/benchmarks/bench_startup.py", "--repeats", "3", "--json", "/home/u/x.json")
    res = {
        "bench_startup": _entry(
            {
                "warm_s": (1.0, 0.9, 1.4),
                "cold_s": (15.0, 14.0, 15.2),
                "base_warm_s": (0.8, 0.8, 0.9),
                "base_cold_s": (6.7, 6.4, 7.5),
                "ratio_warm": (1.2, 1.0, 1.6),
                "ratio_cold": (2.2, 2.0, 2.3),
            },
            argv=(*argv, "--against", "/work/wt/base/.venv/bin/python"),
        ),
        "bench_realtime": _entry(
            {"update_us": (2.0, 1.9, 2.4)}, argv=("/root/b/bench_realtime.py", "--out", "/tmp/u/o")
        ),
    }
    t = report.table(res)
    assert "/home/" not in t and "/work/" not in t and "/root/" not in t and "/tmp/" not in t
    assert "`python benchmarks/bench_startup.py --repeats 3 --against BASE_PYTHON`" in t and "BASE_PYTHON` is" in t
    assert "`python benchmarks/bench_realtime.py --out o`" in t
    readme, details = tmp_path / "README.md", tmp_path / "docs" / "benchmarks.md"
    details.parent.mkdir()
    for f in (readme, details):
        f.write_text(f"{report.BEGIN}\n{report.END}\n")
    (tmp_path / "r.json").write_text(json.dumps(res))
    assert report.main([str(tmp_path / "r.json"), str(readme)]) == 0
    full = details.read_text()
    assert "15 (14-15.2)" in full and "empty numba cache (everything compiles)" in full  # the full rows
    assert "(everything compiles)" not in readme.read_text() and "15 (14-15.2)" in readme.read_text()
