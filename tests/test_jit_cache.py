"""The kernel cache is never stale, and importing wmr_adrc changes no numba setting."""

from __future__ import annotations

import os
import subprocess
import sys
import textwrap
from pathlib import Path


def test_import_changes_no_numba_setting():
    code = textwrap.dedent("""
        import os, numba
        before = (os.environ.get("NUMBA_CACHE_DIR"), numba.config.CACHE_DIR)
        import wmr_adrc
        import wmr_adrc.simulation.kernel
        print(before == (os.environ.get("NUMBA_CACHE_DIR"), numba.config.CACHE_DIR))
    """)
    env = {k: v for k, v in os.environ.items() if k != "NUMBA_CACHE_DIR"}
    for extra in ({}, {"NUMBA_CACHE_DIR": "/tmp/wmr-adrc-user-cache"}):
        r = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, env=env | extra, check=True)
        assert r.stdout.strip() == "True", r.stderr


def _package(root: Path, inner_value: float, jit: str = "wmr_adrc.jit") -> None:
    """A two-module package whose cached kernel inlines a function of the other module."""
    pkg = root / "inlpkg"
    pkg.mkdir(exist_ok=True)
    (pkg / "__init__.py").write_text("")
    (pkg / "inner.py").write_text(
        textwrap.dedent(f"""
        from {jit} import njit

        @njit(cache=True, inline="always")
        def value(x):
            return x + {inner_value!r}
    """)
    )
    (pkg / "outer.py").write_text(
        textwrap.dedent(f"""
        from {jit} import njit
        from inlpkg.inner import value

        @njit(cache=True)
        def kernel(x):
            return value(x) * 2.0
    """)
    )


def _run(root: Path, env: dict) -> str:
    code = "from inlpkg.outer import kernel; print(kernel(1.0), sum(kernel.stats.cache_hits.values()))"
    r = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, cwd=root, env=env, check=True)
    return r.stdout.split()


def _env(root: Path, cache_dir: Path | None) -> dict:
    env = {k: v for k, v in os.environ.items() if k != "NUMBA_CACHE_DIR"}
    env["PYTHONPATH"] = str(root) + os.pathsep + env.get("PYTHONPATH", "")
    if cache_dir is not None:
        env["NUMBA_CACHE_DIR"] = str(cache_dir)
    return env


def test_plain_numba_runs_a_stale_kernel(tmp_path):
    # the trap the guard exists for (so the test below can fail): numba alone keeps the old kernel
    _package(tmp_path, 1.0, jit="numba")
    env = _env(tmp_path, None)
    assert _run(tmp_path, env) == ["4.0", "0"]
    _package(tmp_path, 2.0, jit="numba")
    assert _run(tmp_path, env) == ["4.0", "1"]  # stale: 2 (1 + 1), not 2 (1 + 2)


def test_an_edited_inlined_function_is_recompiled(tmp_path):
    for cache_dir in (None, tmp_path / "user-cache"):  # beside the sources, or NUMBA_CACHE_DIR set by the user
        root = tmp_path / ("intree" if cache_dir is None else "usercache")
        root.mkdir()
        _package(root, 1.0)
        env = _env(root, cache_dir)
        assert _run(root, env) == ["4.0", "0"]  # compiled
        assert _run(root, env) == ["4.0", "1"]  # loaded from the cache
        _package(root, 2.0)  # edit the inlined function only
        assert _run(root, env) == ["6.0", "0"]  # recompiled
        assert _run(root, env) == ["6.0", "1"]  # and cached again
