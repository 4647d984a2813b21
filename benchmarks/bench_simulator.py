"""Time one paper-scenario run (10 s at 1 kHz) against python-control and scipy.

The same closed loop (FBADRC (47) with the ESO (37)-(41), uncertain plant (24)+(13),
Section 5 values) is simulated three ways, in this one process:

1. wmr_adrc's compiled kernel (RK4 at dt = 1 ms, controller sampled every 1 ms);
2. python-control: the continuous closed loop as one ``control.nlsys``, simulated with
   ``control.input_output_response`` (scipy RK45 underneath, rtol 1e-6);
3. scipy: the same continuous right-hand side with ``solve_ivp`` (RK45, rtol 1e-6).

2 and 3 are an independent Python implementation of the same equations (not the
project's code), so the printed rmse_after values also cross-check the simulator.
Also measured: a fresh process's start-up (import + load compiled code from the cache +
first run), and, with an empty cache, the cold compile.

Usage: python benchmarks/bench_simulator.py [--repeat N] [--scenario NAME|FILE] [--skip-cold]
[--repeats R] [--json PATH] (``--repeat``: timed kernel calls in a run; ``--repeats``: whole runs,
for medians and spread; the cold compile is measured in the first run only).
"""

from __future__ import annotations

import argparse
import os
import subprocess
import sys
import tempfile
import time

import numpy as np

from results import add_arguments, run_and_save


def continuous_closed_loop(s):
    """RHS of the continuous FBADRC closed loop, written from the paper, in numpy."""
    ref = s.reference
    g = s.gains
    lam1, lam2 = g.controller_bandwidth**2, 2 * g.damping * g.controller_bandwidth  # (22)
    wo = g.observer_bandwidth
    L = np.array([3 * wo, 3 * wo**2, wo**3])  # (41)
    mt, ms, mw = s.slip.mu_t, s.slip.mu_s, s.slip.mu_w
    dx, dy = s.disturbance_x, s.disturbance_y
    vmin = g.v_min

    def rhs(t, q):
        x, y, th, v = q[:4]
        zx, zy = q[4:7], q[7:10]
        c, sn = np.cos(th), np.sin(th)
        d = ref.derivatives(t, 2)[:, :, 0]  # flat outputs and derivatives, (order, axis)
        nu1 = d[2, 0] + lam2 * (d[1, 0] - zx[1]) + lam1 * (d[0, 0] - zx[0]) - zx[2]  # (45)
        nu2 = d[2, 1] + lam2 * (d[1, 1] - zy[1]) + lam1 * (d[0, 1] - zy[0]) - zy[2]  # (46)
        vr = v if abs(v) >= vmin else (vmin if v >= 0 else -vmin)
        u1 = c * nu1 + sn * nu2  # (47) = B_r^-1 nu
        u2 = (-sn * nu1 + c * nu2) / vr
        a1, a2 = c * u1 - v * sn * u2, sn * u1 + v * c * u2  # B_r u fed to the ESO
        xd = c * v + mt * v * c + ms * v * sn + dx.offset + sum(a * np.sin(f * t + p) for a, f, p in dx.sinusoids)
        yd = sn * v + mt * v * sn - ms * v * c + dy.offset + sum(a * np.sin(f * t + p) for a, f, p in dy.sinusoids)
        dzx = np.array([zx[1] + L[0] * (x - zx[0]), zx[2] + a1 + L[1] * (x - zx[0]), L[2] * (x - zx[0])])  # (37)
        dzy = np.array([zy[1] + L[0] * (y - zy[0]), zy[2] + a2 + L[1] * (y - zy[0]), L[2] * (y - zy[0])])  # (38)
        return np.concatenate([[xd, yd, u2 + mw * v, u1], dzx, dzy])

    th0, v0 = np.deg2rad(s.initial.theta_deg), float(ref.flat_state(0.0)["v"][0])
    x0 = np.array(
        [s.initial.x, s.initial.y, th0, v0, s.initial.x, v0 * np.cos(th0), 0, s.initial.y, v0 * np.sin(th0), 0]
    )
    return rhs, x0, ref


def rmse_after(t, x, y, ref, after):
    p = ref(t)
    e = np.hypot(p[0] - x, p[1] - y)
    sel = t >= after
    return float(np.sqrt(np.mean(e[sel] ** 2)))


def fresh_process(env_extra=None) -> float:
    code = (
        "import time; t0 = time.perf_counter();"
        "from wmr_adrc.scenario import load_scenario; from wmr_adrc.simulation import simulate;"
        "simulate(load_scenario('paper'), 'fbadrc'); print(time.perf_counter() - t0)"
    )
    env = dict(os.environ, **(env_extra or {}))
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, env=env, check=True)
    return float(out.stdout.strip().splitlines()[-1])


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--repeat", type=int, default=30)
    ap.add_argument("--skip-cold", action="store_true", help="skip the cold-compile measurement")
    ap.add_argument("--scenario", default="paper", help="built-in name or TOML file (default paper)")
    add_arguments(ap)
    run_and_save("bench_simulator", measure, ap.parse_args(argv), UNITS)


UNITS = {
    "kernel_ms": "ms",
    "kernel_min_ms": "ms",
    "simulate_ms": "ms",
    "python_control_ms": "ms",
    "scipy_ms": "ms",
    "ratio_python_control": "x",
    "ratio_scipy": "x",
    "startup_s": "s",
    "cold_s": "s",
    "rmse_after_m": "m",
    "python_control_rmse_after_m": "m",
    "scipy_rmse_after_m": "m",
}


def measure(args) -> dict:
    """One run of the benchmark; the numbers of the README table."""
    import control as ct
    from scipy.integrate import solve_ivp

    from wmr_adrc.scenario import load_scenario
    from wmr_adrc.simulation import kernel as K
    from wmr_adrc.simulation import simulate
    from wmr_adrc.simulation.setup import run_arrays

    s = load_scenario(args.scenario)
    ra = run_arrays(s, "fbadrc")
    rec = np.zeros((s.n_samples, len(K.REC)))
    m = np.zeros(len(K.M))
    K.run_closed_loop(*ra.kernel_args(rec, m))  # warm-up
    ts = []
    for _ in range(args.repeat):
        t0 = time.perf_counter()
        K.run_closed_loop(*ra.kernel_args(rec, m))
        ts.append(time.perf_counter() - t0)
    ours = float(np.median(ts))
    ours_min = float(np.min(ts))
    ts_full = []
    for _ in range(max(3, args.repeat // 5)):
        t0 = time.perf_counter()
        r = simulate(s, "fbadrc")
        ts_full.append(time.perf_counter() - t0)
    ours_full = float(np.median(ts_full))
    ours_rmse = r.metrics["rmse_after"]

    rhs, x0, refs = continuous_closed_loop(s)
    t_eval = np.arange(s.n_samples) * s.sample_time

    sys_ = ct.nlsys(lambda t, x, u, p: rhs(t, x), None, inputs=0, states=10, outputs=10, name="wmr")
    t0 = time.perf_counter()
    resp = ct.input_output_response(
        sys_, T=t_eval, X0=x0, solve_ivp_method="RK45", solve_ivp_kwargs={"rtol": 1e-6, "atol": 1e-9}
    )
    t_ct = time.perf_counter() - t0
    ct_rmse = rmse_after(resp.time, resp.states[0], resp.states[1], refs, s.metrics.after)

    t0 = time.perf_counter()
    sol = solve_ivp(rhs, (0, s.duration), x0, t_eval=t_eval, method="RK45", rtol=1e-6, atol=1e-9)
    t_sp = time.perf_counter() - t0
    sp_rmse = rmse_after(sol.t, sol.y[0], sol.y[1], refs, s.metrics.after)

    warm = fresh_process()
    cold = None
    if not args.skip_cold:
        with tempfile.TemporaryDirectory() as d:
            cold = fresh_process({"NUMBA_CACHE_DIR": d})
        args.skip_cold = True  # once per invocation (--repeats): it takes tens of seconds

    print(
        f"{s.name} scenario, FBADRC, {s.duration:g} s, dt = sample_time = {s.sample_time:g} s, {os.cpu_count()} cores"
    )
    print(f"{'simulator':<44} {'time [ms]':>10} {'ratio':>8} {'rmse_after [m]':>15}")
    print(f"{f'wmr_adrc kernel (median of {args.repeat})':<44} {ours * 1e3:>10.2f} {1.0:>8.1f} {ours_rmse:>15.4f}")
    print(f"{f'wmr_adrc kernel (fastest of {args.repeat})':<44} {ours_min * 1e3:>10.2f} {ours_min / ours:>8.1f}")
    print(f"{'wmr_adrc simulate() incl. setup + record':<44} {ours_full * 1e3:>10.2f} {ours_full / ours:>8.1f}")
    print(f"{'python-control input_output_response':<44} {t_ct * 1e3:>10.1f} {t_ct / ours:>8.0f} {ct_rmse:>15.4f}")
    print(f"{'scipy solve_ivp RK45':<44} {t_sp * 1e3:>10.1f} {t_sp / ours:>8.0f} {sp_rmse:>15.4f}")
    print(f"fresh process, compiled code from cache: import + first run {warm:.2f} s")
    if cold is not None:
        print(f"fresh process, empty cache (cold compile): import + first run {cold:.2f} s")
    print(f"load average during the run: {os.getloadavg()[0]:.2f} (shared machine: compare ratios, not times)")
    print(
        f"target: kernel <= 5 ms (median) -> {'met' if ours <= 5e-3 else 'NOT met'}; "
        f"start-up <= 3 s -> {'met' if warm <= 3 else 'NOT met'}"
    )
    return {
        "kernel_ms": ours * 1e3,
        "kernel_min_ms": ours_min * 1e3,
        "simulate_ms": ours_full * 1e3,
        "python_control_ms": t_ct * 1e3,
        "scipy_ms": t_sp * 1e3,
        "ratio_python_control": t_ct / ours,
        "ratio_scipy": t_sp / ours,
        "startup_s": warm,
        "cold_s": cold,
        "rmse_after_m": ours_rmse,
        "python_control_rmse_after_m": ct_rmse,
        "scipy_rmse_after_m": sp_rmse,
    }


if __name__ == "__main__":
    main()
