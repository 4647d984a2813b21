"""The wmr-adrc command: outputs, tables and one-line errors with exit status 2."""

import json
import subprocess
import sys
import tomllib

import pytest

from wmr_adrc.cli.main import main
from wmr_adrc.scenario import scenario_from_dict

KEYS = {
    "rmse",
    "rmse_after",
    "max_error_after",
    "final_error",
    "iae",
    "ise",
    "itae",
    "control_effort",
    "tv_v",
    "tv_w",
    "peak_wheel_speed",
    "status",
}


@pytest.fixture
def short_file(tmp_path, capsys):
    assert main(["config", "paper"]) == 0
    text = capsys.readouterr().out
    d = tomllib.loads(text.replace("duration = 10.0", "duration = 3.0"))
    scenario_from_dict(d)  # still valid
    p = tmp_path / "short.toml"
    p.write_text(text.replace("duration = 10.0", "duration = 3.0"))
    return p


def test_run_writes_metrics_series_and_figures(short_file, tmp_path, capsys):
    out = tmp_path / "o"
    assert main(["run", str(short_file), "--out", str(out)]) == 0
    m = json.loads((out / "metrics.json").read_text())
    assert set(m) == {"fbtc", "fsmc", "fbadrc"}
    for name, vals in m.items():
        assert KEYS <= set(vals), name
    assert {"tau_rmse_after_x", "tau_rmse_after_y"} <= set(m["fbadrc"])
    for f in ("tracking.png", "disturbance.png", "inputs.png", "timeseries_fbadrc.csv", "scenario.toml"):
        assert (out / f).stat().st_size > 0
    header = (out / "timeseries_fbtc.csv").read_text().splitlines()[0].split(",")
    assert header[:4] == ["t", "x", "y", "theta"] and "tau_x" in header
    assert "fbadrc" in capsys.readouterr().out


def test_controllers_option(short_file, tmp_path):
    out = tmp_path / "o2"
    assert main(["run", str(short_file), "--out", str(out), "--controllers", "fsmc", "--no-figures"]) == 0
    assert set(json.loads((out / "metrics.json").read_text())) == {"fsmc"}


@pytest.mark.parametrize(
    "args, needle",
    [
        (["run", "nope.toml"], "nope.toml: no such scenario file"),
        (["run", "paper", "--controllers", "pid"], "--controllers"),
    ],
)
def test_errors_are_one_line_exit_2(args, needle, capsys):
    assert main(args) == 2
    err = capsys.readouterr().err.strip()
    assert needle in err and "\n" not in err and "Traceback" not in err


def test_console_script_bad_key(tmp_path):
    p = tmp_path / "bad.toml"
    p.write_text('duration = 5.0\n[gains]\nobserver_bandwidth = -1.0\n[reference]\nkind = "hermite"\n')
    r = subprocess.run([sys.executable, "-m", "wmr_adrc.cli.main", "run", str(p)], capture_output=True, text=True)
    assert r.returncode == 2
    assert r.stderr.strip() == "wmr-adrc: error: gains.observer_bandwidth: must be > 0, got -1.0"


LONG = 'duration = {d}\n[reference]\nkind = "polynomial"\nx = [0.0, 0.5]\ny = [0.0]\n'


def test_a_run_too_long_to_record_is_one_line_and_writes_nothing(tmp_path, capsys):
    # issue 11 item 8: duration = 1e9 gave a 26-line "Unable to allocate 7.28 TiB" traceback, exit 1
    p = tmp_path / "long.toml"
    p.write_text(LONG.format(d="1e9"))
    out = tmp_path / "new"
    assert main(["run", str(p), "--out", str(out)]) == 2
    err = capsys.readouterr().err.strip()
    assert err.startswith("wmr-adrc: error: duration: 1e+09 s") and "--max-memory" in err and "\n" not in err
    assert not out.exists()
    old = tmp_path / "old"  # an earlier run's outputs stay as they were
    old.mkdir()
    (old / "metrics.json").write_text("{}")
    assert main(["run", str(p), "--out", str(old)]) == 2
    assert [f.name for f in old.iterdir()] == ["metrics.json"] and (old / "metrics.json").read_text() == "{}"
    p.write_text(LONG.format(d="20.0"))  # 20001 samples x 3 controllers: about 14 MB
    assert main(["run", str(p), "--out", str(out), "--max-memory", "0.01", "--no-figures"]) == 2
    assert main(["run", str(p), "--out", str(out), "--max-memory", "0.1", "--no-figures"]) == 0


def test_a_file_that_is_not_utf8_is_one_line(tmp_path):
    p = tmp_path / "latin1.toml"
    p.write_bytes('name = "caf\xe9"\nduration = 3.0\n'.encode("latin-1"))
    out = tmp_path / "o"
    r = subprocess.run(
        [sys.executable, "-m", "wmr_adrc.cli.main", "run", str(p), "--out", str(out)], capture_output=True, text=True
    )
    assert r.returncode == 2 and not out.exists()
    want = f"wmr-adrc: error: {p}: not UTF-8 text (byte 0xe9 at offset 11)"
    assert r.stderr.strip() == want


def test_a_new_run_replaces_the_outputs_of_an_old_one(short_file, tmp_path):
    out = tmp_path / "o"
    assert main(["run", str(short_file), "--out", str(out), "--no-figures"]) == 0
    (out / "notes.txt").write_text("mine")
    assert main(["run", str(short_file), "--out", str(out), "--no-figures", "--controllers", "fsmc"]) == 0
    names = sorted(f.name for f in out.iterdir())
    assert names == ["metrics.json", "notes.txt", "scenario.toml", "timeseries_fsmc.csv"]  # no stale fbtc/fbadrc
