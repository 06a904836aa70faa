"""The type stubs of wheelgym._native match the module: every stubbed name exists, and every
public name of the native classes is stubbed."""

from __future__ import annotations

import ast
from pathlib import Path

import wheelgym
from wheelgym import _native

STUB = Path(wheelgym.__file__).with_name("_native.pyi")


def stubbed() -> tuple[set[str], dict[str, set[str]]]:
    tree = ast.parse(STUB.read_text())
    functions, classes = set(), {}
    for node in tree.body:
        if isinstance(node, ast.FunctionDef):
            functions.add(node.name)
        elif isinstance(node, ast.ClassDef):
            own = {n.name for n in node.body if isinstance(n, ast.FunctionDef) and not n.name.startswith("__")}
            for base in node.bases:  # stub-only bases (names starting with "_") share members
                own |= classes.get(getattr(base, "id", ""), set())
            classes[node.name] = own
    # Stub-only helper classes do not exist at runtime.
    return functions, {k: v for k, v in classes.items() if not k.startswith("_")}


def test_stubs_match_the_native_module():
    functions, classes = stubbed()
    for f in functions:
        assert callable(getattr(_native, f)), f
    for name, members in classes.items():
        cls = getattr(_native, name)
        public = {m for m in dir(cls) if not m.startswith("_")}
        assert members == public, f"{name}: stub-only {sorted(members - public)}, unstubbed {sorted(public - members)}"
