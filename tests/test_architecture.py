"""The package's shape: data flows one way, no import cycle, every kernel in the compiled core.

Read from the sources (``ast``), so a new module is checked the day it is added.
"""

from __future__ import annotations

import ast
import pathlib
import re

import networkx as nx
import pytest

SRC = pathlib.Path(__file__).resolve().parents[1] / "src"
PKG = SRC / "parawrist"

#: Layer of each top-level component, lowest first (docs/architecture.md).  A module may import
#: from its own component or from a lower layer; components that share a layer are siblings and
#: do not import each other.
LAYERS = {
    "errors": 0, "tolerances": 0, "_lazy": 0,
    "_validate": 1, "_io": 1, "_core": 1,
    "_cluster": 2,
    "design": 2,
    "rotations": 3,
    "kinematics": 4, "aiming": 4,
    "workspace": 5, "dynamics": 5,
    "sim": 6,
    "control": 7,
    "sentry": 8, "optimize": 8,
    "assessment": 9,
    "report": 10,
    "__init__": 11, "cli": 12, "__main__": 13,
}


def _modules():
    for path in sorted(PKG.rglob("*.py")):
        rel = path.relative_to(SRC).with_suffix("")
        parts = list(rel.parts)
        is_pkg = parts[-1] == "__init__"
        if is_pkg:
            parts = parts[:-1]
        yield ".".join(parts), path, is_pkg


def _imports(name, path, is_pkg, *, top_level_only=False):
    """Absolute ``parawrist...`` modules imported by one module."""
    tree = ast.parse(path.read_text(encoding="utf-8"))
    package = name if is_pkg else name.rpartition(".")[0]
    nodes = tree.body if top_level_only else ast.walk(tree)
    for node in nodes:
        if isinstance(node, ast.ImportFrom):
            if node.level:
                base = package.split(".")
                base = base[: len(base) - node.level + 1]
                mod = ".".join(base + ([node.module] if node.module else []))
            else:
                mod = node.module or ""
            if not mod.startswith("parawrist"):
                continue
            for alias in node.names:  # `from . import x` may name a submodule
                sub = f"{mod}.{alias.name}"
                yield sub if _exists(sub) else mod
        elif isinstance(node, ast.Import):
            for alias in node.names:
                if alias.name.startswith("parawrist"):
                    yield alias.name


def _exists(mod):
    p = SRC.joinpath(*mod.split("."))
    return p.with_suffix(".py").exists() or (p / "__init__.py").exists()


def _component(mod):
    parts = mod.split(".")
    return parts[1] if len(parts) > 1 else "__init__"


ALL = list(_modules())


def test_every_component_has_a_layer():
    missing = {_component(n) for n, _, _ in ALL} - set(LAYERS)
    assert not missing, f"add these to LAYERS (and to docs/architecture.md): {sorted(missing)}"


@pytest.mark.parametrize("name,path,is_pkg", ALL, ids=[n for n, _, _ in ALL])
def test_imports_go_down_the_layers(name, path, is_pkg):
    me = _component(name)
    for mod in _imports(name, path, is_pkg):
        other = _component(mod)
        if other == me:
            continue
        assert LAYERS[other] < LAYERS[me], (
            f"{name} imports {mod}: layer {other!r} ({LAYERS[other]}) is not below {me!r} ({LAYERS[me]})")


def test_no_import_cycle():
    g = nx.DiGraph()
    for name, path, is_pkg in ALL:
        for mod in _imports(name, path, is_pkg, top_level_only=True):
            if mod != name and not name.startswith(mod + "."):  # a package's own __init__ is not a cycle
                g.add_edge(name, mod)
    cycles = list(nx.simple_cycles(g))
    assert not cycles, f"import cycles: {cycles[:5]}"


OUTSIDE_CORE = [(n, p) for n, p, _ in ALL if not n.startswith("parawrist._core")]


@pytest.mark.parametrize("name,path", OUTSIDE_CORE, ids=[n for n, _ in OUTSIDE_CORE])
def test_compiled_code_and_packed_layouts_live_in_the_core(name, path):
    src = path.read_text(encoding="utf-8")
    code = "\n".join(line for line in src.splitlines() if not line.lstrip().startswith("#"))
    assert not re.search(r"^\s*@(nb\.|numba\.)?njit", code, re.M), f"{name}: a numba kernel outside parawrist._core"
    assert "import numba" not in code, f"{name}: imports numba (kernels belong in parawrist._core)"
    # hand-sized scratch buffers and numeric slices of them
    assert not re.search(r"np\.(empty|zeros)\(\(\d{2,}, 3\)\)", code), f"{name}: a hand-sized scratch buffer"
    assert not re.search(r"\bW\[\d+:\d+\]", code), f"{name}: a numeric slice of a scratch buffer"
