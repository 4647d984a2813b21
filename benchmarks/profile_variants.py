"""Where building one batch variant goes, per phase (issue 12): the Python part of a run.

``bench_batch.py``'s Monte Carlo (slip, wind amplitudes and start position drawn per
variant) is built phase by phase with the very functions :class:`VariantBuilder.build`
calls, each timed alone over the same variants (microseconds per variant, the best of
``--repeat`` passes, this thread's CPU time):

- the dict copy along the varied keys (``apply_overrides``);
- the validation: ``scenario_from_dict`` with the base's untouched sections reused
  (``known=``), split into the varied sections (``Slip``, ``Initial``, the two wind
  ``Signal`` s) and the scenario's own construction (its cross-field checks and the
  controller settings);
- the kernel arrays: initial condition, ``cp``, the start-speed check, ``sp``/``si``,
  the observer start ``cs``, the packed wind signals;
- ``build`` whole; then, per variant of a study chunk, packing the chunk's runs and its
  rows table; and the kernel run of the same variant (one core) to compare with.

This is the work that holds the GIL: while one thread builds, it cannot run on another.

Usage: python benchmarks/profile_variants.py [--variants 2000] [--repeat 3]
"""

from __future__ import annotations

import argparse
import dataclasses
import time

from bench_batch import study_table
from wmr_adrc.batch import study_from_table
from wmr_adrc.batch.chunk import RanChunk, build_chunk, chunk_table
from wmr_adrc.batch.driver import pack_runs, run_packed, run_packs
from wmr_adrc.batch.overrides import apply_overrides
from wmr_adrc.batch.variants import VariantBuilder
from wmr_adrc.scenario.io import SECTIONS, scenario_from_dict
from wmr_adrc.settings import Scenario
from wmr_adrc.settings.scenario import signal_from_config
from wmr_adrc.simulation.setup import (
    check_start_speed,
    controller_params,
    controller_state,
    initial_condition,
    observers,
    sim_params,
)


def per_variant_us(fn, n: int, repeat: int) -> float:
    fn(0)
    best = float("inf")
    for _ in range(repeat):
        t = time.thread_time()
        for i in range(n):
            fn(i)
        best = min(best, time.thread_time() - t)
    return best / n * 1e6


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--variants", type=int, default=2000)
    ap.add_argument("--repeat", type=int, default=3)
    a = ap.parse_args(argv)
    n = a.variants
    study = study_from_table(study_table(n, "fbadrc", 10.0, 0))
    b = VariantBuilder(study.base, study.base_dir, study.controllers)
    ovs = [study.overrides(v) for v in study.variant_values(range(n))]
    ds = [apply_overrides(b.base, o) for o in ovs]

    def scn(i):
        return scenario_from_dict(ds[i], b.base_dir, reference=b._base_ref, known=b._known)

    scns = [scn(i) for i in range(n)]
    ics = [initial_condition(s) for s in scns]
    obs = observers(scns[0])
    cp = controller_params(scns[0], "fbadrc")
    kw0 = {f.name: getattr(scns[0], f.name) for f in dataclasses.fields(scns[0])}
    slip, initial = SECTIONS["slip"], SECTIONS["initial"]
    rows = [
        ("dict copy along the varied keys", lambda i: apply_overrides(b.base, ovs[i])),
        ("validation: scenario_from_dict", scn),
        ("  Slip section", lambda i: slip(**ds[i]["slip"])),
        ("  Initial section", lambda i: initial(**ds[i]["initial"])),
        ("  two wind Signals", lambda i: [signal_from_config(f"dist.{a}", ds[i]["disturbance"][a]) for a in "xy"]),
        ("  Scenario(...) itself", lambda i: Scenario(**kw0)),
        ("arrays: initial condition", lambda i: initial_condition(scns[i])),
        ("arrays: cp (controller_params)", lambda i: controller_params(scns[i], "fbadrc")),
        ("arrays: start-speed check", lambda i: check_start_speed(scns[i], ics[i].v, cp=cp)),
        ("arrays: sp, si (sim_params)", lambda i: sim_params(scns[i], ics[i])),
        ("arrays: cs (controller_state)", lambda i: controller_state(ics[i], obs)),
        ("arrays: packed wind signals", lambda i: (scns[i].disturbance_x.pack(), scns[i].disturbance_y.pack())),
        ("build() whole", lambda i: b.build(ovs[i])),
    ]
    print(f"building one variant of bench_batch's Monte Carlo, {n} variants, us per variant (best of {a.repeat}):")
    for label, fn in rows:
        print(f"  {label:34s} {per_variant_us(fn, n, a.repeat):7.1f}")
    # the rest of a chunk's Python work: packing its runs, its rows table (study chunks)
    vpc = study.variants_per_chunk
    chunks = [build_chunk(study, b, c) for c in range(study.n_chunks)]
    ran = [RanChunk(M=run_packs(bc.packed), physics={}, series={}) for bc in chunks]
    per_chunk = [
        ("packing a chunk (pack_runs)", lambda c: pack_runs([(v, 0) for v in chunks[c].built])),
        ("its rows table (chunk_table)", lambda c: chunk_table(study, chunks[c], ran[c])),
    ]
    for label, fn in per_chunk:
        print(f"  {label:34s} {per_variant_us(fn, len(chunks), a.repeat) / vpc:7.1f}")
    built = [(b.build(o), 0) for o in ovs[:50]]
    run_packed(built)
    t = time.thread_time()
    run_packed(built)
    print(f"  {'kernel run of one variant':34s} {(time.thread_time() - t) / len(built) * 1e6:7.1f}   (one core)")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
