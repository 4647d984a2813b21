"""The batch engine: many runs on the one compiled kernel, locally or on a Dask cluster.

A study's variants are cut into fixed chunks (``Study.variants_per_chunk``, fixed by
the study alone). A chunk is built (:class:`~wmr_adrc.batch.variants.VariantBuilder`),
run by :func:`run_many` — a compiled loop (``nogil``) calling
:func:`wmr_adrc.simulation.kernel.run_closed_loop` once per run, exactly as
:func:`~wmr_adrc.simulation.simulate` does for one — and turned into a table of one row
per run. Runs never interact, so the results are bit for bit the same whatever the
number of workers, threads or chunks.

Engines: ``local`` runs chunks on a pool of threads (the kernel releases the GIL, so
``workers`` threads use ``workers`` cores; building the next chunk overlaps the kernel
of the current one); ``dask`` submits them to a ``dask.distributed`` scheduler (an
existing cluster by address, or a local one started for the study).

Output directory::

    study.json            the study and its fingerprint (checked by --resume)
    runs/chunk-NNNNNN.parquet   one file per finished chunk, written atomically
    series/run-NNNNNNN.parquet  decimated time series of the runs in output.record
    summary.txt, figures/*.png  at the end

A killed study loses only its unfinished chunks; ``resume=True`` runs just those.
"""

from __future__ import annotations

import json
import math
import os
import sys
import threading
import time
from concurrent.futures import FIRST_COMPLETED, ThreadPoolExecutor, wait
from dataclasses import dataclass
from pathlib import Path

import numpy as np
import pyarrow as pa
import pyarrow.parquet as pq

from wmr_adrc.batch.study import Study, study_from_dict
from wmr_adrc.batch.variants import VariantBuilder
from wmr_adrc.errors import ConfigError
from wmr_adrc.jit import njit
from wmr_adrc.settings import scenario_to_dict
from wmr_adrc.simulation import kernel as K
from wmr_adrc.simulation.metrics import METRIC_KEYS, TAU_KEYS, metrics_from_accumulators

METRIC_COLUMNS = (*METRIC_KEYS, *TAU_KEYS)
STATUSES = ("ok", "diverged", "invalid")


# ------------------------------------------------------------------ compiled driver
@njit(cache=True, nogil=True)
def run_many(
    SP,
    SI,
    CP,
    CS,
    REF,
    ref_id,
    SIGX,
    SIGY,
    DTAB,
    dtab_id,
    NOISE,
    noise_id,
    noise_rows,
    OP,
    OQ,
    OPHI,
    OGNU,
    OGY,
    OTAU,
    obs_id,
    M,
):
    """Run ``SP.shape[0]`` closed loops, run i filling ``M[i]`` (float64[len(kernel.M)]).

    Per run i: ``SP[i]``, ``SI[i]``, ``CP[i]``, initial ``CS[i]``, packed signals ``SIGX[i]``,
    ``SIGY[i]``; the shared arrays by index: reference ``REF[ref_id[i]]``, disturbance
    table ``DTAB[dtab_id[i]]``, sensor noise ``NOISE[noise_id[i], :noise_rows[i]]``
    (0 rows: noise-free), observer ``O*[obs_id[i]]``. Each run is one call of
    :func:`~wmr_adrc.simulation.kernel.run_closed_loop`, metrics only.
    """
    rec = np.zeros((0, len(K.REC)))
    for i in range(SP.shape[0]):
        o = obs_id[i]
        K.run_closed_loop(
            SP[i],
            SI[i],
            CP[i],
            CS[i].copy(),
            REF[ref_id[i]],
            SIGX[i],
            SIGY[i],
            DTAB[dtab_id[i]],
            NOISE[noise_id[i], : noise_rows[i]],
            (OP[o], OQ[o], OPHI[o], OGNU[o], OGY[o], OTAU[o]),
            rec,
            M[i],
        )


def _stack(arrays: list, fill: float = 0.0) -> np.ndarray:
    """Stack arrays of equal ndim, zero-padded to the largest shape, C-contiguous float64."""
    shape = tuple(max(a.shape[d] for a in arrays) for d in range(arrays[0].ndim))
    out = np.full((len(arrays), *shape), fill)
    for i, a in enumerate(arrays):
        out[(i, *[slice(0, n) for n in a.shape])] = a  # type: ignore[index]
    return out


def _run_packed(runs: list) -> np.ndarray:
    """``runs`` = list of (Variant, controller index): run them all, return M (n, M_SIZE)."""
    M = np.zeros((len(runs), len(K.M)))
    orders = sorted({var.obs.order for var, _ in runs})
    for n in orders:  # one compiled batch per observer order (the arrays stack by shape)
        idx = [i for i, (var, _) in enumerate(runs) if var.obs.order == n]
        M[idx] = _run_same_order([runs[i] for i in idx])
    return M


def _run_same_order(runs: list) -> np.ndarray:
    refs: dict = {}
    dtabs: dict = {}
    obss: dict = {}
    noises: dict = {}
    for var, _ in runs:
        refs.setdefault(var.ref_key, var.ref)
        dtabs.setdefault(var.dtab_key, var.dtab)
        obss.setdefault(var.obs_key, var.obs)
        noises.setdefault(var.noise_key, var.noise)
    rk, dk, ok, nk = list(refs), list(dtabs), list(obss), list(noises)
    ri = {k: i for i, k in enumerate(rk)}
    di = {k: i for i, k in enumerate(dk)}
    oi = {k: i for i, k in enumerate(ok)}
    ni = {k: i for i, k in enumerate(nk)}
    n = len(runs)
    SP = np.ascontiguousarray([v.sp for v, _ in runs])
    SI = np.ascontiguousarray([v.si for v, _ in runs], dtype=np.int64)
    CP = np.ascontiguousarray([v.cps[c] for v, c in runs])
    CS = _stack([v.cs for v, _ in runs])
    SIGX = _stack([v.sigx for v, _ in runs])
    SIGY = _stack([v.sigy for v, _ in runs])
    REF = _stack([refs[k] for k in rk])
    DTAB = _stack([dtabs[k] if dtabs[k].shape[0] else np.zeros((1, *dtabs[k].shape[1:])) for k in dk])
    obs = [obss[k] for k in ok]
    OP, OQ, OPHI, OGNU, OGY, OTAU = (
        np.ascontiguousarray([getattr(o, f) for o in obs]) for f in ("P", "q", "Phi", "g_nu", "g_y", "tau_out")
    )
    ref_id = np.array([ri[v.ref_key] for v, _ in runs], dtype=np.int64)
    dtab_id = np.array([di[v.dtab_key] for v, _ in runs], dtype=np.int64)
    obs_id = np.array([oi[v.obs_key] for v, _ in runs], dtype=np.int64)
    NOISE = _stack([noises[k] if noises[k].shape[0] else np.zeros((1, 3)) for k in nk])
    noise_id = np.array([ni[v.noise_key] for v, _ in runs], dtype=np.int64)
    noise_rows = np.array([v.noise.shape[0] for v, _ in runs], dtype=np.int64)
    M = np.zeros((n, len(K.M)))
    run_many(
        SP,
        SI,
        CP,
        CS,
        REF,
        ref_id,
        SIGX,
        SIGY,
        DTAB,
        dtab_id,
        NOISE,
        noise_id,
        noise_rows,
        OP,
        OQ,
        OPHI,
        OGNU,
        OGY,
        OTAU,
        obs_id,
        M,
    )
    return M


def _record_run(var, c: int, decimate: int) -> dict:
    """Re-run one run with the record array (same kernel) and keep every ``decimate``-th sample."""
    N = int(var.si[K.SI.n_samples])
    rec = np.zeros((N, len(K.REC)))
    m = np.zeros(len(K.M))
    K.run_closed_loop(
        var.sp,
        var.si,
        var.cps[c],
        var.cs.copy(),
        var.ref,
        var.sigx,
        var.sigy,
        var.dtab,
        var.noise,
        var.obs.as_tuple(),
        rec,
        m,
    )
    n = int(m[K.M.ndone])
    return {col: rec[:n:decimate, i].copy() for i, col in enumerate(K.REC_COLUMNS)}


# ------------------------------------------------------------------ one chunk
#: per-process cache of one study's random draws (Monte Carlo samples), keyed by the study's
#: fingerprint; it holds the last study only (a new study clears it). Threads of one process
#: share it; a race computes the same draws twice, never different ones.
_DRAWS: dict = {}


def _draws(study: Study) -> np.ndarray:
    """The study's random draws, computed once per process (threads may race: both compute the same)."""
    key = study.fingerprint()
    d = _DRAWS.get(key)
    if d is None:
        d = study.draws()
        _DRAWS.clear()
        _DRAWS[key] = d
    return d


def _param_column(p, values: list):
    if p.numeric:
        return pa.array([float(v) for v in values], pa.float64())
    return pa.array([v if isinstance(v, str) else json.dumps(v) for v in values], pa.string())


def run_chunk(study: Study, builder: VariantBuilder, chunk: int) -> tuple[pa.Table, dict]:
    """Build and run one chunk; returns (rows table, {run: decimated series})."""
    vpc = study.variants_per_chunk
    v0 = chunk * vpc
    variants = range(v0, min(study.n_variants, v0 + vpc))
    values = study.variant_values(variants, _draws(study))
    nc = len(study.controllers)
    built = [builder.build(study.overrides(vals)) for vals in values]
    runs = [(var, c) for var in built if not isinstance(var, str) for c in range(nc)]
    M = _run_packed(runs)
    cols: dict = {"run": [], "variant": [], "sample": [], "controller": [], "status": [], "t_fail": [], "error": []}
    mcols: dict = {k: [] for k in METRIC_COLUMNS}
    pvals: list = [[] for _ in study.params]
    series = {}
    j = 0
    for v, vals, var in zip(variants, values, built):
        for c, name in enumerate(study.controllers):
            run = v * nc + c
            cols["run"].append(run)
            cols["variant"].append(v)
            cols["sample"].append(v % study.samples)
            cols["controller"].append(name)
            for i, x in enumerate(vals):
                pvals[i].append(x)
            if isinstance(var, str):
                cols["status"].append("invalid")
                cols["t_fail"].append(None)
                cols["error"].append(var)
                for k in METRIC_COLUMNS:
                    mcols[k].append(None)
                continue
            met = metrics_from_accumulators(M[j], name)
            j += 1
            cols["status"].append(met["status"])
            cols["t_fail"].append(met["t_fail"])
            cols["error"].append(None)
            for k in METRIC_COLUMNS:
                mcols[k].append(met.get(k))
            if run in study.record:
                series[run] = _record_run(var, c, study.decimate)
    arrays = {
        "run": pa.array(cols["run"], pa.int64()),
        "variant": pa.array(cols["variant"], pa.int64()),
        "sample": pa.array(cols["sample"], pa.int64()),
        "controller": pa.array(cols["controller"], pa.string()),
    }
    for p, vals in zip(study.params, pvals):
        arrays[p.name] = _param_column(p, vals)
    arrays["status"] = pa.array(cols["status"], pa.string())
    arrays["t_fail"] = pa.array(cols["t_fail"], pa.float64())
    for k in METRIC_COLUMNS:
        arrays[k] = pa.array(mcols[k], pa.float64())
    arrays["error"] = pa.array(cols["error"], pa.string())
    return pa.table(arrays), series


# ------------------------------------------------------------------ programmatic use
def run_variants(scenario, overrides: list[dict], controllers=None, *, workers: int | None = None) -> list[dict]:
    """Metrics of every (variant, controller), variant = ``{dotted key: value}`` on ``scenario``.

    Returns one dict per run, variant-major (``variant * len(controllers) + c``), each
    with ``variant``, ``controller``, and the keys of
    :func:`~wmr_adrc.analysis.metrics.metrics_from_accumulators` (``status``
    ``"invalid"`` and ``error`` for a refused variant).
    """
    ctrls = tuple(scenario.controllers if controllers is None else controllers)
    # a reference built in code without a TOML form is passed on as the object itself
    base = scenario_to_dict(scenario, reference=bool(scenario.reference.to_config()))
    workers = _workers(workers)
    parts = np.array_split(np.arange(len(overrides)), max(1, min(workers, len(overrides))))
    local = threading.local()

    def job(idx):
        if not hasattr(local, "b"):
            local.b = VariantBuilder(base, scenario.base_dir, ctrls, scenario=scenario)
        built = [local.b.build(overrides[i]) for i in idx]
        runs = [(var, c) for var in built if not isinstance(var, str) for c in range(len(ctrls))]
        return built, _run_packed(runs)

    out = []
    with ThreadPoolExecutor(max_workers=workers) as ex:
        for idx, (built, M) in zip(parts, ex.map(job, parts)):
            j = 0
            for i, var in zip(idx, built):
                for name in ctrls:
                    if isinstance(var, str):
                        out.append({"variant": int(i), "controller": name, "status": "invalid", "error": var})
                        continue
                    out.append({"variant": int(i), "controller": name, **metrics_from_accumulators(M[j], name)})
                    j += 1
    return out


def _workers(workers: int | None) -> int:
    if workers is None:
        return max(1, len(os.sched_getaffinity(0)) if hasattr(os, "sched_getaffinity") else os.cpu_count() or 1)
    if workers < 1:
        raise ConfigError(f"--workers: must be >= 1, got {workers}")
    return int(workers)


# ------------------------------------------------------------------ output directory
def _chunk_path(out: Path, chunk: int) -> Path:
    return out / "runs" / f"chunk-{chunk:06d}.parquet"


def _atomic_parquet(table: pa.Table, path: Path) -> None:
    tmp = path.with_name("." + path.name + ".tmp")
    pq.write_table(table, tmp)
    os.replace(tmp, path)


def _prepare(study: Study, out: Path, resume: bool) -> set[int]:
    """Create/check the output directory; return the chunks already finished."""
    manifest = out / "study.json"
    try:
        (out / "runs").mkdir(parents=True, exist_ok=True)
        (out / "series").mkdir(exist_ok=True)
    except OSError as exc:
        raise ConfigError(f"--out: cannot create {out}: {exc.strerror}") from None
    fp = study.fingerprint()
    done = set()
    if manifest.exists():
        try:
            old = json.loads(manifest.read_text())
        except (OSError, ValueError):
            old = {}
        if not resume:
            raise ConfigError(
                f"--out: {out} already holds a study ({old.get('name', '?')}); "
                f"use --resume to complete it or choose another directory"
            )
        if old.get("fingerprint") != fp:
            raise ConfigError(
                f"--resume: {out} holds a different study ({old.get('name', '?')}, "
                f"fingerprint {old.get('fingerprint')}, this one {fp})"
            )
        for f in (out / "runs").glob("chunk-*.parquet"):
            done.add(int(f.stem.split("-")[1]))
    elif any((out / "runs").glob("chunk-*.parquet")):
        raise ConfigError(f"--out: {out}/runs holds results without a study.json; choose another directory")
    for tmp in list((out / "runs").glob(".*.tmp")) + list((out / "series").glob(".*.tmp")):
        tmp.unlink()
    info = {
        "name": study.name,
        "fingerprint": fp,
        "n_variants": study.n_variants,
        "n_runs": study.n_runs,
        "n_chunks": study.n_chunks,
        "variants_per_chunk": study.variants_per_chunk,
        "study": study.to_dict(),
    }
    tmp = manifest.with_name(".study.json.tmp")
    tmp.write_text(json.dumps(info, indent=1, default=repr) + "\n")
    os.replace(tmp, manifest)
    return {c for c in done if c < study.n_chunks}


def _write_chunk(out: Path, chunk: int, table: pa.Table, series: dict) -> None:
    for run, s in series.items():  # series first: a chunk file implies its series exist
        _atomic_parquet(pa.table(s), out / "series" / f"run-{run:07d}.parquet")
    _atomic_parquet(table, _chunk_path(out, chunk))


def read_results(out: str | Path) -> pa.Table:
    """The results table of a study directory, one row per finished run, sorted by run."""
    files = sorted((Path(out) / "runs").glob("chunk-*.parquet"))
    if not files:
        raise ConfigError(f"{out}: no results (no runs/chunk-*.parquet)")
    t = pa.concat_tables([pq.read_table(f) for f in files])
    return t.sort_by("run")


# ------------------------------------------------------------------ engines
#: per-worker-process cache of VariantBuilders on a Dask cluster, keyed by (study fingerprint,
#: thread): a builder keeps the study's shared references, observers and tables between the
#: chunks a worker runs; at most 8 are kept (oldest dropped), since a long-lived cluster
#: serves many studies.
_BUILDERS: dict = {}


def _dask_chunk(study_dict: dict, chunk: int):
    """Task run on a Dask worker: one chunk, its builder cached per worker process and thread."""
    study = study_from_dict(study_dict)
    key = (study.fingerprint(), threading.get_ident())
    b = _BUILDERS.get(key)
    if b is None:
        if len(_BUILDERS) >= 8:  # a long-lived cluster serves many studies: keep the recent builders
            _BUILDERS.pop(next(iter(_BUILDERS)), None)
        b = _BUILDERS[key] = VariantBuilder(study.base, study.base_dir, study.controllers)
    return chunk, *run_chunk(study, b, chunk)


def _local_chunks(study: Study, todo: list[int], workers: int):
    """Yield (chunk, table, series) as chunks finish, on ``workers`` threads."""
    local = threading.local()

    def job(chunk):
        if not hasattr(local, "b"):
            local.b = VariantBuilder(study.base, study.base_dir, study.controllers)
        return chunk, *run_chunk(study, local.b, chunk)

    ex = ThreadPoolExecutor(max_workers=workers)
    try:
        pending = set()
        it = iter(todo)
        # keep a bounded number of chunks in flight (memory stays O(workers x chunk))
        for chunk in it:
            pending.add(ex.submit(job, chunk))
            if len(pending) >= 2 * workers:
                break
        while pending:
            finished, pending = wait(pending, return_when=FIRST_COMPLETED)
            for f in finished:
                yield f.result()
                nxt = next(it, None)
                if nxt is not None:
                    pending.add(ex.submit(job, nxt))
    finally:  # on an error or an interrupt: drop the queued chunks, finish the running ones
        ex.shutdown(wait=True, cancel_futures=True)


def _dask_connect(scheduler: str | None, workers: int):
    """(client, cluster or None): the scheduler at ``scheduler``, or a LocalCluster of ``workers`` processes."""
    try:
        from dask.distributed import Client, LocalCluster
    except ImportError as exc:  # pragma: no cover - dask[distributed] is a dependency
        raise ConfigError(f"--engine dask: dask.distributed is not installed ({exc})") from None
    if scheduler:
        try:
            return Client(scheduler, timeout="10s"), None
        except OSError as exc:
            raise ConfigError(f"--scheduler: cannot reach the Dask scheduler {scheduler!r}: {exc}") from None
    # no dashboard, and its HTTP server (started anyway, dask/distributed#7207) on a free port, not 8787
    cluster = LocalCluster(
        n_workers=workers,
        threads_per_worker=1,
        processes=True,
        dashboard_address=None,
        scheduler_kwargs={"dashboard": False, "dashboard_address": "127.0.0.1:0"},
    )
    return Client(cluster), cluster


def _dask_chunks(study: Study, todo: list[int], client, cluster):
    from dask.distributed import as_completed

    try:
        sd = study.to_dict()
        futs = client.map(_dask_chunk, [sd] * len(todo), todo, pure=False)
        for f in as_completed(futs):
            yield f.result()
            f.release()
    finally:
        client.close()
        if cluster is not None:
            cluster.close()


@dataclass
class StudyResult:
    """What :func:`run_study` leaves: the output directory, its table and the summary text."""

    out: Path
    table: pa.Table
    summary: str
    elapsed: float
    ran_runs: int


def run_study(
    study: Study,
    out: str | Path,
    *,
    engine: str = "local",
    workers: int | None = None,
    scheduler: str | None = None,
    resume: bool = False,
    progress: bool | None = None,
    figures: bool = True,
) -> StudyResult:
    """Run (or complete, with ``resume``) a study into the directory ``out``.

    Parameters
    ----------
    engine : {"local", "dask"}
    workers : int, optional
        Local threads (default: the cores available), or the workers of the local Dask
        cluster started when ``engine="dask"`` without ``scheduler``.
    scheduler : str, optional
        Address of an existing Dask scheduler (``tcp://host:8786``).
    progress : bool, optional
        Progress bar on stderr; default: shown when stderr is a terminal and the study
        takes longer than 2 s.
    """
    if engine not in ("local", "dask"):
        raise ConfigError(f"--engine: must be local or dask, got {engine!r}")
    if scheduler and engine != "dask":
        raise ConfigError("--scheduler: needs --engine dask")
    out = Path(out)
    workers = _workers(workers)
    conn = _dask_connect(scheduler, workers) if engine == "dask" else None  # before writing anything
    try:
        done = _prepare(study, out, resume)
    except BaseException:
        if conn is not None:
            conn[0].close()
            if conn[1] is not None:
                conn[1].close()
        raise
    todo = [c for c in range(study.n_chunks) if c not in done]
    vpc, nc = study.variants_per_chunk, len(study.controllers)

    def runs_in(c):
        return (min(study.n_variants, (c + 1) * vpc) - c * vpc) * nc

    from tqdm import tqdm

    bar = tqdm(
        total=study.n_runs,
        initial=sum(runs_in(c) for c in done),
        unit="run",
        delay=2.0,
        disable=(None if progress is None else not progress),
        file=sys.stderr,
        dynamic_ncols=True,
        desc=study.name,
    )
    t0 = time.perf_counter()
    ran = 0
    chunks = _local_chunks(study, todo, workers) if conn is None else _dask_chunks(study, todo, *conn)
    try:
        for chunk, table, series in chunks:
            _write_chunk(out, chunk, table, series)
            ran += table.num_rows
            bar.update(table.num_rows)
    finally:
        bar.close()
    elapsed = time.perf_counter() - t0
    table = read_results(out)
    _check_complete(study, table, out)
    text = summary_table(table, study)
    (out / "summary.txt").write_text(text + "\n")
    if figures:
        from wmr_adrc.plotting.sweep import save_sweep_figures

        save_sweep_figures(table, study, out / "figures")
    return StudyResult(out=out, table=table, summary=text, elapsed=elapsed, ran_runs=ran)


def _check_complete(study: Study, table: pa.Table, out: Path) -> None:
    runs = table.column("run").to_numpy()
    if runs.size != study.n_runs or np.any(runs != np.arange(study.n_runs)):
        raise ConfigError(f"{out}: results incomplete or duplicated ({runs.size} rows for {study.n_runs} runs)")


# ------------------------------------------------------------------ summary
def summary_table(table: pa.Table, study: Study | None = None, metric: str | None = None) -> str:
    """Per controller: runs, ok / diverged / invalid, success rate, median / p90 / max of the metric."""
    metric = metric or (study.metric if study else "rmse_after")
    ctrl = np.asarray(table.column("controller").to_pylist(), dtype=object)
    status = np.asarray(table.column("status").to_pylist(), dtype=object)
    vals = table.column(metric).to_numpy(zero_copy_only=False).astype(float)
    names = list(study.controllers) if study else sorted(set(ctrl))
    head = (
        f"{'controller':<10} {'runs':>7} {'ok':>7} {'diverged':>9} {'invalid':>8} {'success':>8}"
        f" {metric + ' median':>18} {'p90':>10} {'max':>10}"
    )
    lines = [head, "-" * len(head)]
    for c in names:
        sel = ctrl == c
        n = int(sel.sum())
        counts = {s: int(np.sum(sel & (status == s))) for s in STATUSES}
        ok = vals[sel & (status == "ok")]
        ok = ok[np.isfinite(ok)]
        stats = (
            [f"{np.median(ok):>18.4f}", f"{np.quantile(ok, 0.9):>10.4f}", f"{ok.max():>10.4f}"]
            if ok.size
            else [f"{'-':>18}", f"{'-':>10}", f"{'-':>10}"]
        )
        rate = 100.0 * counts["ok"] / n if n else math.nan
        lines.append(
            f"{c:<10} {n:>7} {counts['ok']:>7} {counts['diverged']:>9} {counts['invalid']:>8} "
            f"{rate:>7.1f}%" + " " + " ".join(stats)
        )
    return "\n".join(lines)


__all__ = ["StudyResult", "read_results", "run_chunk", "run_many", "run_study", "run_variants", "summary_table"]
