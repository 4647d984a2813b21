"""The background compile helpers of the planner's NLPs are bounded (issue 21): one at a time, an opt-out.

No C is compiled here: the helper's start (``compiled._spawn``) and its work
(``compiled.publish``) are replaced by recorders; tests/test_planner_cache.py compiles
for real.
"""

from __future__ import annotations

import os
import subprocess
import sys

import pytest

from wmr_adrc.errors import ConfigError
from wmr_adrc.planning import PlannerOptions, PlanningProblem, SolverCache
from wmr_adrc.planning import compiled as disk
from wmr_adrc.planning.nlp import structure

pytest.importorskip("casadi")

SMALL = PlanningProblem(start=(0.0, 0.0, 0.0), goal=(2.0, 1.0, 0.5), duration=5.0, room=None, obstacles=())
KEYS = [structure(SMALL, PlannerOptions(degree=3, intervals=n, collocation_per_interval=1), 2) for n in (2, 3, 4)]


@pytest.fixture
def helpers(monkeypatch):
    """The helpers started (their command lines); each "runs" as a live process (this one) until told."""
    started: list[list[str]] = []

    def spawn(cmd):
        started.append(cmd)
        return os.getpid()  # alive: the slot stays held by "the helper"

    monkeypatch.setattr(disk, "_spawn", spawn)
    monkeypatch.setattr(disk.shutil, "which", lambda name: "/usr/bin/" + name)  # a C compiler "exists"
    monkeypatch.setattr(disk, "_noticed", False)
    monkeypatch.delenv("WMR_ADRC_COMPILE", raising=False)
    return started


def _dead_pid() -> int:
    p = subprocess.Popen([sys.executable, "-c", "pass"])
    p.wait()
    return p.pid


def test_structures_met_at_once_start_one_helper(tmp_path, helpers, capsys):
    assert all(disk.schedule(tmp_path, key) for key in KEYS)
    assert len(helpers) == 1  # one helper; the other structures wait in the queue for it
    assert helpers[0][-1] == str(tmp_path)  # it drains the directory's queue
    assert sorted(p.stem for p in disk._queued(tmp_path)) == sorted(disk.disk_key(k) for k in KEYS)
    assert disk._slot_holder(tmp_path) == os.getpid()  # the slot was handed to the helper started
    err = capsys.readouterr().err
    assert err == disk.NOTICE + "\n"  # one line, once per process
    assert "WMR_ADRC_COMPILE=0" in err


def test_a_second_process_queues_behind_the_running_helper(tmp_path, helpers):
    other = subprocess.Popen([sys.executable, "-c", "import time; time.sleep(30)"])
    try:
        (tmp_path / disk._SLOT).write_text(str(other.pid))  # a helper of another process is compiling
        assert disk.schedule(tmp_path, KEYS[0])
        assert helpers == [] and len(disk._queued(tmp_path)) == 1
        assert disk.drain(tmp_path, KEYS[0]) == disk._BUSY  # compile="wait" waits for it
    finally:
        other.kill()
        other.wait()


def test_a_dead_helpers_slot_is_taken_over(tmp_path, helpers):
    (tmp_path / disk._SLOT).write_text(str(_dead_pid()))
    assert disk.schedule(tmp_path, KEYS[0])
    assert len(helpers) == 1 and disk._slot_holder(tmp_path) == os.getpid()


@pytest.mark.parametrize("value", ["0", " 0 "])
def test_opt_out_starts_no_helper(tmp_path, helpers, monkeypatch, capsys, value):
    monkeypatch.setenv("WMR_ADRC_COMPILE", value)
    assert not disk.schedule(tmp_path, KEYS[0])
    assert not disk.schedule(tmp_path, KEYS[0], wait=True)
    cache = SolverCache(directory=tmp_path, compile="background")
    _, source = cache.get(KEYS[0])
    assert source == "built"  # planning goes on, built in memory
    assert helpers == [] and not (tmp_path / disk._QUEUE).exists() and not (tmp_path / disk._SLOT).exists()
    assert capsys.readouterr().err == ""


def test_compile_setting_must_be_0_or_1(tmp_path, helpers, monkeypatch):
    monkeypatch.setenv("WMR_ADRC_COMPILE", "off")
    with pytest.raises(ConfigError, match=r"^WMR_ADRC_COMPILE: must be 0 \(no background compiling\) or 1, got 'off'$"):
        disk.schedule(tmp_path, KEYS[0])
    monkeypatch.setenv("WMR_ADRC_COMPILE", "1")
    assert disk.schedule(tmp_path, KEYS[0]) and len(helpers) == 1


def test_the_helper_compiles_the_queue_one_at_a_time(tmp_path, helpers, monkeypatch):
    """The helper holds the slot through every structure, oldest first, including one queued meanwhile."""
    done = []

    def publish(directory, key):
        done.append((key, disk._slot_holder(directory)))
        if len(done) == 1:  # another process meets a new structure while this one compiles
            assert disk.schedule(directory, KEYS[2])
        return directory / "x.so"

    monkeypatch.setattr(disk, "publish", publish)
    for i, key in enumerate(KEYS[:2]):
        assert disk.schedule(tmp_path, key)
        os.utime(tmp_path / disk._QUEUE / f"{disk.disk_key(key)}.json", ns=(i * 10**9, i * 10**9))  # queued in turn
    assert len(helpers) == 1  # the slot is handed to "this process" (the helper)
    assert disk.drain(tmp_path) == 0
    assert [k for k, _ in done] == KEYS  # in the order queued
    assert all(holder == os.getpid() for _, holder in done)  # the slot held while compiling each
    assert len(helpers) == 1  # none started beside it
    assert disk._queued(tmp_path) == [] and not (tmp_path / disk._SLOT).exists()


def test_a_structure_that_fails_does_not_stop_the_queue(tmp_path, helpers, monkeypatch):
    done = []

    def publish(directory, key):
        done.append(key)
        if key == KEYS[0]:
            raise RuntimeError("cc: out of memory")
        return directory / "x.so"

    monkeypatch.setattr(disk, "publish", publish)
    for key in KEYS[:2]:
        assert disk.schedule(tmp_path, key)
    os.utime(tmp_path / disk._QUEUE / f"{disk.disk_key(KEYS[0])}.json", ns=(0, 0))  # the failing one first
    assert disk.drain(tmp_path) == 0
    assert done == KEYS[:2] and disk._queued(tmp_path) == []


def test_the_slot_has_one_holder_and_names_it(tmp_path):
    slot = disk._take_slot(tmp_path)
    assert slot is not None and slot.read_text() == str(os.getpid())  # never seen empty
    assert disk._take_slot(tmp_path) is None  # held by a live process
    assert [p.name for p in tmp_path.iterdir()] == [disk._SLOT]  # no temporary file left
    slot.unlink()
    assert disk._take_slot(tmp_path) == slot
