"""Output directories that appear whole or not at all.

Every command that writes a directory (``run``, ``plan``, ``tune``; the final summary
of ``sweep``) goes through :class:`OutputDir`:

1. **Before the work** the target is checked (a directory or missing, writable, not a
   mount point, not the current directory) and a staging directory
   ``.<name>.tmp-XXXXXXXX`` is made beside it, on the same filesystem. A target that
   cannot be written is one line (:class:`~wmr_adrc.errors.OutputError`) before any
   simulation or plan is computed.
2. The command writes its whole set into the staging directory. Disk full (``ENOSPC``,
   ``EDQUOT``), a file-size limit (``EFBIG``) or any other write error removes the
   staging directory and is one line; the target is untouched.
3. **Commit.** Files of the target that the command does not write (``produces``
   patterns) are carried over into the staging directory by hard links (a copy where the
   filesystem has none); output files of the older run that this one does not write are
   dropped. Then the staging directory and the target are exchanged in one
   ``renameat2(RENAME_EXCHANGE)`` and the old set, now under the staging name, is
   deleted. Where the exchange is not available (not Linux, or a filesystem without
   it) the target is renamed aside to ``.<name>.old-XXXXXXXX`` and the staging
   directory renamed into place: between those two renames there is no target (the
   old set is whole under the ``.old`` name, and the next command on that target puts
   it back).

A kill at any step leaves the old set or the new set at the target, never a mix, and
leftovers (``.<name>.tmp-*``, ``.<name>.old-*``) that the next command on the same
target removes. A staging directory is held by an ``flock`` for its run's lifetime, so
a command never removes the staging directory of another one still running.
:func:`_step` is called between the steps (a no-op; tests replace it to kill the
process at an exact point).
"""

from __future__ import annotations

import contextlib
import ctypes
import errno
import fnmatch
import os
import secrets
import shutil
import stat
import sys
from collections.abc import Iterator, Sequence
from pathlib import Path
from types import TracebackType

from wmr_adrc.errors import OutputError

if sys.platform != "win32":
    import fcntl
else:  # pragma: no cover
    fcntl = None

#: errors of the storage itself: whatever file they hit, they are reported as output errors
STORAGE_ERRNOS = frozenset({errno.ENOSPC, errno.EDQUOT, errno.EFBIG, errno.EROFS, errno.EIO})

_AT_FDCWD = -100
_RENAME_EXCHANGE = 2


def _step(name: str) -> None:
    """Called between the steps of a commit (``"staged"``, ``"linked"``, ``"exchanged"``,
    ``"aside"``, ``"placed"``, ``"done"``); a no-op, replaced by tests to kill the process there."""


def _exchange(a: Path, b: Path) -> bool:
    """Swap the directories ``a`` and ``b`` in one step; False where the system cannot."""
    if not sys.platform.startswith("linux"):
        return False
    try:
        fn = ctypes.CDLL(None, use_errno=True).renameat2
    except (AttributeError, OSError):
        return False
    fn.argtypes = [ctypes.c_int, ctypes.c_char_p, ctypes.c_int, ctypes.c_char_p, ctypes.c_uint]
    if fn(_AT_FDCWD, os.fsencode(a), _AT_FDCWD, os.fsencode(b), _RENAME_EXCHANGE) == 0:
        return True
    err = ctypes.get_errno()
    if err in (errno.EINVAL, errno.ENOSYS, errno.ENOTSUP, errno.EOPNOTSUPP):
        return False
    raise OSError(err, os.strerror(err), str(b))


def _lock(path: Path, *, block: bool = True) -> int | None:
    """An ``flock`` on the directory ``path``: its fd, or None when another process holds it."""
    fd = os.open(path, os.O_RDONLY)
    if fcntl is None:  # pragma: no cover
        return fd
    try:
        fcntl.flock(fd, fcntl.LOCK_EX | (0 if block else fcntl.LOCK_NB))
    except BlockingIOError:
        os.close(fd)
        return None
    return fd


def _mkdir_beside(target: Path, kind: str) -> Path:
    """A new empty directory ``.<name>.<kind>-XXXXXXXX`` beside ``target`` (mode as ``mkdir`` gives: umask applied)."""
    for _ in range(100):
        p = target.parent / f".{target.name}.{kind}-{secrets.token_hex(4)}"
        try:
            p.mkdir()
        except FileExistsError:
            continue
        return p
    raise FileExistsError(errno.EEXIST, "no free temporary name", str(target.parent))


def _rmtree(path: Path) -> None:
    shutil.rmtree(path, ignore_errors=True)


def _fsync(path: Path, *, directory: bool = False) -> None:
    try:
        fd = os.open(path, os.O_RDONLY | (os.O_DIRECTORY if directory else 0))
    except OSError:
        return
    try:
        os.fsync(fd)
    except OSError:
        pass
    finally:
        os.close(fd)


def _link_tree(src: Path, dst: Path) -> None:
    """Recreate ``src`` at ``dst``: directories made, files hard-linked (copied where links fail)."""
    if src.is_symlink():
        os.symlink(os.readlink(src), dst)
    elif src.is_dir():
        dst.mkdir()
        for child in src.iterdir():
            _link_tree(child, dst / child.name)
    else:
        try:
            os.link(src, dst)
        except OSError as exc:
            if exc.errno in STORAGE_ERRNOS:
                raise
            shutil.copy2(src, dst)


def write_text_atomic(path: str | Path, text: str) -> Path:
    """Write ``text`` to ``path`` through a temporary file beside it and a rename: never half-written."""
    path = Path(path)
    tmp = path.with_name(f".{path.name}.tmp-{os.getpid()}")
    try:
        tmp.write_text(text)
        os.replace(tmp, path)
    except BaseException:
        tmp.unlink(missing_ok=True)
        raise
    return path


def is_storage_error(exc: BaseException) -> bool:
    """An OSError of the storage (disk full, file-size limit, read-only, I/O error)?

    Some writers (pyarrow) raise an OSError without ``errno`` whose text carries it.
    """
    if not isinstance(exc, OSError):
        return False
    if exc.errno is not None:
        return exc.errno in STORAGE_ERRNOS
    text = str(exc)
    return any(os.strerror(e) in text for e in STORAGE_ERRNOS)


def _reason(exc: OSError) -> str:
    text = str(exc)
    if exc.errno is None:  # pyarrow: "Error writing bytes to file. Detail: [errno 27] File too large"
        return next((os.strerror(e) for e in STORAGE_ERRNOS if os.strerror(e) in text), text.splitlines()[0])
    return exc.strerror or os.strerror(exc.errno)


@contextlib.contextmanager
def storage_errors(what: str, note: str = "") -> Iterator[None]:
    """Turn a storage OSError raised inside the block into one-line :class:`OutputError`."""
    try:
        yield
    except OSError as exc:
        if not is_storage_error(exc):
            raise
        raise OutputError(f"{what}: {_reason(exc)}" + (f"; {note}" if note else "")) from None


def check_writable_dir(path: str | Path, flag: str = "--out") -> None:
    """One line before any work when ``path`` cannot be an output directory.

    A file, a dangling link or a file among its parents, a directory (or the nearest
    existing parent) without write permission or on a read-only filesystem.
    """
    path = Path(path)
    p = Path(os.path.abspath(path))
    if p.exists() and not p.is_dir():
        raise OutputError(f"{flag}: {path} exists and is not a directory")
    while not p.exists():
        if p.is_symlink():
            raise OutputError(f"{flag}: {p} is a broken symbolic link")
        p = p.parent
    if not p.is_dir():
        raise OutputError(f"{flag}: {p} is not a directory")
    if not os.access(p, os.W_OK | os.X_OK):
        ro = False
        with contextlib.suppress(OSError):
            ro = bool(os.statvfs(p).f_flag & os.ST_RDONLY)
        raise OutputError(f"{flag}: {p} is not writable" + (" (read-only file system)" if ro else ""))


class OutputDir:
    """A command's output directory, replaced whole by a set built beside it (see the module docstring).

    Parameters
    ----------
    out : path
        The directory (created with its parents if missing).
    produces : sequence of str
        Shell patterns of the names (top level) this command writes. Files of the old
        directory matching them are dropped unless written again; other files are kept.
    flag : str
        How the user named the directory, for messages (``--out``).

    Use::

        outdir = OutputDir(out, produces=("metrics.json", "*.png"))  # checked now, before the work
        with outdir as tmp:  # write everything into tmp
            ...
        # committed here; on an exception inside the block, ``out`` is as it was
    """

    def __init__(self, out: str | Path, *, produces: Sequence[str], flag: str = "--out"):
        self.out = Path(out)
        self.flag = flag
        self.produces = tuple(produces)
        target = Path(os.path.abspath(self.out))
        if target.is_symlink():  # the directory it points at is the one replaced
            target = Path(os.path.realpath(target))
        self.target = target
        self._made: list[Path] = []
        self._aside: Path | None = None
        self._check()
        self._recover()
        self._fd: int | None = None
        try:
            self.stage = _mkdir_beside(target, "tmp")
        except OSError as exc:
            self._unmake()
            raise OutputError(f"{flag}: cannot write in {target.parent}: {exc.strerror or exc}") from None
        try:
            if target.is_dir():  # the new directory keeps the permissions of the old one
                os.chmod(self.stage, stat.S_IMODE(target.stat().st_mode))
            self._fd = _lock(self.stage)
        except OSError as exc:
            self.abort()
            raise OutputError(f"{flag}: cannot write in {target.parent}: {exc.strerror or exc}") from None

    # -- before the work -------------------------------------------------------------------
    def _check(self) -> None:
        t, flag = self.target, self.flag
        check_writable_dir(self.out, flag)
        check_writable_dir(t.parent, flag)  # the directory the set is swapped in
        if t.parent == t or (t.is_dir() and os.path.ismount(t)):
            raise OutputError(
                f"{flag}: {self.out} is a mount point (outputs are swapped in by rename); use a directory inside it"
            )
        cwd = Path(os.path.abspath(os.getcwd()))
        if cwd == t or t in cwd.parents:
            raise OutputError(f"{flag}: {self.out} is or holds the current directory; use a directory inside it")
        missing = []
        p = t.parent
        while not p.exists():
            missing.append(p)
            p = p.parent
        for d in reversed(missing):
            try:
                d.mkdir()
            except FileExistsError:
                continue
            except OSError as exc:
                self._unmake()
                raise OutputError(f"{flag}: cannot create {d}: {exc.strerror}") from None
            self._made.append(d)

    def _unmake(self) -> None:
        for d in reversed(self._made):  # parents this command created, when it wrote nothing
            with contextlib.suppress(OSError):
                d.rmdir()
        self._made = []

    def _recover(self) -> None:
        """Remove what a killed command left beside the target; put back an old set it had moved aside."""
        t = self.target
        for kind in ("old", "tmp"):
            for p in sorted(t.parent.glob(f".{glob_escape(t.name)}.{kind}-*")):
                if not p.is_dir() or p.is_symlink():
                    continue
                try:
                    fd = _lock(p, block=False)
                except OSError:
                    continue
                if fd is None:  # another command still running on this target
                    continue
                try:
                    if kind == "old" and not t.exists():
                        os.rename(p, t)  # killed between the two renames: the old set goes back
                    else:
                        _rmtree(p)
                except OSError:
                    pass
                finally:
                    os.close(fd)

    # -- the work --------------------------------------------------------------------------
    def __enter__(self) -> Path:
        return self.stage

    def __exit__(self, kind: type[BaseException] | None, exc: BaseException | None, tb: TracebackType | None) -> None:
        if exc is None:
            try:
                self.commit()
            except BaseException as err:
                self.abort()
                if isinstance(err, OSError):
                    raise self._as_output_error(err) from None
                raise
            return
        self.abort()
        if isinstance(exc, OSError) and (is_storage_error(exc) or self._in_stage(exc)):
            raise self._as_output_error(exc) from None

    def _in_stage(self, exc: OSError) -> bool:
        return any(
            isinstance(f, str | bytes | os.PathLike) and os.fsdecode(f).startswith(str(self.stage))
            for f in (exc.filename, exc.filename2)
        )

    def _as_output_error(self, exc: OSError) -> OutputError:
        where = self.out
        f = exc.filename
        if isinstance(f, str | bytes | os.PathLike) and os.fsdecode(f).startswith(str(self.stage) + os.sep):
            where = self.out / os.path.relpath(os.fsdecode(f), self.stage)
        return OutputError(f"{self.flag}: cannot write {where}: {_reason(exc)}; {self.out} is as it was")

    def abort(self) -> None:
        """Drop the staging directory; the target stays as it was."""
        if self._aside is not None and not self.target.exists():  # interrupted between the two renames
            with contextlib.suppress(OSError):
                os.rename(self._aside, self.target)
        _rmtree(self.stage)
        if self._fd is not None:
            os.close(self._fd)
            self._fd = None
        self._unmake()

    # -- commit ----------------------------------------------------------------------------
    def _ours(self, name: str) -> bool:
        return any(fnmatch.fnmatchcase(name, p) for p in self.produces)

    def commit(self) -> None:
        """Swap the staged set into place (the steps of the module docstring)."""
        t, stage = self.target, self.stage
        stray = sorted(e.name for e in stage.iterdir() if not self._ours(e.name))
        if stray:  # a name missing from ``produces`` would survive as a stale file of this run
            raise RuntimeError(f"{t}: {stray} written but not declared in produces={self.produces}")
        _step("staged")
        old_fd = None
        if t.is_dir():
            old_fd = _lock(t)  # two commands committing to one target take turns
            for entry in t.iterdir():  # the user's files stay; the older run's outputs go
                if not self._ours(entry.name) and not (stage / entry.name).exists():
                    _link_tree(entry, stage / entry.name)
        _step("linked")
        for f in stage.rglob("*"):
            if f.is_file() and not f.is_symlink():
                _fsync(f)
        _fsync(stage, directory=True)
        try:
            if not t.exists():
                os.rename(stage, t)
                _step("placed")
            elif _exchange(stage, t):
                _step("exchanged")
                _rmtree(stage)  # the old set, under the staging name now
            else:
                aside = self._aside = _mkdir_beside(t, "old")
                os.rename(t, aside)  # replaces the empty placeholder
                _step("aside")
                try:
                    os.rename(stage, t)
                except OSError:
                    os.rename(aside, t)  # the old set back in place
                    raise
                _step("placed")
                self._aside = None
                _rmtree(aside)
            _fsync(t.parent, directory=True)
        finally:
            if old_fd is not None:
                os.close(old_fd)
        if self._fd is not None:
            os.close(self._fd)
            self._fd = None
        self._made = []
        _step("done")


def glob_escape(name: str) -> str:
    """``name`` with the glob characters quoted."""
    return "".join(f"[{c}]" if c in "*?[" else c for c in name)


__all__ = [
    "STORAGE_ERRNOS",
    "OutputDir",
    "check_writable_dir",
    "is_storage_error",
    "storage_errors",
    "write_text_atomic",
]
