"""Compiled NLPs on disk, so a fresh process does not rebuild the planner's derivatives.

Building an NLP (:func:`~wmr_adrc.planning.nlp.build`) costs 0.2-0.4 s, nearly all of it
in CasADi's construction of the exact Jacobian and Hessian, and a fresh process pays it
for every structure. CasADi can generate C code for an IPOPT solver's functions
(``Function.generate_dependencies``) and load an IPOPT solver from the compiled library
(``nlpsol(name, "ipopt", "lib.so", opts)``): a few milliseconds. (Serialising the built
solver with ``Function.save`` does not help: loading the 19 MB file took as long as
building it.)

- **Where.** ``$WMR_ADRC_CACHE_DIR`` if set (empty: no disk cache), else
  ``$XDG_CACHE_HOME/wmr-adrc/planner``, else ``~/.cache/wmr-adrc/planner``; never
  inside the installed package. Nothing global is changed (no environment variable, no
  CasADi option).
- **Key.** A hash of the NLP structure, the CasADi version, and the source of the
  modules that define the NLP, so an edit of the NLP or a CasADi upgrade never loads a
  stale library.
- **When.** A structure not on disk is built in memory as before, and a detached,
  low-priority helper process (``python -m wmr_adrc.planning.compiled``) builds it again,
  generates C, compiles it with ``cc -O1`` (``-O0`` for C beyond :data:`O1_MAX_SOURCE`)
  and publishes it. The next process loads it. (``-O1``: 20 s for the paper's screening
  structure, 4.6 MB of C, against 13 s at ``-O0``, and its 4 screening solves 59 ms
  instead of 89 ms, CasADi's function evaluations 16 ms instead of 40 ms, bit-identical
  solutions; ``-O2`` compiled in 126 s and solved no faster. A structure grown by
  refinement to 28 slots per interval, 13.6 MB of C, took 145 s and 2.5 GB at ``-O1``
  against 33 s and 1.8 GB at ``-O0``.)
- **Safety.** The helper compiles into a private temporary directory and publishes by
  atomic rename (library first, then a JSON record with its SHA-256 and its identity:
  size, modification time in ns, inode and device, which the rename keeps), so
  concurrent writers and readers never see half a file; a lock file keeps two helpers
  from compiling the same structure at once. A reader loads only a library whose record
  names the same structure and whose identity matches (the file published, untouched
  since: no write, truncation or replacement) or, failing that, whose hash matches (a
  copied cache directory; hashing the 6 MB library costs 6-22 ms, which a fresh process
  no longer pays); anything else (missing, corrupt, truncated, stale, failing to load,
  wrong sizes) is ignored and rebuilt.
"""

from __future__ import annotations

import contextlib
import hashlib
import json
import os
import pathlib
import shutil
import subprocess
import sys
import tempfile
import time
from typing import Any

__all__ = ["default_directory", "disk_key", "load", "publish", "schedule"]

#: Version of the on-disk layout (bump to invalidate every cached library).
FORMAT = 1
#: Compiler flags (see the module docstring for the choice of -O1).
CFLAGS = ("-O1", "-fPIC", "-shared")
#: Generated C larger than this [bytes] is compiled with :data:`CFLAGS_LARGE` instead:
#: ``-O1``'s compile time grows faster than the source (4.6 MB: 20 s; 13.6 MB: 145 s), and
#: the large structures (refinement grown to 16+ slots per interval) are rare.
O1_MAX_SOURCE = 10_000_000
CFLAGS_LARGE = ("-O0", "-fPIC", "-shared")
_LOCK_AGE = 900.0  # [s] a lock older than this is taken to be left by a dead helper
_SOURCES = ("nlp.py", "basis.py", "compiled.py")  # the modules that define the NLP and its layout


def default_directory() -> pathlib.Path | None:
    """The user cache directory for compiled NLPs (see the module docstring), or None if disabled."""
    env = os.environ.get("WMR_ADRC_CACHE_DIR")
    if env is not None:
        return pathlib.Path(env).expanduser() if env.strip() else None
    base = os.environ.get("XDG_CACHE_HOME") or os.path.join(os.path.expanduser("~"), ".cache")
    return pathlib.Path(base) / "wmr-adrc" / "planner"


def _source_hash() -> str:
    here = pathlib.Path(__file__).parent
    h = hashlib.sha256()
    for name in _SOURCES:
        h.update((here / name).read_bytes())
    return h.hexdigest()


def disk_key(key: tuple) -> str:
    """File stem for an NLP structure: a hash of it, the CasADi version and the NLP's source."""
    import casadi as ca

    text = json.dumps([FORMAT, ca.CasadiMeta.version(), _source_hash(), list(key)], default=list)
    return hashlib.sha256(text.encode()).hexdigest()[:32]


def _sha256(path: pathlib.Path) -> str:
    h = hashlib.sha256()
    with open(path, "rb") as f:
        for chunk in iter(lambda: f.read(1 << 20), b""):
            h.update(chunk)
    return h.hexdigest()


def _identity(path: pathlib.Path) -> list[int]:
    """Size, modification time [ns], inode and device of a file (kept by an atomic rename)."""
    st = path.stat()
    return [st.st_size, st.st_mtime_ns, st.st_ino, st.st_dev]


def load(directory: pathlib.Path, key: tuple, options: dict, name: str = "wmr_planner") -> Any:
    """The IPOPT solver of structure ``key`` from ``directory``, or None if there is no valid library."""
    import casadi as ca

    try:
        stem = disk_key(key)
        record = json.loads((directory / f"{stem}.json").read_text())
        lib = directory / f"{stem}.so"
        if record.get("format") != FORMAT or record.get("key") != json.loads(json.dumps(list(key), default=list)):
            return None
        if record.get("identity") != _identity(lib) and record.get("sha256") != _sha256(lib):
            return None  # corrupt, truncated or being replaced: rebuild (a helper will rewrite it)
        solver = ca.nlpsol(name, "ipopt", str(lib), options)
    except (OSError, ValueError, RuntimeError, TypeError, KeyError):
        return None
    return solver, lib


def _lock(directory: pathlib.Path, stem: str) -> pathlib.Path | None:
    """Create ``stem.lock`` exclusively (taking over one older than _LOCK_AGE); None if another holds it."""
    path = directory / f"{stem}.lock"
    for _ in range(2):
        try:
            fd = os.open(path, os.O_CREAT | os.O_EXCL | os.O_WRONLY, 0o644)
        except FileExistsError:
            try:
                if time.time() - path.stat().st_mtime < _LOCK_AGE:
                    return None
                path.unlink()
            except OSError:
                return None
            continue
        with os.fdopen(fd, "w") as f:
            f.write(str(os.getpid()))
        return path
    return None


def _lock_age(path: pathlib.Path) -> float:
    """Age [s] of a lock file; inf if there is none."""
    try:
        return time.time() - path.stat().st_mtime
    except OSError:
        return float("inf")


def schedule(directory: pathlib.Path | None, key: tuple, wait: bool = False) -> bool:
    """Start the helper that compiles structure ``key`` into ``directory``; returns whether it started.

    ``wait=True`` runs it to the end (or waits for another helper compiling the same
    structure); otherwise it is detached, at low priority, and this process does not wait.
    """
    if directory is None or shutil.which(os.environ.get("CC", "cc")) is None:
        return False
    try:
        directory.mkdir(parents=True, exist_ok=True)
    except OSError:
        return False
    cmd = [sys.executable, "-m", "wmr_adrc.planning.compiled", str(directory), json.dumps(list(key), default=list)]
    kw: dict[str, Any] = dict(
        stdin=subprocess.DEVNULL, stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL, close_fds=True
    )
    try:
        if wait:
            if subprocess.run(cmd, check=False, **kw).returncode == 0:
                return True
            lock = directory / f"{disk_key(key)}.lock"  # another helper holds it: wait for that one
            while _lock_age(lock) < _LOCK_AGE:
                time.sleep(0.2)
            return (directory / f"{disk_key(key)}.json").exists()
        subprocess.Popen(cmd, start_new_session=True, **kw)
    except OSError:
        return False
    return True


def publish(directory: pathlib.Path, key: tuple) -> pathlib.Path | None:
    """Build structure ``key``, generate C, compile and publish it atomically (the helper's work)."""
    from wmr_adrc.planning.nlp import build

    stem = disk_key(key)
    lock = _lock(directory, stem)
    if lock is None:
        return None  # another helper is on it
    try:
        with tempfile.TemporaryDirectory(dir=directory, prefix=f".{stem}.") as tmpname:
            tmp = pathlib.Path(tmpname)
            nlp = build(key)
            cwd = os.getcwd()
            os.chdir(tmp)  # CasADi writes generated code into the working directory (this process only)
            try:
                nlp.solver.generate_dependencies("wmr_nlp.c")
            finally:
                os.chdir(cwd)
            cc = os.environ.get("CC", "cc")
            flags = CFLAGS if (tmp / "wmr_nlp.c").stat().st_size <= O1_MAX_SOURCE else CFLAGS_LARGE
            subprocess.run(
                [cc, *flags, str(tmp / "wmr_nlp.c"), "-o", str(tmp / "wmr_nlp.so"), "-lm"],
                check=True,
                stdout=subprocess.DEVNULL,
                stderr=subprocess.DEVNULL,
            )
            record = {
                "format": FORMAT,
                "key": json.loads(json.dumps(list(key), default=list)),
                "sha256": _sha256(tmp / "wmr_nlp.so"),
                "identity": _identity(tmp / "wmr_nlp.so"),
                "cflags": list(flags),
            }
            (tmp / "record.json").write_text(json.dumps(record))
            os.replace(tmp / "wmr_nlp.so", directory / f"{stem}.so")  # library first, then its record
            os.replace(tmp / "record.json", directory / f"{stem}.json")
        return directory / f"{stem}.so"
    finally:
        with contextlib.suppress(OSError):
            lock.unlink()


def _key_from_json(text: str) -> tuple:
    k = json.loads(text)
    return tuple(tuple(v) if isinstance(v, list) else v for v in k)


if __name__ == "__main__":  # the helper: python -m wmr_adrc.planning.compiled DIR KEY_JSON
    with contextlib.suppress(OSError, AttributeError):
        os.nice(10)  # this helper process only
    out = publish(pathlib.Path(sys.argv[1]), _key_from_json(sys.argv[2]))
    sys.exit(0 if out is not None else 1)
