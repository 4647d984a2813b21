"""The planner's NLP caches: in memory (SolverCache) and compiled on disk (issue 12, cold start).

The disk tests use a deliberately small NLP structure (degree 3, 2 intervals, 2
collocation slots per interval, no obstacles, no limits) so that compiling it takes
about a second.
"""

from __future__ import annotations

import json
import pathlib
import subprocess
import sys

import numpy as np
import pytest

from wmr_adrc.planning import PlannerOptions, PlanningProblem, SolverCache, plan
from wmr_adrc.planning import compiled as disk
from wmr_adrc.planning.nlp import build, sizes, structure

SMALL = PlanningProblem(start=(0.0, 0.0, 0.0), goal=(2.0, 1.0, 0.5), duration=5.0, room=None, obstacles=())
SMALL_OPTIONS = PlannerOptions(degree=3, intervals=2, collocation_per_interval=1)
KEY = structure(SMALL, SMALL_OPTIONS, SMALL_OPTIONS.collocation_per_interval + 1)

pytestmark = pytest.mark.skipif(disk.shutil.which("cc") is None, reason="no C compiler")


@pytest.fixture(scope="module")
def compiled_dir(tmp_path_factory):
    d = tmp_path_factory.mktemp("planner-cache")
    assert disk.schedule(d, KEY, wait=True)
    return d


def test_sizes_match_the_built_nlp():
    nlp = build(KEY)
    want = sizes(KEY)
    assert nlp.solver.size1_in("x0") == want["x"]
    assert nlp.solver.size1_in("p") == want["p"]
    assert nlp.n_g == want["g"] and nlp.n_coef == want["n_coef"]


def test_memory_cache_is_lru():
    cache = SolverCache(size=1, directory=None)
    a = structure(SMALL, SMALL_OPTIONS, 2)
    b = structure(SMALL, SMALL_OPTIONS, 3)
    assert cache.get(a)[1] == "built" and cache.get(a)[1] == "memory"
    cache.get(b)
    assert b in cache and a not in cache and len(cache) == 1


def test_compiled_library_gives_the_same_plan(compiled_dir):
    """A fresh cache loads the compiled library (no build) and plans the same spline bit for bit."""
    ref_mem = plan(SMALL, SMALL_OPTIONS, cache=SolverCache(directory=None))
    ref_disk = plan(SMALL, SMALL_OPTIONS, cache=SolverCache(directory=compiled_dir, compile="never"))
    assert ref_mem.report.built and not ref_mem.report.loaded
    assert ref_disk.report.loaded and not ref_disk.report.built
    np.testing.assert_array_equal(ref_disk.coefficients, ref_mem.coefficients)
    assert ref_disk.report.status == "solved"


@pytest.mark.parametrize("damage", ["truncate", "flip", "record", "missing"])
def test_damaged_cache_is_rebuilt(compiled_dir, tmp_path, damage):
    """A corrupt, truncated, mislabelled or missing library is ignored: the NLP is rebuilt, the plan is right."""
    stem = disk.disk_key(KEY)
    for ext in ("so", "json"):
        (tmp_path / f"{stem}.{ext}").write_bytes((compiled_dir / f"{stem}.{ext}").read_bytes())
    lib = tmp_path / f"{stem}.so"
    if damage == "truncate":
        lib.write_bytes(lib.read_bytes()[:4096])
    elif damage == "flip":
        data = bytearray(lib.read_bytes())
        data[len(data) // 2] ^= 0xFF
        lib.write_bytes(bytes(data))
    elif damage == "record":
        (tmp_path / f"{stem}.json").write_text("{not json")
    else:
        lib.unlink()
    ref = plan(SMALL, SMALL_OPTIONS, cache=SolverCache(directory=tmp_path, compile="never"))
    assert ref.report.built and not ref.report.loaded and ref.report.status == "solved"
    good = plan(SMALL, SMALL_OPTIONS, cache=SolverCache(directory=None))
    np.testing.assert_array_equal(ref.coefficients, good.coefficients)


def test_published_library_loads_without_hashing(compiled_dir, monkeypatch):
    """An untouched published library is recognised by its identity (size, mtime, inode): no hash is computed."""

    def no_hash(path):
        raise AssertionError("hashed")

    monkeypatch.setattr(disk, "_sha256", no_hash)
    assert disk.load(compiled_dir, KEY, {"ipopt.print_level": 0, "print_time": 0, "ipopt.sb": "yes"}) is not None


def test_library_damaged_in_place_is_rebuilt(tmp_path):
    """A library overwritten where it lies (same inode, new mtime) fails the identity check, then the hash."""
    assert disk.schedule(tmp_path, KEY, wait=True)
    lib = tmp_path / f"{disk.disk_key(KEY)}.so"
    with open(lib, "r+b") as f:
        f.seek(lib.stat().st_size // 2)
        byte = f.read(1)
        f.seek(-1, 1)
        f.write(bytes([byte[0] ^ 0xFF]))
    assert disk.load(tmp_path, KEY, {"ipopt.print_level": 0, "print_time": 0, "ipopt.sb": "yes"}) is None
    ref = plan(SMALL, SMALL_OPTIONS, cache=SolverCache(directory=tmp_path, compile="never"))
    assert ref.report.built and not ref.report.loaded and ref.report.status == "solved"


def test_other_structure_is_not_loaded(compiled_dir):
    """The record names its structure: a library is never loaded for another one."""
    other = PlannerOptions(degree=3, intervals=2, collocation_per_interval=1, max_iter=299)
    ref = plan(SMALL, other, cache=SolverCache(directory=compiled_dir, compile="never"))
    assert ref.report.built and not ref.report.loaded


def test_concurrent_writers(tmp_path):
    """Two helpers compiling the same structure at once leave one valid library (lock + atomic rename)."""
    cmd = [sys.executable, "-m", "wmr_adrc.planning.compiled", str(tmp_path), disk.json.dumps(list(KEY), default=list)]
    procs = [subprocess.Popen(cmd) for _ in range(2)]
    codes = sorted(p.wait() for p in procs)
    assert codes[0] == 0  # at least one published (the other may have found the lock)
    assert disk.load(tmp_path, KEY, {"ipopt.print_level": 0, "print_time": 0, "ipopt.sb": "yes"}) is not None
    assert not list(tmp_path.glob("*.lock")) and not [p for p in tmp_path.iterdir() if p.name.startswith(".")]


def test_default_directory_respects_xdg(monkeypatch, tmp_path):
    monkeypatch.delenv("WMR_ADRC_CACHE_DIR", raising=False)
    monkeypatch.setenv("XDG_CACHE_HOME", str(tmp_path))
    assert disk.default_directory() == tmp_path / "wmr-adrc" / "planner"
    monkeypatch.setenv("WMR_ADRC_CACHE_DIR", "")
    assert disk.default_directory() is None
    import wmr_adrc

    pkg = pathlib.Path(wmr_adrc.__file__).resolve().parent
    monkeypatch.delenv("WMR_ADRC_CACHE_DIR")
    assert pkg not in disk.default_directory().resolve().parents


def test_large_source_is_compiled_at_o0(compiled_dir, tmp_path, monkeypatch):
    """C beyond O1_MAX_SOURCE is compiled with CFLAGS_LARGE (its record says so) and plans the same spline."""
    monkeypatch.setattr(disk, "O1_MAX_SOURCE", 0)
    assert disk.publish(tmp_path, KEY) is not None
    stem = disk.disk_key(KEY)
    assert json.loads((tmp_path / f"{stem}.json").read_text())["cflags"] == list(disk.CFLAGS_LARGE)
    assert json.loads((compiled_dir / f"{stem}.json").read_text())["cflags"] == list(disk.CFLAGS)
    assert disk.CFLAGS != disk.CFLAGS_LARGE
    low = plan(SMALL, SMALL_OPTIONS, cache=SolverCache(directory=tmp_path, compile="never"))
    high = plan(SMALL, SMALL_OPTIONS, cache=SolverCache(directory=compiled_dir, compile="never"))
    assert low.report.loaded and high.report.loaded
    np.testing.assert_array_equal(low.coefficients, high.coefficients)


def test_too_large_a_source_is_not_compiled_nor_queued_again(tmp_path, monkeypatch):
    """C beyond MAX_SOURCE: no library, a .skip mark, and schedule() queues it no more (the compiler's memory)."""
    monkeypatch.setattr(disk, "MAX_SOURCE", 1000)
    assert disk.publish(tmp_path, KEY) is None
    stem = disk.disk_key(KEY)
    assert (tmp_path / f"{stem}.skip").exists() and not (tmp_path / f"{stem}.so").exists()
    monkeypatch.setattr(disk, "_spawn", lambda cmd: pytest.fail("a helper was started"))
    assert disk.schedule(tmp_path, KEY) is False
    assert not (tmp_path / "queue").exists() or not list((tmp_path / "queue").glob("*.json"))
    ref = plan(SMALL, SMALL_OPTIONS, cache=SolverCache(directory=tmp_path, compile="background"))
    assert ref.report.built and not ref.report.loaded  # planned in memory, as without a disk cache
