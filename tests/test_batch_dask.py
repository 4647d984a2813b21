"""The Dask engine on a real distributed LocalCluster (scheduler + worker processes) equals the local engine."""

from __future__ import annotations

import pytest

from wmr_adrc.batch import read_results, run_study, study_from_table
from wmr_adrc.cli.main import main

distributed = pytest.importorskip("dask.distributed")

STUDY = {
    "name": "dask",
    "scenario": "paper",
    "controllers": ["fbtc", "fbadrc"],
    "seed": 11,
    "samples": 6,
    "chunk_size": 2,
    "set": {"duration": 1.5, "sample_time": 0.02, "metrics": {"after": 0.5}},
    "param": [
        {"name": "wind", "keys": ["disturbance.x.amplitude", "disturbance.y.amplitude"], "values": [0.0, 3.0]},
        {"name": "wo", "key": "gains.observer_bandwidth", "uniform": [3.0, 10.0]},
        {"name": "gc", "key": "gains.controller_bandwidth", "normal": [30.0, 30.0]},  # some invalid, some diverge
    ],
}


@pytest.fixture(scope="module")
def cluster():
    with distributed.LocalCluster(n_workers=2, threads_per_worker=1, processes=True, dashboard_address=None) as c:
        yield c


def test_dask_engine_equals_local(cluster, tmp_path):
    st = study_from_table(STUDY)
    local = run_study(st, tmp_path / "local", workers=2, figures=False).table
    statuses = set(local.column("status").to_pylist())
    assert statuses == {"ok", "diverged", "invalid"}  # the comparison covers failures too
    dask = run_study(st, tmp_path / "dask", engine="dask", scheduler=cluster.scheduler_address, figures=False)
    assert dask.ran_runs == st.n_runs
    assert dask.table.equals(local)


def test_cli_dask_resume(cluster, tmp_path, capsys):
    st = study_from_table(STUDY)
    out = tmp_path / "cli"
    run_study(st, out, workers=1, figures=False)
    first = read_results(out)
    for f in sorted((out / "runs").glob("chunk-*.parquet"))[::2]:
        f.unlink()  # as if the study had been interrupted
    f = tmp_path / "study.toml"
    from wmr_adrc.scenario import to_toml

    f.write_text(
        to_toml({k: v for k, v in STUDY.items() if k != "param"})
        + "".join("\n[[param]]\n" + to_toml(p) for p in STUDY["param"])
    )
    argv = [
        "sweep",
        str(f),
        "--out",
        str(out),
        "--engine",
        "dask",
        "--scheduler",
        cluster.scheduler_address,
        "--resume",
        "--no-figures",
    ]
    assert main(argv) == 0
    assert f"ran {st.n_runs // 2} in" in capsys.readouterr().out
    assert read_results(out).equals(first)


def test_dask_engine_runs_the_physics_plant_as_the_local_engine(cluster, tmp_path):
    """Variants on the MuJoCo plant through the worker processes: the same table as locally
    (``wall_s``, a wall time, aside), deterministic per seed."""
    pytest.importorskip("mujoco")
    floor = {"offset": 0.3, "amplitude": 0.2, "frequency": 2.0}
    st = study_from_table(
        {
            "name": "dask-physics",
            "scenario": "paper-hermite",
            "controllers": ["fbtc", "fbadrc"],
            "chunk_size": 1,
            "set": {
                "duration": 1.0,
                "reference.duration": 10.0,
                "plant.kind": "mujoco",
                "slip": {"mu_t": 0.0, "mu_s": 0.0, "mu_w": 0.0},
                "disturbance": {"x": floor, "y": floor},
                "metrics": {"after": 0.5},
            },
            "param": [{"name": "friction", "key": "physics.friction", "values": [0.2, 1.0]}],
        }
    )
    local = run_study(st, tmp_path / "local", workers=2, figures=False).table
    dask = run_study(st, tmp_path / "dask", engine="dask", scheduler=cluster.scheduler_address, figures=False).table
    assert local.drop(["wall_s"]).equals(dask.drop(["wall_s"]))
    assert set(local.column("status").to_pylist()) == {"ok"} and local.num_rows == 4
