"""The mutation check's configuration names the code it is meant to mutate.

``mutation/config.toml`` lists, per module, the functions whose mutants run (the rest of
a module is input checking and plumbing). A function renamed, or code moved into a new
compiled function, would silently leave the check: this test keeps every compiled
(``@njit``) top-level function of a listed module inside some entry's ``functions``, and
every listed name an existing function.
"""

from __future__ import annotations

import ast
import tomllib
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[1]
CONFIG = tomllib.loads((ROOT / "mutation" / "config.toml").read_text())
PATHS = sorted({m["path"] for m in CONFIG["module"]})


def _functions(path: str) -> tuple[set[str], set[str]]:
    """(top-level function names, those decorated with njit) of a source file."""
    tree = ast.parse((ROOT / path).read_text())
    defs = [n for n in tree.body if isinstance(n, ast.FunctionDef)]
    jitted = {n.name for n in defs if any("njit" in ast.unparse(d) for d in n.decorator_list)}
    return {n.name for n in defs}, jitted


@pytest.mark.parametrize("path", PATHS)
def test_every_compiled_function_of_a_mutated_module_is_mutated(path):
    entries = [m for m in CONFIG["module"] if m["path"] == path]
    if any("functions" not in m for m in entries):
        return  # an entry mutates the whole module
    defs, jitted = _functions(path)
    assert jitted, f"{path}: no compiled function found (is the parser still right?)"
    listed = set().union(*(set(m["functions"]) for m in entries))
    assert not (listed - defs), f"{path}: config lists functions that do not exist: {sorted(listed - defs)}"
    assert not (jitted - listed), f"{path}: compiled functions no entry mutates: {sorted(jitted - listed)}"
