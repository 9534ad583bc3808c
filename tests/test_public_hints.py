"""Every public function of the package carries type hints (issue 19: "type hints on the public
functions of core and service"), checked by an AST walk: mypy's ``disallow_incomplete_defs`` (in
pyproject.toml) checks a partly annotated function, this test that none is left bare.

Public: a module-level function or a method of a module-level class whose names do not start with
an underscore (``__init__`` included), in a module whose name does not either; nested functions are
not public.  Every parameter but ``self``/``cls`` is annotated, and so is the return (but for
``__init__``, whose return mypy knows).
"""

from __future__ import annotations

import ast
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parent.parent
PACKAGES = ("core", "service", "client", "smoothpath")


def _bare_functions(path: Path) -> list[str]:
    tree = ast.parse(path.read_text(encoding="utf-8"), filename=str(path))
    bare: list[str] = []

    def visit(node: ast.AST, prefix: str) -> None:
        for child in ast.iter_child_nodes(node):
            if isinstance(child, ast.ClassDef) and not child.name.startswith("_"):
                visit(child, f"{prefix}{child.name}.")
            elif isinstance(child, (ast.FunctionDef, ast.AsyncFunctionDef)):
                name = child.name
                if name.startswith("_") and name != "__init__":
                    continue
                a = child.args
                params = [*a.posonlyargs, *a.args, *a.kwonlyargs]
                if params and params[0].arg in ("self", "cls") and prefix:
                    params = params[1:]
                params += [p for p in (a.vararg, a.kwarg) if p is not None]
                missing = [p.arg for p in params if p.annotation is None]
                if child.returns is None and name != "__init__":
                    missing.append("return")
                if missing:
                    bare.append(f"{path.relative_to(ROOT)}:{child.lineno} {prefix}{name} ({', '.join(missing)})")

    visit(tree, "")
    return bare


def _modules() -> list[Path]:
    out = []
    for package in PACKAGES:
        for path in sorted((ROOT / package).rglob("*.py")):
            if not path.stem.startswith("_") or path.stem == "__init__":
                out.append(path)
    return out


def test_the_walk_sees_a_bare_function(tmp_path: Path) -> None:
    probe = ROOT / "core" / "_probe_for_hints_test.py"
    sample = "def f(x, y: int) -> int:\n    return y\n\nclass C:\n    def m(self, z: int):\n        return z\n"
    probe.write_text(sample, encoding="utf-8")
    try:
        found = _bare_functions(probe)
    finally:
        probe.unlink()
    assert [f.split(" ", 1)[1] for f in found] == ["f (x)", "C.m (return)"]


@pytest.mark.parametrize("package", PACKAGES)
def test_public_functions_carry_type_hints(package: str) -> None:
    bare = [b for path in _modules() if path.relative_to(ROOT).parts[0] == package for b in _bare_functions(path)]
    assert not bare, f"{len(bare)} public functions without full type hints:\n" + "\n".join(bare)
