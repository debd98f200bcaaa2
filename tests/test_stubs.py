"""The hand-written stubs `_core.pyi` describe exactly what the extension exports."""

from __future__ import annotations

import ast
from pathlib import Path

import griprace
from griprace import _core

STUB = Path(griprace.__file__).with_name("_core.pyi")
PRIVATE_OR_TYPING = {"TrackFormat", "Zone", "MemoryReport"}


def _stub_tree() -> ast.Module:
    return ast.parse(STUB.read_text())


def _public(names):
    return {n for n in names if not n.startswith("_")}


def test_stub_files_ship():
    assert STUB.is_file()
    assert STUB.with_name("py.typed").is_file()


def test_module_level_names():
    tree = _stub_tree()
    names = set()
    for node in tree.body:
        if isinstance(node, (ast.FunctionDef, ast.ClassDef)):
            names.add(node.name)
        elif isinstance(node, ast.AnnAssign) and isinstance(node.target, ast.Name):
            names.add(node.target.id)
    names -= PRIVATE_OR_TYPING
    runtime = _public(dir(_core)) | {"__version__"}
    assert _public(names) | {"__version__"} == runtime


def test_class_members():
    tree = _stub_tree()
    for node in tree.body:
        if isinstance(node, ast.ClassDef) and node.name not in PRIVATE_OR_TYPING:
            stub = {m.name for m in node.body if isinstance(m, ast.FunctionDef)}
            runtime = _public(dir(getattr(_core, node.name)))
            assert _public(stub) == runtime, node.name
