"""One chunk of a study: its variants built, run on the compiled driver, as a table of one row per run.

Three steps, so an engine can put each where it belongs: :func:`build_chunk` (Python, on
the GIL: variants built and packed), :func:`run_built` (the kernels, off the GIL),
:func:`chunk_table` (Python: the rows). :func:`run_chunk` does all three in turn.
"""

from __future__ import annotations

import json
from dataclasses import dataclass

import numpy as np
import pyarrow as pa

from wmr_adrc.batch.driver import Packed, pack_runs, record_run, run_packs, run_physics
from wmr_adrc.batch.study import Study
from wmr_adrc.batch.variants import PhysicsVariant, Variant, VariantBuilder
from wmr_adrc.physics.simulate import PHYSICS_METRIC_KEYS
from wmr_adrc.simulation.metrics import METRIC_KEYS, TAU_KEYS, metrics_from_accumulators

METRIC_COLUMNS = (*METRIC_KEYS, *TAU_KEYS)


def metric_columns(study: Study) -> tuple[str, ...]:
    """The metric columns of a study's table: the physics plant's three more when it runs on it."""
    return METRIC_COLUMNS + (PHYSICS_METRIC_KEYS if study.uses_physics else ())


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


@dataclass
class BuiltChunk:
    """One chunk's variants, built and packed for the kernel (the Python part of a chunk)."""

    chunk: int
    variants: range
    values: list
    built: list  # per variant: Variant, PhysicsVariant or the message of why it is refused
    packed: Packed  # the kinematic runs, (variant, controller) in order


@dataclass
class RanChunk:
    """What the kernels gave for a :class:`BuiltChunk`: metric rows and the physics runs' results."""

    M: np.ndarray  # (kinematic runs, len(kernel.M)), in the packed order
    physics: dict  # run -> (metrics, series or None)
    series: dict  # run -> decimated series of the recorded kinematic runs


def build_chunk(study: Study, builder: VariantBuilder, chunk: int) -> BuiltChunk:
    """Build and pack one chunk's variants (Python: holds the GIL)."""
    vpc = study.variants_per_chunk
    v0 = chunk * vpc
    variants = range(v0, min(study.n_variants, v0 + vpc))
    values = study.variant_values(variants, _draws(study))
    nc = len(study.controllers)
    built = [builder.build(study.overrides(vals)) for vals in values]
    runs = [(var, c) for var in built if isinstance(var, Variant) for c in range(nc)]
    return BuiltChunk(chunk=chunk, variants=variants, values=values, built=built, packed=pack_runs(runs))


def run_built(study: Study, bc: BuiltChunk) -> RanChunk:
    """Run a built chunk: the compiled kernel off the GIL, the physics runs (their loop off it too)."""
    M = run_packs(bc.packed)
    nc = len(study.controllers)
    physics: dict = {}
    series: dict = {}
    for v, var in zip(bc.variants, bc.built):
        for c, name in enumerate(study.controllers):
            run = v * nc + c
            rec = run in study.record
            if isinstance(var, PhysicsVariant):
                physics[run] = run_physics(var, name, study.decimate if rec else 0)
            elif isinstance(var, Variant) and rec:
                series[run] = record_run(var, c, study.decimate)
    return RanChunk(M=M, physics=physics, series=series)


def chunk_table(study: Study, bc: BuiltChunk, ran: RanChunk) -> tuple[pa.Table, dict]:
    """The rows table of a chunk that ran, and its {run: decimated series}."""
    nc = len(study.controllers)
    columns = metric_columns(study)
    cols: dict = {"run": [], "variant": [], "sample": [], "controller": [], "status": [], "t_fail": [], "error": []}
    mcols: dict = {k: [] for k in columns}
    pvals: list = [[] for _ in study.params]
    series = dict(ran.series)
    j = 0
    for v, vals, var in zip(bc.variants, bc.values, bc.built):
        for c, name in enumerate(study.controllers):
            run = v * nc + c
            cols["run"].append(run)
            cols["variant"].append(v)
            cols["sample"].append(v % study.samples)
            cols["controller"].append(name)
            for i, x in enumerate(vals):
                pvals[i].append(x)
            if isinstance(var, PhysicsVariant):
                met, rec = ran.physics[run]
                if rec is not None:
                    series[run] = rec
            elif isinstance(var, str):
                met = {"status": "invalid", "error": var}
            else:
                met = metrics_from_accumulators(ran.M[j], name)
                j += 1
            cols["status"].append(met["status"])
            cols["t_fail"].append(met.get("t_fail"))
            cols["error"].append(met.get("error"))
            for k in columns:
                mcols[k].append(met.get(k))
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
    for k in columns:
        arrays[k] = pa.array(mcols[k], pa.float64())
    arrays["error"] = pa.array(cols["error"], pa.string())
    return pa.table(arrays), series


def run_chunk(study: Study, builder: VariantBuilder, chunk: int) -> tuple[pa.Table, dict]:
    """Build and run one chunk; returns (rows table, {run: decimated series})."""
    bc = build_chunk(study, builder, chunk)
    return chunk_table(study, bc, run_built(study, bc))


__all__ = [
    "METRIC_COLUMNS",
    "BuiltChunk",
    "RanChunk",
    "build_chunk",
    "chunk_table",
    "metric_columns",
    "run_built",
    "run_chunk",
]
