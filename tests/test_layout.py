"""The package's architecture, checked from its source: imports run one way only.

Layers, bottom to top (an arrow means "may import"; a subpackage may always import itself)::

    cli ─▶ jobs ─▶ {io, plotting} ─▶ analysis ─▶ {dynamics, profiles} ─▶ {contact, track} ─▶ _util

Subpackages on the same floor do not import each other (``dynamics`` and ``profiles`` meet only
through the contact-geometry interface of ``contact``). ``_util`` is the shared bottom layer
(errors, units, file writing) and the only underscore package other subpackages may use; any
other ``_private`` name (a function, a class or a ``_module``) is private to its subpackage.
Every import counts, also those inside functions.
"""

from __future__ import annotations

import ast
from collections import defaultdict
from pathlib import Path

import pytest

import wheelrail

PKG = Path(wheelrail.__file__).resolve().parent
TOP = "wheelrail"

#: floor of each subpackage; the package's own ``__init__``/``__main__`` sit on top
LAYERS = {"_util": 0, "contact": 1, "track": 1, "dynamics": 2, "profiles": 2, "analysis": 3,
          "io": 4, "plotting": 4, "jobs": 5, "cli": 6, "": 7}


def _module_name(path: Path) -> str:
    rel = path.relative_to(PKG).with_suffix("")
    parts = [TOP, *rel.parts]
    if parts[-1] == "__init__":
        parts = parts[:-1]
    return ".".join(parts)


def _subpackage(module: str) -> str:
    parts = module.split(".")
    return parts[1] if len(parts) > 1 and (PKG / parts[1]).is_dir() else ""


def _resolve(module: str, is_pkg: bool, node: ast.ImportFrom) -> str:
    if node.level == 0:
        return node.module or ""
    base = module.split(".")
    if not is_pkg:
        base = base[:-1]
    base = base[: len(base) - (node.level - 1)]
    return ".".join(base + ([node.module] if node.module else []))


def _imports():
    """(importer, imported module, imported names, line, top level?) for every import."""
    out = []
    for path in sorted(PKG.rglob("*.py")):
        module = _module_name(path)
        is_pkg = path.name == "__init__.py"
        tree = ast.parse(path.read_text(), filename=str(path))
        top_level = {id(n) for n in tree.body}
        for node in ast.walk(tree):
            if isinstance(node, ast.ImportFrom):
                target = _resolve(module, is_pkg, node)
                names = [a.name for a in node.names]
            elif isinstance(node, ast.Import):
                target, names = None, [a.name for a in node.names]
            else:
                continue
            if target is None:
                for name in names:
                    if name == TOP or name.startswith(TOP + "."):
                        out.append((module, name, [], node.lineno, id(node) in top_level))
            elif target == TOP or target.startswith(TOP + "."):
                out.append((module, target, names, node.lineno, id(node) in top_level))
    return out


IMPORTS = _imports()


def _expand(target: str, names: list[str]) -> list[str]:
    """``from pkg import mod`` imports the module ``pkg.mod``; other names stay on ``pkg``."""
    mods = []
    for n in names:
        cand = f"{target}.{n}"
        p = PKG.joinpath(*cand.split(".")[1:])
        mods.append(cand if (p.with_suffix(".py").exists() or p.is_dir()) else target)
    return mods or [target]


def test_every_subpackage_has_a_floor():
    subs = {p.name for p in PKG.iterdir() if p.is_dir() and (p / "__init__.py").exists()}
    assert subs <= set(LAYERS), f"subpackages without a floor in LAYERS: {subs - set(LAYERS)}"


def test_imports_run_one_way():
    bad = []
    for importer, target, names, line, _ in IMPORTS:
        a = _subpackage(importer)
        for mod in _expand(target, names):
            b = _subpackage(mod)
            if a == b:
                continue
            if not LAYERS[b] < LAYERS[a]:
                bad.append(f"{importer}:{line} ({a or 'wheelrail'}, floor {LAYERS[a]}) imports "
                           f"{mod} ({b or 'wheelrail'}, floor {LAYERS[b]})")
    assert not bad, "upward or sideways imports:\n" + "\n".join(bad)


def test_no_private_name_across_subpackages():
    bad = []
    for importer, target, names, line, _ in IMPORTS:
        a = _subpackage(importer)
        for name, mod in zip(names or [""], _expand(target, names)):
            b = _subpackage(mod)
            if a == b or b == "_util":
                continue
            parts = mod.split(".")[2:] + ([name] if name and mod == target else [])
            if any(p.startswith("_") for p in parts):
                bad.append(f"{importer}:{line} uses {mod}{'.' + name if mod == target else ''}")
    assert not bad, "private names used across a subpackage boundary:\n" + "\n".join(bad)


def _longest_path(graph: dict[str, set[str]]) -> tuple[int, list[str]]:
    memo: dict[str, list[str]] = {}

    def walk(n, stack):
        if n in stack:
            raise AssertionError("import cycle: " + " -> ".join([*stack, n]))
        if n not in memo:
            best = []
            for m in graph.get(n, ()):
                p = walk(m, [*stack, n])
                if len(p) > len(best):
                    best = p
            memo[n] = [n, *best]
        return memo[n]

    best = []
    for n in list(graph):
        p = walk(n, [])
        if len(p) > len(best):
            best = p
    return len(best), best


def test_no_import_cycle_and_at_most_8_levels():
    """No cycle between subpackages, nor between modules (every import, also those inside
    functions); the subpackage graph has at most 8 floors (the package's own ``__init__`` on
    top counts as one)."""
    sub_graph: dict[str, set[str]] = defaultdict(set)
    mod_graph: dict[str, set[str]] = defaultdict(set)
    for importer, target, names, _, top_level in IMPORTS:
        for mod in _expand(target, names):
            a, b = _subpackage(importer), _subpackage(mod)
            if a != b:
                sub_graph[a or TOP].add(b or TOP)
            if mod != importer:
                # a package __init__ importing its own modules is loading, not a cycle
                if not importer.startswith(mod + ".") and mod != TOP:
                    mod_graph[importer].add(mod)
    levels, path = _longest_path(sub_graph)
    assert levels <= 8, f"{levels} import levels: {' -> '.join(path)}"
    _longest_path(mod_graph)  # raises on a cycle


def test_cli_is_imported_by_nobody():
    users = sorted({i for i, t, *_ in IMPORTS
                    if _subpackage(t) == "cli" and _subpackage(i) != "cli" and i != f"{TOP}.__main__"})
    assert not users, f"modules that import the command line: {users}"


@pytest.mark.parametrize("name", sorted(wheelrail.__all__))
def test_public_api_is_exported(name):
    assert getattr(wheelrail, name) is not None
