"""Run the given pytest selection once, against this tree's ``src/``, with a fresh numba cache.

The mutation check (``mutation/run.py``) calls this for every mutant. numba keys its
on-disk cache by the file of the function it compiles, while the kernels inline
functions of other modules, so a mutated inlined law could run from a kernel cached
before the mutation. An empty ``NUMBA_CACHE_DIR`` per run makes numba compile the code
as it is on disk (and the directory is removed afterwards).

Usage: ``python mutation/run_tests.py tests/test_x.py [tests/test_y.py::test_z ...]``
"""

from __future__ import annotations

import os
import subprocess
import sys
import tempfile
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]


def main(argv: list[str]) -> int:
    with tempfile.TemporaryDirectory(prefix="wmr-adrc-mutant-numba-") as cache:
        env = dict(os.environ)
        env["NUMBA_CACHE_DIR"] = cache
        # the tree being mutated comes first, whatever package the venv has installed
        env["PYTHONPATH"] = os.pathsep.join([str(ROOT / "src"), *filter(None, [env.get("PYTHONPATH")])])
        cmd = [sys.executable, "-m", "pytest", "-x", "-q", "--no-header", "-p", "no:cacheprovider", *argv]
        return subprocess.call(cmd, cwd=ROOT, env=env)


if __name__ == "__main__":
    sys.exit(main(sys.argv[1:]))
