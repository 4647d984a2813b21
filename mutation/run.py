"""The mutation check over the modules of the equations (``make mutation``).

Reads ``mutation/config.toml`` (modules, the tests each runs, operators left out) and
``mutation/equivalent.toml`` (equivalent mutants, a reason each), generates the mutants
with cosmic-ray, applies them one at a time in place (cosmic-ray restores the file
after each), runs the module's tests through ``mutation/run_tests.py`` (fresh numba
cache per mutant), and prints the surviving mutants and the score

    score = killed / (killed + surviving, equivalent mutants excluded).

Sessions (cosmic-ray work databases) are kept in ``out/mutation/``: an interrupted run
resumes where it stopped; a module whose source, tests or settings changed starts
over. Exit status 1 when a mutant that is not listed as equivalent survives.

Usage::

    python mutation/run.py                      # every module of the config
    python mutation/run.py --module laws        # the entry named "laws" (or entries whose path contains it)
    python mutation/run.py --limit 20           # at most 20 new mutants per module, spread over it (a sample)
    python mutation/run.py --retest             # only the survivors again, after new tests
    python mutation/run.py --report             # print the last results only
"""

from __future__ import annotations

import argparse
import fnmatch
import hashlib
import json
import re
import signal
import sys
import time
import tomllib
from dataclasses import dataclass
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
HERE = Path(__file__).resolve().parent
SESSIONS = ROOT / "out" / "mutation"


@dataclass(frozen=True)
class Equivalent:
    module: str
    operator: str
    line: str  # the source line, stripped
    col: int | None
    reason: str
    mutant: str | None = None  # the mutated line, stripped: tells apart mutants at one token (+1 / -1)
    pattern: bool = False  # operator and line are shell-style patterns (fnmatch), not literal text

    def matches(self, module: str, operator: str, line: str, col: int) -> bool:
        """With ``pattern``, ``operator`` and ``line`` are shell-style patterns (every ``|`` line: ``*|*``)."""
        same = fnmatch.fnmatchcase if self.pattern else str.__eq__
        return (
            self.module in (module, "*")
            and same(operator, self.operator)
            and same(line, self.line)
            and (self.col is None or self.col == col)
        )


def find_equivalent(eqs: list[Equivalent], module: str, m, lines: list[str]) -> Equivalent | None:
    """The entry of equivalent.toml that describes mutation ``m`` of ``module``, if any."""
    text, col = _line_of(lines, m)
    hits = [e for e in eqs if e.matches(module, m.operator_name, text, col)]
    for e in hits:
        if e.mutant is None:
            return e
    if hits:
        import cosmic_ray.plugins
        from cosmic_ray.mutating import mutate_code

        op = cosmic_ray.plugins.get_operator(m.operator_name)(**(m.operator_args or {}))
        mutated = mutate_code("\n".join(lines) + "\n", op, m.occurrence)
        new = mutated.splitlines()[m.start_pos[0] - 1].strip() if mutated else None
        return next((e for e in hits if e.mutant.strip() == new), None)
    return None


def load_config(path: Path):
    cfg = tomllib.loads(path.read_text())
    check = cfg.get("check", {})
    eq_path = ROOT / check.get("equivalent", "mutation/equivalent.toml")
    eqs = []
    if eq_path.exists():
        for e in tomllib.loads(eq_path.read_text()).get("equivalent", []):
            if not e.get("reason", "").strip():
                raise SystemExit(f"{eq_path}: an equivalent mutant needs a reason: {e}")
            line = e["line"].strip()
            args = (e["module"], e["operator"], line, e.get("col"), e["reason"], e.get("mutant"))
            eqs.append(Equivalent(*args, pattern=e.get("pattern", False)))
    return check, cfg.get("module", []), eqs


def _line_of(source_lines: list[str], mutation) -> tuple[str, int]:
    line_no, col = mutation.start_pos
    line = source_lines[line_no - 1]
    return line.strip(), col - (len(line) - len(line.lstrip()))


def _label(module: dict) -> str:
    return f"{module['path']} [{module['name']}]" if module.get("name") else module["path"]


def _order(item):
    (m,) = item.mutations
    return m.start_pos, m.operator_name


def _fingerprints(module: dict, check: dict) -> tuple[str, str]:
    """(mutants, tests): the mutants depend on the source, the functions and the operators;
    a change of the tests only re-runs the mutants that survived."""
    src = hashlib.sha1((ROOT / module["path"]).read_bytes())
    src.update(json.dumps([module.get("functions"), check.get("exclude-operators")], sort_keys=True).encode())
    tests = hashlib.sha1()
    for t in module["tests"]:
        tests.update(t.encode())
        f = ROOT / t.split("::")[0]
        if f.exists():
            tests.update(f.read_bytes())
    for helper in sorted((ROOT / "tests").glob("_*.py")) + [ROOT / "tests" / "conftest.py"]:
        if helper.exists():
            tests.update(helper.read_bytes())
    return src.hexdigest(), tests.hexdigest()


def _session_paths(module: dict) -> tuple[Path, Path]:
    slug = module.get("name") or module["path"].replace("/", "_").removesuffix(".py")
    return SESSIONS / f"{slug}.sqlite", SESSIONS / f"{slug}.json"


def _test_command(module: dict) -> str:
    return " ".join([sys.executable, str(HERE / "run_tests.py"), *module["tests"]])


def init_session(module: dict, check: dict, db_path: Path, meta_path: Path) -> None:
    from cosmic_ray.commands import init
    from cosmic_ray.work_db import WorkDB, use_db
    from cosmic_ray.work_item import WorkerOutcome, WorkResult

    SESSIONS.mkdir(parents=True, exist_ok=True)
    if db_path.exists():
        db_path.unlink()
    exclude = re.compile("|".join(f"(?:{e})" for e in check.get("exclude-operators", [])) or r"(?!x)x")
    functions = module.get("functions")
    with use_db(str(db_path), WorkDB.Mode.create) as db:
        init([ROOT / module["path"]], db, {})
        for item in db.work_items:
            (m,) = item.mutations
            why = None
            if exclude.match(m.operator_name):
                why = "operator left out (config.toml)"
            elif functions is not None and m.definition_name not in functions:
                why = f"outside the listed functions ({m.definition_name})"
            if why:
                db.set_result(item.job_id, WorkResult(output=why, worker_outcome=WorkerOutcome.SKIPPED))
    src_fp, tests_fp = _fingerprints(module, check)
    meta_path.write_text(json.dumps({"source": src_fp, "tests": tests_fp}))


def _forget_survivors(db_path: Path) -> list[str]:
    import sqlite3

    from cosmic_ray.work_db import WorkDB, use_db
    from cosmic_ray.work_item import TestOutcome

    with use_db(str(db_path), WorkDB.Mode.open) as db:
        ids = [item.job_id for item, res in db.completed_work_items if res.test_outcome == TestOutcome.SURVIVED]
    with sqlite3.connect(db_path) as con:  # cosmic-ray's WorkDB has no call to drop one result
        con.executemany("DELETE FROM work_results WHERE job_id = ?", [(i,) for i in ids])
    return ids


def _forget_stale_equivalents(db_path: Path, module: dict, lines: list[str], eqs: list[Equivalent]) -> None:
    """Mutants skipped as equivalent whose entry has left equivalent.toml run again."""
    import sqlite3

    from cosmic_ray.work_db import WorkDB, use_db

    with use_db(str(db_path), WorkDB.Mode.open) as db:
        stale = []
        for item, res in db.completed_work_items:
            (m,) = item.mutations
            if (res.output or "").startswith("equivalent:") and find_equivalent(eqs, module["path"], m, lines) is None:
                stale.append(item.job_id)
    with sqlite3.connect(db_path) as con:
        con.executemany("DELETE FROM work_results WHERE job_id = ?", [(i,) for i in stale])


def baseline(module: dict, timeout: float) -> bool:
    """Whether the module's tests pass without a mutation (else its mutants say nothing)."""
    from cosmic_ray.testing import run_tests
    from cosmic_ray.work_item import TestOutcome

    outcome, output = run_tests(_test_command(module), timeout)
    if outcome != TestOutcome.SURVIVED:
        print(f"  SKIPPED: the tests of {_label(module)} fail without a mutation:\n{output[-3000:]}", flush=True)
        return False
    return True


def run_module(module: dict, check: dict, eqs: list[Equivalent], limit: int | None, retest_only: bool = False) -> None:
    from cosmic_ray.mutating import mutate_and_test
    from cosmic_ray.work_db import WorkDB, use_db
    from cosmic_ray.work_item import WorkerOutcome, WorkResult

    db_path, meta_path = _session_paths(module)
    src_fp, tests_fp = _fingerprints(module, check)
    meta = json.loads(meta_path.read_text()) if meta_path.exists() else {}
    if not db_path.exists() or meta.get("source") != src_fp:
        init_session(module, check, db_path, meta_path)
    elif meta.get("tests") != tests_fp:  # new or changed tests: run the survivors again
        retest = sorted(set(meta.get("retest", [])) | set(_forget_survivors(db_path)))
        meta_path.write_text(json.dumps({"source": src_fp, "tests": tests_fp, "retest": retest}))
    meta = json.loads(meta_path.read_text())
    src_path = ROOT / module["path"]
    original = src_path.read_text()
    lines = original.splitlines()
    _forget_stale_equivalents(db_path, module, lines, eqs)
    timeout = float(check.get("timeout", 180))
    with use_db(str(db_path), WorkDB.Mode.open) as db:
        pending = sorted(db.pending_work_items, key=_order)
        todo = []
        for item in pending:
            (m,) = item.mutations
            eq = find_equivalent(eqs, module["path"], m, lines)
            if eq is not None:
                why = WorkResult(output=f"equivalent: {eq.reason}", worker_outcome=WorkerOutcome.SKIPPED)
                db.set_result(item.job_id, why)
            else:
                todo.append(item)
        if retest_only:  # only the survivors of earlier tests
            todo = [it for it in todo if it.job_id in set(meta.get("retest", []))]
        if limit is not None and len(todo) > limit:  # spread evenly over the module, not its first lines
            todo = [todo[(i * len(todo)) // limit] for i in range(limit)]
        if not todo:
            return
        print(f"{_label(module)}: {len(todo)} mutants to run; tests: {' '.join(module['tests'])}", flush=True)
        if not baseline(module, timeout):
            return
        t_module = time.monotonic()
        try:
            for i, item in enumerate(todo, 1):
                (m,) = item.mutations
                t0 = time.monotonic()
                result = mutate_and_test([m], _test_command(module), timeout)
                db.set_result(item.job_id, result)
                state = result.test_outcome.value if result.test_outcome else result.worker_outcome.value
                print(f"  [{i}/{len(todo)}] {state:10s} {time.monotonic() - t0:5.1f} s  "
                      f"line {m.start_pos[0]} {m.operator_name.removeprefix('core/')}", flush=True)  # fmt: skip
        finally:
            if src_path.read_text() != original:  # cosmic-ray restores it; make sure
                src_path.write_text(original)
        print(f"  {len(todo)} mutants in {time.monotonic() - t_module:.0f} s", flush=True)


def report(modules: list[dict], eqs: list[Equivalent]) -> int:
    from cosmic_ray.work_db import WorkDB, use_db
    from cosmic_ray.work_item import TestOutcome, WorkerOutcome

    killed = survived = equivalent = pending = bad = 0
    survivors = []
    for module in modules:
        db_path, _ = _session_paths(module)
        if not db_path.exists():
            print(f"{_label(module)}: not run yet")
            continue
        lines = (ROOT / module["path"]).read_text().splitlines()
        k = s = e = 0
        with use_db(str(db_path), WorkDB.Mode.open) as db:
            p = len(db.pending_work_items)
            for item, result in db.completed_work_items:
                (m,) = item.mutations
                if result.worker_outcome == WorkerOutcome.SKIPPED:
                    e += (result.output or "").startswith("equivalent:")
                    continue
                if result.worker_outcome != WorkerOutcome.NORMAL or result.test_outcome == TestOutcome.INCOMPETENT:
                    bad += 1  # no mutant could be made, or the tool failed: not a test result
                    continue
                survived_ = result.test_outcome == TestOutcome.SURVIVED
                eq = find_equivalent(eqs, module["path"], m, lines) if survived_ else None
                if result.test_outcome == TestOutcome.SURVIVED and eq is None:
                    s += 1
                    survivors.append((module["path"], m, result.diff))
                elif result.test_outcome == TestOutcome.SURVIVED:
                    e += 1
                else:
                    k += 1
        print(f"{_label(module)}: {k} killed, {s} survived, {e} equivalent, {p} not run")
        killed, survived, equivalent, pending = killed + k, survived + s, equivalent + e, pending + p
    for path, m, diff in survivors:
        print(f"\nSURVIVED {path}:{m.start_pos[0]} {m.operator_name} in {m.definition_name}")
        changed = [ln for ln in (diff or "").splitlines() if ln[:1] in "+-" and ln[:3] not in ("+++", "---")]
        print("\n".join(changed))
    run = killed + survived
    score = f"{100.0 * killed / run:.1f} %" if run else "n/a"
    print(f"\nmutation score {score}: {killed} killed / {run} mutants run "
          f"({survived} survived, {equivalent} equivalent excluded, {pending} not run, "
          f"{bad} not testable)")  # fmt: skip
    return 1 if survived else 0


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--config", type=Path, default=HERE / "config.toml")
    ap.add_argument("--module", action="append", help="only modules whose path contains this (repeatable)")
    ap.add_argument("--limit", type=int, help="at most this many new mutants per module, spread over it")
    ap.add_argument("--retest", action="store_true", help="only run the survivors again (after new tests)")
    ap.add_argument("--report", action="store_true", help="only print the results of earlier runs")
    ap.add_argument("--reset", action="store_true", help="forget earlier results of the selected modules")
    args = ap.parse_args(argv)
    check, modules, eqs = load_config(args.config)
    if args.module:
        names = {m.get("name") for m in modules}
        modules = [m for m in modules
                   if any(s == m.get("name") if s in names else s in m["path"] for s in args.module)]  # fmt: skip
    # a SIGTERM unwinds like Ctrl-C, so the mutated file is restored
    signal.signal(signal.SIGTERM, lambda *_: (_ for _ in ()).throw(KeyboardInterrupt()))
    t0 = time.monotonic()
    if not args.report:
        for module in modules:
            if args.reset:
                for p in _session_paths(module):
                    p.unlink(missing_ok=True)
            run_module(module, check, eqs, args.limit, args.retest)
        print(f"\nran for {time.monotonic() - t0:.0f} s")
    return report(modules, eqs)


if __name__ == "__main__":
    sys.exit(main())
