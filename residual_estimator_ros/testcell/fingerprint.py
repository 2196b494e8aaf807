"""Fingerprint of the simulated test cell's model: its sources and its configuration files.

A cached test-cell result (a node's record, a study's truth record) is reused only if it was
simulated by exactly this model; an edited engine, test-cell or case file, or edited physics,
gives another fingerprint, so a stale result is never served as current. Only the sources the
test cell runs count (its own package and the modules it imports, followed transitively): an
edit of the estimator's core (physics.cylinder_kernel, physics.single_cylinder) leaves the
truth records valid.
"""

from __future__ import annotations

import ast
import hashlib
from pathlib import Path

from ..paths import config_dir

_PKG = Path(__file__).resolve().parents[1]
_PKG_NAME = _PKG.name


def _module_file(dotted: str) -> Path | None:
    """Source file of a module of this package by its absolute dotted name, or None."""
    parts = dotted.split(".")
    if parts[0] != _PKG_NAME:
        return None
    base = _PKG.joinpath(*parts[1:])
    for f in (base.with_suffix(".py"), base / "__init__.py"):
        if f.is_file():
            return f
    return None


def _imported_modules(path: Path) -> set[str]:
    """Absolute dotted names of the package modules a source imports (at any depth in it)."""
    here = path.resolve().relative_to(_PKG.parent).with_suffix("").parts
    pkg_parts = here[:-1]   # the package a relative import starts from (for __init__ too)
    names: set[str] = set()
    for node in ast.walk(ast.parse(path.read_text())):
        if isinstance(node, ast.Import):
            names.update(a.name for a in node.names)
        elif isinstance(node, ast.ImportFrom):
            base = ".".join(pkg_parts[:len(pkg_parts) - node.level + 1]) if node.level else ""
            mod = ".".join(p for p in (base, node.module or "") if p)
            names.add(mod)
            names.update(f"{mod}.{a.name}" for a in node.names)   # "from . import gas"
    return names


def model_sources() -> list[Path]:
    """The .py files the test cell runs: testcell/*.py and the package modules they import,
    transitively, with each package's __init__.py on the way (sorted)."""
    todo = sorted((_PKG / "testcell").glob("*.py"))
    seen: set[Path] = set()
    while todo:
        f = todo.pop()
        if f in seen:
            continue
        seen.add(f)
        for dotted in _imported_modules(f):
            parts = dotted.split(".")
            for k in range(1, len(parts) + 1):   # parent packages run their __init__ too
                g = _module_file(".".join(parts[:k]))
                if g is not None and g not in seen:
                    todo.append(g)
    return sorted(seen)


def model_fingerprint() -> str:
    """16 hex digits of sha256 over the test cell's sources (model_sources) and the engine,
    test-cell and case files (sorted by name)."""
    cfg = config_dir()
    files = [*model_sources(), *sorted([*(cfg / "engines").glob("*.yaml"), *(cfg / "testcell").glob("*.yaml"),
                                        *(cfg / "cases").glob("*.yaml")])]
    h = hashlib.sha256()
    for f in files:
        h.update(str(f.relative_to(_PKG)).encode() if f.is_relative_to(_PKG) else f.name.encode())
        h.update(f.read_bytes())
    return h.hexdigest()[:16]
