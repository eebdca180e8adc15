"""Tests of the auvblocks.linear package's public interface: exports, docstrings, hints, size."""

from __future__ import annotations

import ast
import importlib
import inspect
import re
from pathlib import Path

import pytest

import auvblocks.exceptions as exceptions
from auvblocks import linear as lin

PACKAGE = Path(lin.__file__).parent
MODULES = sorted(PACKAGE.glob("*.py"))
PUBLIC = [getattr(lin, name) for name in lin.__all__]
CALLABLES = [obj for obj in PUBLIC if inspect.isfunction(obj) or inspect.isclass(obj)]


def _public_methods(cls):
    for name, member in vars(cls).items():
        if name.startswith("_"):
            continue
        if isinstance(member, property):
            yield f"{cls.__name__}.{name}", member.fget
        elif inspect.isfunction(member):
            yield f"{cls.__name__}.{name}", member


DOCUMENTED = [(obj.__name__, obj) for obj in CALLABLES] + [
    item for cls in CALLABLES if inspect.isclass(cls) for item in _public_methods(cls)
]


def test_public_names_are_exported_explicitly():
    from auvblocks.linear import loop_margins, operating_point  # noqa: F401

    assert len(set(lin.__all__)) == len(lin.__all__)
    for name in lin.__all__:
        assert hasattr(lin, name), name
    source = (PACKAGE / "__init__.py").read_text()
    assert "import *" not in source
    for mod in ("trim", "loops", "margins", "describing"):
        sub = importlib.import_module(f"auvblocks.linear.{mod}")
        assert set(sub.__all__) <= set(lin.__all__), mod


def test_the_old_module_is_gone():
    assert not (PACKAGE / "analysis.py").exists()
    with pytest.raises(ImportError):
        importlib.import_module("auvblocks.linear.analysis")


def _section(doc: str, title: str) -> list[str] | None:
    """Lines of a numpydoc section (None if absent)."""
    lines = inspect.cleandoc(doc).splitlines()
    for i, line in enumerate(lines[:-1]):
        if line.strip() == title and re.fullmatch(r"-{3,}", lines[i + 1].strip()):
            body = []
            for nxt, after in zip(lines[i + 2 :], lines[i + 3 :] + [""], strict=True):
                if nxt and re.fullmatch(r"-{3,}", after.strip()):
                    break
                body.append(nxt)
            return body
    return None


def _documented_parameters(doc: str) -> list[str]:
    names = []
    for line in _section(doc, "Parameters") or []:
        if line and not line[0].isspace():
            head = line.split(" : ")[0]
            names += [n.strip().lstrip("*") for n in head.split(",")]
    return names


@pytest.mark.parametrize("name, obj", DOCUMENTED, ids=[n for n, _ in DOCUMENTED])
def test_numpydoc_parameters_match_the_signature(name, obj):
    doc = inspect.getdoc(obj)
    assert doc, name
    params = [p for p in inspect.signature(obj).parameters if p != "self"]
    if params:
        assert _documented_parameters(doc) == params, name
    if not inspect.isclass(obj):
        assert _section(doc, "Returns"), name


@pytest.mark.parametrize("name, obj", DOCUMENTED, ids=[n for n, _ in DOCUMENTED])
def test_public_signatures_have_type_hints(name, obj):
    sig = inspect.signature(obj)
    for p in sig.parameters.values():
        if p.name != "self":
            assert p.annotation is not inspect.Parameter.empty, f"{name}({p.name})"
    if not inspect.isclass(obj):
        assert sig.return_annotation is not inspect.Signature.empty, name


def _functions(path: Path):
    tree = ast.parse(path.read_text())
    for node in ast.walk(tree):
        if isinstance(node, ast.FunctionDef | ast.AsyncFunctionDef):
            yield node


@pytest.mark.parametrize("path", MODULES, ids=[p.name for p in MODULES])
def test_functions_are_short(path):
    """At most 60 lines of code per function (the docstring not counted)."""
    for fn in _functions(path):
        doc = ast.get_docstring(fn, clean=False)
        doc_lines = fn.body[0].end_lineno - fn.body[0].lineno + 1 if doc is not None else 0
        assert fn.end_lineno - fn.lineno + 1 - doc_lines <= 60, fn.name


@pytest.mark.parametrize("path", MODULES, ids=[p.name for p in MODULES])
def test_only_auvblocks_errors_are_raised(path):
    """Every ``raise`` in the package raises an AuvblocksError subclass (or re-raises)."""
    ours = set(exceptions.__all__)
    for node in ast.walk(ast.parse(path.read_text())):
        if isinstance(node, ast.Raise) and node.exc is not None:
            exc = node.exc.func if isinstance(node.exc, ast.Call) else node.exc
            name = exc.id if isinstance(exc, ast.Name) else ast.unparse(exc)
            assert name in ours, f"{path.name}:{node.lineno} raises {name}"
        if isinstance(node, ast.ExceptHandler):
            assert node.type is not None, f"{path.name}:{node.lineno}: bare except"
