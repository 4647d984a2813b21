"""Batch engine throughput: a Monte Carlo of the paper scenario, against the single-run simulator.

Usage::

    .venv/bin/python benchmarks/bench_batch.py --variants 10000 [--controller fbadrc] [--workers N]
                                               [--loop 200] [--duration 10]

Runs ``--variants`` random variants of the paper scenario (10 s at 1 kHz by default:
slip mu_t = mu_s = mu_w ~ U(0, 0.8), wind amplitude ~ U(0, 4) m/s on both axes, start
x, y ~ N(1, 0.2) m) with one controller through the whole study pipeline
(:func:`wmr_adrc.batch.run_study`: variant building, compiled kernel, metrics, Parquet
chunks), then the single-run simulator ``simulate(scenario, controller, record=False)``
looped in Python over the first ``--loop`` of the same variants, and prints controller
steps per second, wall time, peak memory (max RSS of this process) and the ratio.
Then (issue 12) the pipeline beside a small hand-fused numba kernel of the same closed
loop (:func:`hand_fused`: the same variants, reference rows, plant, RK4, wind, current-form
ESO and FBADRC, the rmse_after accumulator only; no layouts, no generic observer, no
actuator stage, no sensor model) on the same threads, right after it: each one's steps/s,
cores kept busy (process CPU time / wall), steps per CPU-second, and the ratios
pipeline / hand-fused; ``--repeats`` alternates them (A B A B).

``--repeats R`` runs it all R times (medians and spread); ``--json PATH`` writes them.
"""

from __future__ import annotations

import argparse
import os
import resource
import sys
import tempfile
import time

import numpy as np
from numba import njit

from results import add_arguments, run_and_save
from wmr_adrc.batch import run_study, study_from_table
from wmr_adrc.batch.driver import run_packed
from wmr_adrc.batch.overrides import apply_overrides
from wmr_adrc.batch.variants import VariantBuilder
from wmr_adrc.scenario import scenario_from_dict
from wmr_adrc.simulation import simulate


def study_table(n: int, controller: str, duration: float, seed: int) -> dict:
    return {
        "name": "bench",
        "scenario": "paper",
        "controllers": [controller],
        "seed": seed,
        "samples": n,
        "set": {"duration": duration},
        "param": [
            {"name": "slip", "keys": ["slip.mu_t", "slip.mu_s", "slip.mu_w"], "uniform": [0.0, 0.8]},
            {"name": "wind", "keys": ["disturbance.x.amplitude", "disturbance.y.amplitude"], "uniform": [0.0, 4.0]},
            {"name": "x0", "key": "initial.x", "normal": [1.0, 0.2]},
            {"name": "y0", "key": "initial.y", "normal": [1.0, 0.2]},
        ],
    }


@njit(nogil=True, error_model="numpy")  # compiled in each run (a benchmark, not a package kernel)
def hand_fused(V, ref, N, T, lam1, lam2, l1, l2, l3, v_min, wind_off, wind_f, after, out):
    """The paper's FBADRC closed loop written by hand, one run per row of V, rmse_after into out.

    ``V[i] = [mu_t, mu_s, mu_w, wind amplitude x, wind amplitude y, x0, y0, theta0, v0]``;
    dt = T (one RK4 step per sample, as in the paper scenario); the wind
    ``offset + a sin(f t)`` on each axis, its sines computed once per stage time.
    """
    hT = 0.5 * T
    for i in range(V.shape[0]):
        mt, ms, mw, ax, ay, x, y, th, v = V[i]
        zx0, zx1, zx2 = x, v * np.cos(th), 0.0  # ESO start: measured position, nominal velocity
        zy0, zy1, zy2 = y, v * np.sin(th), 0.0
        sse = 0.0
        for k in range(N):
            t = k * T
            c, s = np.cos(th), np.sin(th)
            # current-form ESO: correct with the measured position
            ex_, ey_ = x - zx0, y - zy0
            px, vx, tx = zx0 + l1 * ex_, zx1 + l2 * ex_, zx2 + l3 * ex_
            py, vy, ty = zy0 + l1 * ey_, zy1 + l2 * ey_, zy2 + l3 * ey_
            r = ref[k]
            nu1 = r[4] + lam2 * (r[2] - vx) + lam1 * (r[0] - px) - tx
            nu2 = r[5] + lam2 * (r[3] - vy) + lam1 * (r[1] - py) - ty
            vr = v if v > v_min else (v_min if v >= 0.0 else (v if v < -v_min else -v_min))
            u1 = c * nu1 + s * nu2
            u2 = (-s * nu1 + c * nu2) / vr
            a1, a2 = c * u1 - v * s * u2, s * u1 + v * c * u2
            # ESO prediction: exact ZOH of the chain
            zx0, zx1, zx2 = px + T * vx + 0.5 * T * T * (tx + a1), vx + T * (tx + a1), tx
            zy0, zy1, zy2 = py + T * vy + 0.5 * T * T * (ty + a2), vy + T * (ty + a2), ty
            e2 = (r[0] - x) ** 2 + (r[1] - y) ** 2
            if k >= after:
                sse += e2
            if k == N - 1:
                break
            # RK4 of (24)+(13), inputs held, wind inline
            s0, sm, s1 = np.sin(wind_f * t), np.sin(wind_f * (t + hT)), np.sin(wind_f * (t + T))
            d0x, dmx, d1x = wind_off + ax * s0, wind_off + ax * sm, wind_off + ax * s1
            d0y, dmy, d1y = wind_off + ay * s0, wind_off + ay * sm, wind_off + ay * s1
            a = 1.0 + mt
            k1x, k1y, k1t = a * v * c + ms * v * s + d0x, a * v * s - ms * v * c + d0y, u2 + mw * v
            th2, v2 = th + hT * k1t, v + hT * u1
            c2, s2 = np.cos(th2), np.sin(th2)
            k2x, k2y, k2t = a * v2 * c2 + ms * v2 * s2 + dmx, a * v2 * s2 - ms * v2 * c2 + dmy, u2 + mw * v2
            th3, v3 = th + hT * k2t, v + hT * u1
            c3, s3 = np.cos(th3), np.sin(th3)
            k3x, k3y, k3t = a * v3 * c3 + ms * v3 * s3 + dmx, a * v3 * s3 - ms * v3 * c3 + dmy, u2 + mw * v3
            th4, v4 = th + T * k3t, v + T * u1
            c4, s4 = np.cos(th4), np.sin(th4)
            k4x, k4y, k4t = a * v4 * c4 + ms * v4 * s4 + d1x, a * v4 * s4 - ms * v4 * c4 + d1y, u2 + mw * v4
            x += T / 6.0 * (k1x + 2.0 * k2x + 2.0 * k3x + k4x)
            y += T / 6.0 * (k1y + 2.0 * k2y + 2.0 * k3y + k4y)
            th += T / 6.0 * (k1t + 2.0 * k2t + 2.0 * k3t + k4t)
            v += T * u1
        out[i] = np.sqrt(sse / max(1, N - after))


def _fused_inputs(study):
    """The hand-fused kernel's arrays for the study's variants (paper base, bench_batch's params)."""
    from wmr_adrc.simulation.setup import initial_condition, metrics_start, reference_samples

    base = scenario_from_dict(study.base)
    ic = initial_condition(base)
    vals = study.variant_values(range(study.n_variants))
    V = np.array([[sl, sl, sl, w, w, x0, y0, ic.theta, ic.v] for sl, w, x0, y0 in vals])
    g = base.gains
    beta = np.exp(-g.observer_bandwidth * base.sample_time)
    T = base.sample_time
    lg = (1 - beta**3, 1.5 / T * (1 - beta) ** 2 * (1 + beta), (1 - beta) ** 3 / T**2)
    wind = base.disturbance_x
    return dict(
        V=V,
        ref=reference_samples(base),
        N=base.n_samples,
        T=T,
        lam1=g.controller_bandwidth**2,
        lam2=2 * g.damping * g.controller_bandwidth,
        l1=lg[0],
        l2=lg[1],
        l3=lg[2],
        v_min=g.v_min,
        wind_off=wind.offset,
        wind_f=wind.sinusoids[0][1],
        after=metrics_start(base),
    )


def _run_fused(inp: dict, workers: int) -> tuple[float, float, np.ndarray]:
    """(wall, process CPU) of the hand-fused kernel over all variants on ``workers`` threads."""
    from concurrent.futures import ThreadPoolExecutor

    V = inp["V"]
    out = np.zeros(V.shape[0])
    rest = {k: v for k, v in inp.items() if k != "V"}
    parts = [p for p in np.array_split(np.arange(V.shape[0]), 8 * workers) if p.size]
    t0, c0 = time.perf_counter(), time.process_time()
    with ThreadPoolExecutor(workers) as ex:
        list(ex.map(lambda ix: hand_fused(V[ix[0] : ix[-1] + 1], out=out[ix[0] : ix[-1] + 1], **rest), parts))
    return time.perf_counter() - t0, time.process_time() - c0, out


def _cpu(fn) -> float:
    t = time.thread_time()
    fn()
    return time.thread_time() - t


def peak_mb() -> float:
    return resource.getrusage(resource.RUSAGE_SELF).ru_maxrss / 1024.0


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--variants", type=int, default=10000)
    ap.add_argument("--controller", default="fbadrc", choices=("fbtc", "fsmc", "fbadrc"))
    ap.add_argument("--workers", type=int, default=None, help="threads (default: the cores available)")
    ap.add_argument("--loop", type=int, default=200, help="variants for the single-run Python loop")
    ap.add_argument("--duration", type=float, default=10.0, help="scenario duration [s] (paper: 10)")
    ap.add_argument("--seed", type=int, default=0)
    add_arguments(ap)
    runs = run_and_save("bench_batch", measure, ap.parse_args(argv), UNITS)
    return 0 if all(r["same_as_loop"] for r in runs) else 1


UNITS = {
    "wall_s": "s",
    "msteps_per_s": "M/s",
    "cores_busy": "cores",
    "peak_mb": "MB",
    "loop_ms_per_run": "ms",
    "ratio_loop": "x",
    "kernel_ms_per_run_one_core": "ms",
    "msteps_per_cpu_s": "M/s",
    "fused_msteps_per_s": "M/s",
    "fused_cores_busy": "cores",
    "fused_msteps_per_cpu_s": "M/s",
    "ratio_fused": "x",
    "ratio_fused_cpu": "x",
    "ratio_fused_one_core": "x",
}


def measure(args) -> dict:
    """One run of the benchmark; the numbers of the README table."""
    load0 = os.getloadavg()[0]
    study = study_from_table(study_table(args.variants, args.controller, args.duration, args.seed))
    steps = study.n_runs * scenario_from_dict(study.base).n_samples
    # warm-up: compile / load the cached kernels outside the timing
    warm = study_from_table(study_table(4, args.controller, 2.5, args.seed))
    with tempfile.TemporaryDirectory() as tmp:
        run_study(warm, os.path.join(tmp, "warm"), workers=args.workers, progress=False, figures=False)
        mem0 = peak_mb()
        t0, c0 = time.perf_counter(), time.process_time()
        res = run_study(study, os.path.join(tmp, "bench"), workers=args.workers, progress=None, figures=False)
        wall, cpu = time.perf_counter() - t0, time.process_time() - c0
    mem = peak_mb()
    status = res.table.column("status").to_pylist()
    ok = sum(s == "ok" for s in status)

    # the single-run simulator, looped in Python over the first variants of the same study
    n_loop = min(args.loop, study.n_variants)
    vals = study.variant_values(range(n_loop))
    scns = [scenario_from_dict(apply_overrides(study.base, study.overrides(v))) for v in vals]
    simulate(scns[0], args.controller, record=False)
    t1 = time.perf_counter()
    loop_metrics = [simulate(s, args.controller, record=False).metrics for s in scns]
    loop_wall = time.perf_counter() - t1
    per_run = loop_wall / n_loop
    rows = res.table.slice(0, n_loop).column("rmse_after").to_pylist()
    same = all(a == b["rmse_after"] for a, b in zip(rows, loop_metrics))

    # per core, free of the machine's other load: the compiled driver on 50 of the variants, one
    # thread, best of 5 (thread CPU time)
    b = VariantBuilder(study.base, study.base_dir, study.controllers)
    chunk = [(b.build(study.overrides(v)), 0) for v in study.variant_values(range(min(50, study.n_variants)))]
    best = min(_cpu(lambda: run_packed(chunk)) for _ in range(5)) / len(chunk)
    build = _cpu(lambda: [b.build(study.overrides(v)) for v in vals[:50]]) / min(50, n_loop)

    workers = args.workers or len(os.sched_getaffinity(0))
    print(
        f"batch: {study.n_runs} runs x {steps // study.n_runs} controller steps ({args.controller}, "
        f"{args.duration:g} s at 1 kHz), {workers} threads, {ok} ok / {study.n_runs - ok} failed"
    )
    print(f"  wall {wall:.2f} s   {steps / wall / 1e6:.2f} M controller steps/s   {study.n_runs / wall:.0f} runs/s")
    print(
        f"  CPU {cpu:.2f} s ({cpu / wall:.2f} cores busy; {steps / cpu / 1e6:.2f} M steps per CPU-second; "
        f"load average before: {load0:.2f})"
    )
    print(f"  peak memory (max RSS) {mem:.0f} MB (after warm-up {mem0:.0f} MB)")
    print(f"simulate(record=False) looped in Python over {n_loop} of the same variants:")
    print(
        f"  {per_run * 1e3:.2f} ms/run   {steps / study.n_runs / per_run / 1e6:.2f} M controller steps/s   "
        f"(whole study: {per_run * study.n_runs:.1f} s)"
    )
    print(
        f"per core (one thread, best of 5): kernel {best * 1e3:.3f} ms/run = "
        f"{steps / study.n_runs / best / 1e6:.2f} M controller steps/s, variant building {build * 1e3:.3f} ms; "
        f"on {workers} idle cores: ~{study.n_runs * (best + build) / workers:.1f} s"
    )
    print(f"ratio batch / loop: {per_run * study.n_runs / wall:.1f}x   (same rmse_after bit for bit: {same})")

    # right after the pipeline, on the same threads: the hand-fused kernel of the same loop
    inp = _fused_inputs(study)
    _run_fused(dict(inp, V=inp["V"][:4]), 1)  # compile outside the timing
    fwall, fcpu, rm = _run_fused(inp, workers)
    ours = np.array(res.table.column("rmse_after").to_pylist(), dtype=float)
    agree = float(np.max(np.abs(ours - rm) / np.maximum(ours, 1e-12)))
    print(f"hand-fused kernel of the same loop, {workers} threads (load average now {os.getloadavg()[0]:.2f}):")
    for name, w_, c_ in (("pipeline", wall, cpu), ("hand-fused", fwall, fcpu)):
        print(
            f"  {name:<10} {steps / w_ / 1e6:6.2f} M steps/s   {c_ / w_:.2f} cores busy   "
            f"{steps / c_ / 1e6:6.2f} M steps per CPU-second"
        )
    print(
        f"  ratio pipeline / hand-fused: throughput {fwall / wall:.2f}, per CPU-second {fcpu / cpu:.2f}   "
        f"(rmse_after agree to {agree:.1e} relative)"
    )
    # per core, free of the machine's other load: both on the same 50 variants, one thread, best of 5
    n50 = len(chunk)
    rest = {k: v for k, v in inp.items() if k != "V"}
    V50, o50 = np.ascontiguousarray(inp["V"][:n50]), np.zeros(n50)
    fbest = min(_cpu(lambda: hand_fused(V50, out=o50, **rest)) for _ in range(5)) / n50  # on this thread
    print(
        f"  per core (one thread, best of 5, thread CPU time): kernel {best * 1e3:.3f} ms/run, hand-fused "
        f"{fbest * 1e3:.3f} ms/run: ratio pipeline kernel / hand-fused {fbest / best:.2f}"
    )
    return {
        "msteps_per_cpu_s": steps / cpu / 1e6,
        "fused_msteps_per_s": steps / fwall / 1e6,
        "fused_cores_busy": fcpu / fwall,
        "fused_msteps_per_cpu_s": steps / fcpu / 1e6,
        "ratio_fused": fwall / wall,
        "ratio_fused_cpu": fcpu / cpu,
        "ratio_fused_one_core": fbest / best,
        "variants": args.variants,
        "runs": study.n_runs,
        "wall_s": wall,
        "msteps_per_s": steps / wall / 1e6,
        "cores_busy": cpu / wall,
        "peak_mb": mem,
        "loop_ms_per_run": per_run * 1e3,
        "ratio_loop": per_run * study.n_runs / wall,
        "kernel_ms_per_run_one_core": best * 1e3,
        "same_as_loop": same,
    }


if __name__ == "__main__":
    sys.exit(main())
