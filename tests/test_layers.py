"""Architecture: imports flow one way, down the layers; the design layer (optimize) is never imported by the
model, except by the command table, lazily and by name; the old module paths still work, with a warning."""

import ast
import importlib
import warnings
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[1]
PKG = ROOT / "jaxbeam"

#: bottom to top; a module may import (at module level) only from its own layer or those below
LAYERS = [
    {"jaxbeam._config", "jaxbeam._lazy", "jaxbeam._pytree", "jaxbeam._validation", "jaxbeam._moved", "jaxbeam.provenance"},
    {"jaxbeam.io"},
    {"jaxbeam.linalg"},
    {"jaxbeam.structure", "jaxbeam.status"},
    {"jaxbeam.dynamics"},
    {"jaxbeam.control"},
    {"jaxbeam.cases"},
    {"jaxbeam.design"},
    {"jaxbeam.plotting"},
    {"jaxbeam.cli"},
]


def _layer(mod: str) -> int | None:
    for k, group in enumerate(LAYERS):
        if any(mod == g or mod.startswith(g + ".") for g in group):
            return k
    return None


def _module_name(path: Path) -> str:
    rel = path.relative_to(ROOT).with_suffix("")
    parts = list(rel.parts)
    if parts[-1] == "__init__":
        parts = parts[:-1]
    return ".".join(parts)


def _top_level_imports(path: Path) -> list[str]:
    """Absolute module names imported at module level (not inside functions)."""
    tree = ast.parse(path.read_text())
    pkg = _module_name(path) if path.name == "__init__.py" else _module_name(path).rpartition(".")[0]
    out = []
    for node in tree.body:
        if isinstance(node, ast.Import):
            out += [a.name for a in node.names]
        elif isinstance(node, ast.ImportFrom):
            if node.level:
                base = pkg.split(".")[: len(pkg.split(".")) - node.level + 1]
                mod = ".".join(base + ([node.module] if node.module else []))
            else:
                mod = node.module
            out.append(mod)
            out += [f"{mod}.{a.name}" for a in node.names]  # `from pkg import submodule`
    return out


LAYERED = [p for p in PKG.rglob("*.py") if _layer(_module_name(p)) is not None]


def test_every_module_has_a_layer():
    stray = [_module_name(p) for p in PKG.rglob("*.py") if _layer(_module_name(p)) is None
             and p.parent == PKG and p.name != "__init__.py"
             and "forward(" not in p.read_text()]  # old-path stubs
    assert not stray, f"modules outside the layer table: {stray}"


@pytest.mark.parametrize("path", LAYERED, ids=lambda p: _module_name(p))
def test_imports_flow_down_the_layers(path):
    me = _layer(_module_name(path))
    for mod in _top_level_imports(path):
        assert not mod.startswith("optimize"), f"{_module_name(path)} imports the design layer {mod}"
        if not mod.startswith("jaxbeam.") or mod == "jaxbeam":
            continue
        k = _layer(mod)
        if k is None:  # jaxbeam.x.name: a name, not a module
            k = _layer(mod.rpartition(".")[0])
        assert k is None or k <= me, f"{_module_name(path)} (layer {me}) imports {mod} (layer {k}) at module level"


def test_optimize_is_loaded_only_by_the_command_table():
    users = [str(p.relative_to(ROOT)) for p in PKG.rglob("*.py") if "optimize" in p.read_text()
             and any(s.startswith("optimize") for s in _top_level_imports(p))]
    assert not users
    table = (PKG / "cli" / "__init__.py").read_text() + (PKG / "cli" / "main.py").read_text()
    assert '"optimize.cli"' in table


@pytest.mark.parametrize("old, new, name", [
    ("jaxbeam.closed_loop", "jaxbeam.control.closed_loop", "gains"),
    ("jaxbeam.piezo", "jaxbeam.structure.piezo", "default_layout"),
    ("jaxbeam.modes", "jaxbeam.dynamics.modes", "Modes"),
    ("jaxbeam.examples", "jaxbeam.cases.examples", "diamond_wing"),
])
def test_old_paths_forward_with_a_deprecation_warning(old, new, name):
    stub = importlib.import_module(old)
    with pytest.warns(DeprecationWarning, match=f"{old} moved to {new}"):
        got = getattr(stub, name)
    assert got is getattr(importlib.import_module(new), name)


def test_top_level_function_names_survive_the_old_paths():
    import jaxbeam

    with warnings.catch_warnings():
        warnings.simplefilter("ignore", DeprecationWarning)
        from jaxbeam.modes import Modes  # noqa: F401  (old path)
    assert callable(jaxbeam.modes) and jaxbeam.modes.__module__ == "jaxbeam.dynamics.modes"


def test_every_public_name_is_exported():
    import jaxbeam

    assert [n for n in jaxbeam.__all__ if not hasattr(jaxbeam, n)] == []
