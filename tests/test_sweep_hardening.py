"""Sweeps: size bounded and checked first, one-line errors with the file prefix, no Dask dashboard (issue 11)."""

import time
import warnings

import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from wmr_adrc.batch import study as study_mod
from wmr_adrc.batch.bounds import MAX_RUNS, study_size
from wmr_adrc.batch.study import load_study, study_from_table
from wmr_adrc.cli.main import main
from wmr_adrc.errors import ConfigError

BASE = 'scenario = "paper-hermite"\ncontrollers = ["fbadrc"]\n'


def _file(tmp_path, text, name="s.toml"):
    """A study: ``text`` (top-level keys, then [[param]] tables) on a 3 s paper-hermite run."""
    p = tmp_path / name
    head, sep, params = text.partition("[[param]]")
    p.write_text(BASE + head + "[set]\nduration = 3.0\n" + sep + params)
    return p


def test_a_huge_grid_is_refused_at_once_before_any_value_is_checked(tmp_path, monkeypatch):
    # issue 11 item 9: a 10^5 x 10^4 grid started silently (about ten days); 10^5 values took 16 s to validate
    p = _file(
        tmp_path,
        '[[param]]\nkey = "slip.mu_t"\nrange = [0.0, 0.5, 100000]\n'
        '[[param]]\nkey = "slip.mu_s"\nrange = [0.0, 0.5, 10000]\n',
    )
    called = []
    monkeypatch.setattr(study_mod, "_check_values", lambda *a: called.append(a))
    t0 = time.perf_counter()
    with pytest.raises(ConfigError, match=r"s\.toml: study size: 1,000,000,000 variants .* exceeds max_runs"):
        load_study(p)
    assert time.perf_counter() - t0 < 5.0 and not called


def test_a_billion_samples_are_refused_and_nothing_is_written(tmp_path, capsys):
    p = _file(tmp_path, 'samples = 1000000000\n[[param]]\nkey = "slip.mu_t"\nuniform = [0.0, 0.5]\n')
    out = tmp_path / "out"
    assert main(["sweep", str(p), "--out", str(out), "--no-progress"]) == 2
    err = capsys.readouterr().err.strip()
    assert "max_runs" in err and "\n" not in err and not out.exists()


def test_the_bound_can_be_raised_explicitly(tmp_path):
    grid = '[[param]]\nkey = "slip.mu_t"\nrange = [0.0, 0.5, 3]\n'
    p = _file(tmp_path, "max_runs = 2\n" + grid)
    with pytest.raises(ConfigError, match="3 runs .* exceeds max_runs = 2"):
        load_study(p)
    assert load_study(p, max_runs=3).n_runs == 3  # --max-runs
    assert load_study(_file(tmp_path, "max_runs = 3\n" + grid, "t.toml")).n_runs == 3  # the study key
    with pytest.raises(ConfigError, match="max_runs: must be >= 1, got 0"):
        load_study(_file(tmp_path, "max_runs = 0\n" + grid, "u.toml"))


def test_study_size_counts_without_expanding():
    d = {"param": [{"range": [0, 1, 7]}, {"values": [1, 2]}, {"uniform": [0, 1]}, "junk"], "samples": 5}
    assert study_size(d, 3) == (70, 210)
    assert MAX_RUNS == 1_000_000


def test_varying_controllers_names_the_file(tmp_path):
    p = _file(tmp_path, '[[param]]\nkey = "controllers"\nvalues = [["fbtc"]]\n')
    with pytest.raises(ConfigError, match=r"^.*s\.toml: param\[0\]\.keys: controllers: cannot be varied"):
        load_study(p)


def test_varying_dt_names_dt(tmp_path):
    p = _file(tmp_path, '[[param]]\nkey = "dt"\nvalues = [0.001, 0.0015]\n')
    with pytest.raises(ConfigError, match=r"s\.toml: param dt = 0\.0015: dt: refused by the scenario \(sample_time"):
        load_study(p)


def test_sweep_prints_the_estimated_wall_time_first(tmp_path, capsys):
    p = _file(tmp_path, '[[param]]\nkey = "slip.mu_t"\nrange = [0.0, 0.5, 2]\n')
    assert main(["sweep", str(p), "--out", str(tmp_path / "o"), "--no-progress", "--no-figures", "--workers", "1"]) == 0
    out = capsys.readouterr().out.splitlines()
    assert out[0].startswith("study s: 2 variants x 1 controllers = 2 runs; estimated wall time")


def test_local_dask_cluster_opens_no_dashboard():
    pytest.importorskip("dask.distributed")
    import socket

    from wmr_adrc.batch.executors import dask_connect

    with socket.socket() as busy:  # the dashboard's default port is taken
        try:
            busy.bind(("127.0.0.1", 8787))
            busy.listen()
        except OSError:
            pass  # already taken by someone else: the same situation
        with warnings.catch_warnings(record=True) as caught:
            warnings.simplefilter("always")
            client, cluster = dask_connect(None, 1)
            try:
                assert not any("8787" in str(w.message) for w in caught)
                assert "status" not in str(cluster.scheduler.http_application.applications)
                assert cluster.dashboard_link in (None, "") or ":8787" not in cluster.dashboard_link
            finally:
                client.close()
                cluster.close()


def test_a_study_of_long_runs_is_refused_by_its_work(tmp_path):
    grid = '[[param]]\nkey = "slip.mu_t"\nrange = [0.0, 0.5, 2]\n'
    p = tmp_path / "w.toml"
    p.write_text(BASE + "[set]\nduration = 1e8\n" + grid)  # 2 runs of 1e11 samples: weeks of work
    t0 = time.perf_counter()
    with pytest.raises(ConfigError, match=r"w\.toml: study work: 2 runs x 100,000,000,001 controller samples"):
        load_study(p)
    assert time.perf_counter() - t0 < 5.0
    durations = '[[param]]\nkey = "duration"\nvalues = [3.0, 20.0]\n'
    with pytest.raises(ConfigError, match="max_steps"):  # a varied duration counts with its longest value
        load_study(_file(tmp_path, "max_steps = 40001\n" + durations, "d.toml"))
    assert load_study(_file(tmp_path, "max_steps = 40002\n" + durations, "e.toml")).n_runs == 2


def test_the_estimate_times_a_short_probe_of_a_long_base(tmp_path, monkeypatch):
    from wmr_adrc.cli import sweep

    p = tmp_path / "long.toml"
    p.write_text(BASE + '[set]\nduration = 40.0\n[[param]]\nkey = "slip.mu_t"\nrange = [0.0, 0.5, 2]\n')
    st = load_study(p)
    seen = []
    monkeypatch.setattr("wmr_adrc.simulation.simulate", lambda s, c, record: seen.append(s.duration))
    assert sweep.estimate_wall_time(st, 1) >= 0.0
    assert seen == [sweep.PROBE_SECONDS] * 2  # not the 40 s base


_grid = st.one_of(
    st.integers(1, 4).map(lambda n: {"range": [0.0, 0.5, n]}),
    st.lists(st.floats(0.0, 0.5), min_size=1, max_size=3).map(lambda v: {"values": v}),
)


@settings(max_examples=25, deadline=None)
@given(grids=st.lists(_grid, min_size=0, max_size=2), samples=st.integers(1, 3), n_ctrl=st.integers(1, 3))
def test_the_size_counted_from_the_file_is_the_study_size(grids, samples, n_ctrl):
    keys = ["slip.mu_t", "slip.mu_s"]
    params = [{"key": k, **g} for k, g in zip(keys, grids)] + [{"key": "slip.mu_w", "uniform": [0.0, 0.5]}]
    d = {
        "scenario": "paper-hermite",
        "controllers": ["fbtc", "fsmc", "fbadrc"][:n_ctrl],
        "samples": samples,
        "set": {"duration": 3.0},
        "param": params,
    }
    study = study_from_table(d)
    assert study_size(d, n_ctrl) == (study.n_variants, study.n_runs)
    if study.n_runs > 1:  # the bound is exact: one run fewer is refused
        with pytest.raises(ConfigError, match="exceeds max_runs"):
            study_from_table(d, max_runs=study.n_runs - 1)


@pytest.mark.parametrize("bad", ["range = 5", 'values = "x"', 'keys = "duration"\nrange = [1.0, 2.0, 2]'])
def test_malformed_params_get_their_own_message_not_a_crash_in_the_counts(tmp_path, bad):
    p = tmp_path / "m.toml"
    p.write_text(BASE + "[[param]]\n" + ('key = "duration"\n' if "keys" not in bad else "") + bad + "\n")
    with pytest.raises(ConfigError, match=r"m\.toml: param"):
        load_study(p)
