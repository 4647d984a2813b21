"""Every public function of the package carries type hints (issue 9 §7; mypy checks them in CI).

Public: no leading underscore, at module level or a method of a public class (itself at
module level). A function passes when its return and every parameter but ``self``/``cls``
is annotated. Read from the source with ``ast`` (like tests/test_layers.py), so nothing is
imported and a function hidden behind a decorator is still seen. Covers every module of
the package (``SPLITTING`` would name files left out while another branch splits them: none now).
"""

from __future__ import annotations

import ast
from pathlib import Path

import wmr_adrc

ROOT = Path(wmr_adrc.__file__).resolve().parent

# no file is left out
SPLITTING: set[str] = set()


def _public(name: str) -> bool:
    return not name.startswith("_")


def _gaps(fn: ast.FunctionDef | ast.AsyncFunctionDef, method: bool) -> list[str]:
    a = fn.args
    params = [*a.posonlyargs, *a.args, *a.kwonlyargs]
    if (
        method
        and params
        and params[0].arg in ("self", "cls")
        and not any(isinstance(d, ast.Name) and d.id == "staticmethod" for d in fn.decorator_list)
    ):
        params = params[1:]
    params += [p for p in (a.vararg, a.kwarg) if p is not None]
    gaps = [p.arg for p in params if p.annotation is None]
    if fn.returns is None:
        gaps.append("return")
    return gaps


def _missing(path: Path) -> list[str]:
    tree = ast.parse(path.read_text(encoding="utf-8"))
    rel = path.relative_to(ROOT).as_posix()
    out = []
    funcs = (ast.FunctionDef, ast.AsyncFunctionDef)
    for node in tree.body:
        if isinstance(node, funcs) and _public(node.name):
            found = [(node, False, node.name)]
        elif isinstance(node, ast.ClassDef) and not node.name.startswith("_"):
            found = [(m, True, f"{node.name}.{m.name}") for m in node.body if isinstance(m, funcs) and _public(m.name)]
        else:
            continue
        for fn, method, name in found:
            gaps = _gaps(fn, method)
            if gaps:
                out.append(f"{rel}:{fn.lineno}: {name} lacks annotations for {', '.join(gaps)}")
    return out


def test_the_checker_sees_a_gap():
    src = "def f(x, y: int): return x\nclass C:\n    def m(self, z) -> None: ...\n    def _p(self, q): ...\n"
    tree = ast.parse(src)
    assert _gaps(tree.body[0], False) == ["x", "return"]
    assert _gaps(tree.body[1].body[0], True) == ["z"]


def test_every_public_function_is_typed():
    modules = [p for p in sorted(ROOT.rglob("*.py")) if p.relative_to(ROOT).as_posix() not in SPLITTING]
    assert len(modules) > 40  # the walk found the package
    missing = [m for p in modules for m in _missing(p)]
    assert not missing, f"{len(missing)} public functions without full type hints:\n" + "\n".join(missing)
