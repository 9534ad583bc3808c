"""The architecture as a test: core's layers, no import cycles, one import name.

Every module of the installed package (the repository's ``smoothpath/``, ``core/``,
``service/`` and ``client/`` folders) is parsed, and every import in it (module level or inside a function,
absolute or relative) is resolved to a module of ``smoothpath``.  Then:

* core never imports the service, nor any web library;
* the client imports neither the service nor the solver (it works against a remote server);
* a module of core imports only modules of its own layer or of lower ones (the layers are
  listed in ``core/__init__.py``);
* no two modules import each other, directly or through others (no cycles);
* nothing in the tree imports the folders by their repository names (``core``, ``service``):
  installed, they exist only as ``smoothpath.core`` and ``smoothpath.service``.
"""

from __future__ import annotations

import ast
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parent.parent
#: Import name -> folder of the repository (pyproject's [tool.setuptools.package-dir]).
PACKAGE_DIRS = {
    "smoothpath": ROOT / "smoothpath",
    "smoothpath.core": ROOT / "core",
    "smoothpath.service": ROOT / "service",
    "smoothpath.client": ROOT / "client",
}
#: The layers of core, lowest first (core/__init__.py): a module's layer is that of its
#: subpackage, or of its own name for the top-level modules.
CORE_LAYERS = {
    "errors": 0,
    "shapes": 1,
    "geometry": 2,
    "dubins": 3,
    "world": 3,
    "words": 4,
    "planners": 5,
    "checks": 6,
    "guidance": 6,
    "profiles": 6,
    "batch_answer": 6,
}
WEB_LIBRARIES = {"fastapi", "starlette", "pydantic", "uvicorn", "httpx", "orjson", "prometheus_client"}


def _modules() -> dict[str, Path]:
    """Every module of the package: dotted name -> file."""
    found = {}
    for name, folder in PACKAGE_DIRS.items():
        for file in folder.rglob("*.py"):
            parts = file.relative_to(folder).with_suffix("").parts
            if parts[-1] == "__init__":
                parts = parts[:-1]
            found[".".join((name, *parts))] = file
    return found


MODULES = _modules()


def _is_package(module: str) -> bool:
    return MODULES[module].name == "__init__.py"


def _imports(module: str) -> set[str]:
    """The names (modules of the package, or other top-level names) that ``module`` imports."""
    tree = ast.parse(MODULES[module].read_text(encoding="utf-8"))
    package = module if _is_package(module) else module.rpartition(".")[0]
    out: set[str] = set()
    for node in ast.walk(tree):
        if isinstance(node, ast.Import):
            out.update(alias.name for alias in node.names)
        elif isinstance(node, ast.ImportFrom):
            if node.level:
                base = package.split(".")
                base = base[: len(base) - (node.level - 1)]
                target = ".".join(base + ([node.module] if node.module else []))
            else:
                target = node.module or ""
            out.add(target)
            for alias in node.names:  # from package import module
                if f"{target}.{alias.name}" in MODULES:
                    out.add(f"{target}.{alias.name}")
    return out


IMPORTS = {module: _imports(module) for module in MODULES}


def _internal(names: set[str]) -> set[str]:
    return {name for name in names if name in MODULES}


def _core_layer(module: str) -> int:
    part = module.split(".")[2]
    assert part in CORE_LAYERS, f"{module}: not in a layer of core (CORE_LAYERS, core/__init__.py)"
    return CORE_LAYERS[part]


def test_the_package_holds_the_expected_modules():
    assert "smoothpath.core.planners.two_pose" in MODULES
    assert "smoothpath.service.app" in MODULES
    assert "smoothpath.cli" in MODULES
    # the resolver finds relative imports, module level and inside functions
    assert "smoothpath.core.geometry.pose_table" in IMPORTS["smoothpath.core.planners.two_pose"]
    assert "smoothpath.core.planners.two_pose" in IMPORTS["smoothpath.service.routes.plan"]


@pytest.mark.parametrize("module", sorted(m for m in MODULES if m.startswith("smoothpath.core")))
def test_core_never_imports_the_service_or_web_libraries(module):
    bad = {
        name for name in IMPORTS[module] if name.startswith("smoothpath.service") or name.split(".")[0] in WEB_LIBRARIES
    }
    assert not bad, f"{module} imports {sorted(bad)}"


@pytest.mark.parametrize("module", sorted(m for m in MODULES if m.startswith("smoothpath.core.")))
def test_a_core_module_imports_no_higher_layer(module):
    own = _core_layer(module)
    higher = {
        name for name in _internal(IMPORTS[module]) if name.startswith("smoothpath.core.") and _core_layer(name) > own
    }
    assert not higher, f"{module} (layer {own}) imports higher layers: {sorted(higher)}"


@pytest.mark.parametrize("module", sorted(m for m in MODULES if m.startswith("smoothpath.client")))
def test_the_client_imports_neither_the_service_nor_the_solver(module):
    # it must work against a remote server, installed with the client extra alone
    bad = {
        name
        for name in IMPORTS[module]
        if name.startswith(("smoothpath.service", "smoothpath.core"))
        or name.split(".")[0] in {"fastapi", "starlette", "pydantic", "uvicorn", "scipy", "pyproj", "prometheus_client"}
    }
    assert not bad, f"{module} imports {sorted(bad)}"


def test_no_import_cycles():
    graph = {
        module: {n for n in _internal(IMPORTS[module]) if n != module and not _is_package(n)} for module in MODULES
    }
    index: dict[str, int] = {}
    low: dict[str, int] = {}
    stack: list[str] = []
    on_stack: set[str] = set()
    cycles: list[list[str]] = []

    def visit(v: str) -> None:  # Tarjan's strongly connected components
        index[v] = low[v] = len(index)
        stack.append(v)
        on_stack.add(v)
        for w in graph[v]:
            if w not in index:
                visit(w)
                low[v] = min(low[v], low[w])
            elif w in on_stack:
                low[v] = min(low[v], index[w])
        if low[v] == index[v]:
            component = []
            while True:
                w = stack.pop()
                on_stack.discard(w)
                component.append(w)
                if w == v:
                    break
            if len(component) > 1:
                cycles.append(sorted(component))

    for module in graph:
        if module not in index:
            visit(module)
    assert not cycles, f"modules importing each other: {cycles}"


def test_nothing_imports_the_folders_by_their_repository_names():
    sources = [
        *MODULES.values(),
        *(ROOT / "tests").rglob("*.py"),
        *(ROOT / "bench").rglob("*.py"),
        *(ROOT / "scripts").rglob("*.py"),
    ]
    bad = []
    for file in sources:
        for node in ast.walk(ast.parse(file.read_text(encoding="utf-8"))):
            names = (
                [alias.name for alias in node.names]
                if isinstance(node, ast.Import)
                else [node.module or ""]
                if isinstance(node, ast.ImportFrom) and not node.level
                else []
            )
            bad += [f"{file.relative_to(ROOT)}: {n}" for n in names if n.split(".")[0] in {"core", "service"}]
    assert not bad, bad
