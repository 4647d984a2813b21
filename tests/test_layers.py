"""The package's parts import only parts below them in the declared order (wmr_adrc.LAYERS)."""

from __future__ import annotations

import ast
from pathlib import Path

import wmr_adrc

ROOT = Path(wmr_adrc.__file__).resolve().parent
RANK = {part: i for i, layer in enumerate(wmr_adrc.LAYERS) for part in layer}


def _part(module: str) -> str | None:
    bits = module.split(".")
    return bits[1] if bits[0] == "wmr_adrc" and len(bits) > 1 else None


def _imports(path: Path):
    """Every wmr_adrc module imported by ``path`` (top level and inside functions), with its line."""
    mod = ".".join(("wmr_adrc", *path.relative_to(ROOT).with_suffix("").parts))
    if mod.endswith(".__init__"):
        mod = mod[: -len(".__init__")]
        base = mod.split(".")
    else:
        base = mod.split(".")[:-1]
    for node in ast.walk(ast.parse(path.read_text(encoding="utf-8"))):
        if isinstance(node, ast.Import):
            for a in node.names:
                yield a.name, node.lineno
        elif isinstance(node, ast.ImportFrom):
            if node.level:
                target = ".".join(base[: len(base) - node.level + 1] + ([node.module] if node.module else []))
            else:
                target = node.module or ""
            yield target, node.lineno
            for a in node.names:  # "from wmr_adrc import simulation" names a part
                yield f"{target}.{a.name}", node.lineno


def test_every_part_is_declared():
    parts = {p.name for p in ROOT.iterdir() if p.is_dir() and (p / "__init__.py").exists()}
    parts |= {p.stem for p in ROOT.glob("*.py") if p.stem != "__init__"}
    assert parts <= set(RANK), f"parts missing from wmr_adrc.LAYERS: {sorted(parts - set(RANK))}"


def test_no_import_goes_up_or_sideways():
    wrong = []
    for path in sorted(ROOT.rglob("*.py")):
        if path == ROOT / "__init__.py":
            continue  # the package's front door re-exports from every part
        src = path.relative_to(ROOT).parts[0].removesuffix(".py")
        for target, line in _imports(path):
            dst = _part(target)
            if dst is None or dst == src or dst not in RANK:
                continue
            if RANK[dst] >= RANK[src]:
                wrong.append(f"{path.relative_to(ROOT)}:{line}: {src} imports {target} ({dst} is not below it)")
    assert not wrong, "\n".join(wrong)


def test_checker_sees_imports_inside_functions(tmp_path):
    # the walk covers function bodies: a lazy import cannot hide an upward edge
    f = ROOT / "robot" / "_probe_for_test.py"
    f.write_text("def f():\n    from wmr_adrc.cli import main\n")
    try:
        assert ("wmr_adrc.cli", 2) in list(_imports(f))
    finally:
        f.unlink()
