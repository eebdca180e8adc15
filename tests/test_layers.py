"""The package's layers import downwards only (docs/architecture.md).

model <- blocks <- sim <- linear <- report <- campaign <- cli: a module may import
from its own layer and the layers before it, never from a later one. The
top-level modules (``auvblocks/__init__.py``, ``exceptions``, ``_checks``) are
outside the layers: ``exceptions`` and ``_checks`` import nothing of the package
and may be used by every layer; ``__init__`` and the facades ``faults`` and
``allocation`` (public module names that re-export a library) may import any layer.
"""

from __future__ import annotations

import ast
from pathlib import Path

import pytest

PACKAGE = Path(__file__).resolve().parents[1] / "auvblocks"
LAYERS = ("model", "blocks", "sim", "linear", "report", "campaign", "cli")
BASE = {"exceptions", "_checks"}
#: public modules at the top that only re-export a library's names from its layer
FACADES = {"faults", "allocation", "plotting"}


def _imported_layers(path: Path) -> set[str]:
    tree = ast.parse(path.read_text())
    rel = path.relative_to(PACKAGE).parts[:-1]
    found = set()
    for node in ast.walk(tree):
        if isinstance(node, ast.ImportFrom):
            if node.level:
                base = list(rel[: len(rel) - node.level + 1])
                parts = base + (node.module.split(".") if node.module else [])
                if not parts:  # "from .. import x": a layer, a base module or a name of __init__
                    known = set(LAYERS) | BASE | FACADES
                    parts = [a.name if a.name in known else "__init__" for a in node.names]
                found.update(p for p in parts[:1])
            elif node.module and node.module.startswith("auvblocks."):
                found.add(node.module.split(".")[1])
        elif isinstance(node, ast.Import):
            for a in node.names:
                if a.name.startswith("auvblocks."):
                    found.add(a.name.split(".")[1])
    return found


MODULES = sorted(p for p in PACKAGE.rglob("*.py") if p.parent != PACKAGE)


@pytest.mark.parametrize("path", MODULES, ids=lambda p: str(p.relative_to(PACKAGE)))
def test_imports_go_down_the_layers(path):
    layer = path.relative_to(PACKAGE).parts[0]
    allowed = set(LAYERS[: LAYERS.index(layer) + 1]) | BASE
    if layer == LAYERS[-1]:  # the command line sits on the public face
        allowed |= {"__init__"} | FACADES
    bad = sorted(_imported_layers(path) - allowed)
    assert not bad, f"{path.relative_to(PACKAGE)} ({layer}) imports later layer(s) {bad}"


def test_every_module_is_in_a_layer():
    top = {p.stem for p in PACKAGE.glob("*.py")}
    assert top <= {"__init__", *BASE, *FACADES}, f"modules outside the layers: {sorted(top - BASE)}"
    dirs = {p.name for p in PACKAGE.iterdir() if p.is_dir() and p.name != "__pycache__"}
    assert dirs <= set(LAYERS), f"unknown subpackages: {sorted(dirs - set(LAYERS))}"


def test_base_modules_import_nothing_of_the_package():
    for name in BASE:
        assert not (_imported_layers(PACKAGE / f"{name}.py") - BASE), name
