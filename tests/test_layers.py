"""The layout's rule, checked on the source: nothing imports upward.

The core's folders are layers in the order of `CORE`; the store sits above them, the services
above the store, the benchmarks and the command line on top. A module may import its own layer
and those below, never one above; the three services never import each other; the core imports
no web framework and no database library. Imports inside functions count too.
"""

from __future__ import annotations

import ast
import re
import sys
from collections.abc import Iterator
from pathlib import Path

import pytest

from tests.conftest import ROOT

# bottom first: the order of the README's architecture section and of each folder's docstring
CORE = (
    *("soccer", "protocol", "pitch", "cases", "retrieve", "reuse", "evaluate", "learn"),
    *("play", "report"),
)
LAYERS = (
    *(f"understudy.{c}" for c in CORE),
    *("understudy.store", "services", "understudy.benchmarks", "understudy.cli"),
)
SERVICES = ("services.retrieval", "services.trainer", "services.agent_proxy")
# what the pure core may import beyond the standard library
CORE_THIRD_PARTY = {"numpy", "scipy", "numba", "threadpoolctl"}


def _modules() -> Iterator[tuple[str, Path]]:
    for top in ("understudy", "services"):
        for path in sorted((ROOT / top).rglob("*.py")):
            parts = path.relative_to(ROOT).with_suffix("").parts
            if parts[-1] == "__init__":
                parts = parts[:-1]
            yield ".".join(parts), path


def _imports(name: str, path: Path) -> Iterator[tuple[str, int]]:
    """Every module this one imports, absolute, with its line."""
    package = name if path.name == "__init__.py" else name.rpartition(".")[0]
    for node in ast.walk(ast.parse(path.read_text(), str(path))):
        if isinstance(node, ast.Import):
            for alias in node.names:
                yield alias.name, node.lineno
        elif isinstance(node, ast.ImportFrom):
            base = node.module or ""
            if node.level:
                up = package.split(".")[: len(package.split(".")) - node.level + 1]
                base = ".".join([*up, base] if base else up)
            for alias in node.names:
                # `from understudy.report import drawing` imports the module report.drawing
                yield (f"{base}.{alias.name}" if base in ("understudy",) else base), node.lineno


def _layer(module: str) -> int | None:
    """The layer's position, None for the root package and for what is not ours."""
    for i, layer in enumerate(LAYERS):
        if module == layer or module.startswith(layer + "."):
            return i
    return None


MODULES = list(_modules())


def test_every_module_of_ours_has_a_layer() -> None:
    homeless = [m for m, _ in MODULES if m not in ("understudy", "services") and _layer(m) is None]
    assert not homeless, f"modules outside every layer: {homeless}"


@pytest.mark.parametrize(("name", "path"), MODULES, ids=[m for m, _ in MODULES])
def test_nothing_imports_upward(name: str, path: Path) -> None:
    mine = _layer(name)
    if mine is None:
        return
    upward = [
        f"line {line}: {target} ({LAYERS[_layer(target) or 0]})"
        for target, line in _imports(name, path)
        if (_layer(target) or 0) > mine
    ]
    assert not upward, f"{name} ({LAYERS[mine]}) imports upward: {upward}"


@pytest.mark.parametrize("service", SERVICES)
def test_services_never_import_each_other(service: str) -> None:
    others = [s for s in SERVICES if s != service]
    found = [
        f"{name} line {line}: {target}"
        for name, path in MODULES
        if name == service or name.startswith(service + ".")
        for target, line in _imports(name, path)
        if any(target == o or target.startswith(o + ".") for o in others)
    ]
    assert not found, found


def test_the_core_imports_no_web_framework_and_no_database() -> None:
    core = [(n, p) for n, p in MODULES if (_layer(n) or 0) < LAYERS.index("understudy.store")]
    found = sorted(
        {
            f"{name}: {target}"
            for name, path in core
            for target, _ in _imports(name, path)
            if target.split(".")[0] not in ("understudy", "__future__")
            and target.split(".")[0] not in sys.stdlib_module_names
            and target.split(".")[0] not in CORE_THIRD_PARTY
        }
    )
    assert not found, found


@pytest.mark.parametrize("i", range(len(CORE)), ids=list(CORE))
def test_each_core_folder_says_what_it_holds_and_its_layer(i: int) -> None:
    doc = ast.get_docstring(ast.parse((ROOT / "understudy" / CORE[i] / "__init__.py").read_text()))
    assert doc, f"understudy/{CORE[i]}/__init__.py has no docstring"
    said = re.search(r"Layer (\d+) of the core", doc)
    assert said and int(said.group(1)) == i, f"understudy.{CORE[i]} is layer {i}: {said}"
    # it names its modules
    folder = ROOT / "understudy" / CORE[i]
    modules = [p.stem for p in folder.glob("*.py") if p.stem != "__init__"]
    here = sorted([*modules, *(p.parent.name for p in folder.glob("*/__init__.py"))])
    unnamed = [m for m in here if f"`{m}`" not in doc]
    assert not unnamed, f"understudy/{CORE[i]}/__init__.py does not name {unnamed}"
