"""Imports point one way: models <- hardware <- navigation <- sim (docs/design.md), and
navigation never reaches the twin (no ``sim``, no ``mujoco``): it cannot see the truth."""

from __future__ import annotations

import ast
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[1]
ALLOWED = {
    "models": {"models"},
    "hardware": {"models", "hardware"},
    "navigation": {"models", "hardware", "navigation"},
}
OURS = {"models", "hardware", "navigation", "sim"}


def _imports(path: Path) -> set[str]:
    """Top-level package names a module imports (at any depth in the file)."""
    names = set()
    for node in ast.walk(ast.parse(path.read_text(), str(path))):
        if isinstance(node, ast.Import):
            names |= {alias.name.split(".")[0] for alias in node.names}
        elif isinstance(node, ast.ImportFrom) and node.level == 0 and node.module:
            names.add(node.module.split(".")[0])
    return names


@pytest.mark.parametrize("layer", sorted(ALLOWED))
def test_a_layer_imports_only_the_layers_below_it(layer):
    wrong = {
        str(path.relative_to(ROOT)): sorted((_imports(path) & OURS) - ALLOWED[layer])
        for path in (ROOT / layer).rglob("*.py")
    }
    assert {k: v for k, v in wrong.items() if v} == {}


def test_navigation_never_imports_the_physics_engine():
    users = [
        str(p.relative_to(ROOT))
        for p in (ROOT / "navigation").rglob("*.py")
        if "mujoco" in _imports(p)
    ]
    assert users == []


def test_the_check_can_fail():
    assert _imports(Path(__file__)) >= {"ast", "pytest"}
    assert "sim" in _imports(ROOT / "sim" / "cli.py")
