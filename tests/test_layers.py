"""The package's layers point one way: a module imports only from its own layer or lower ones.

Lowest first. Imports inside functions count too: a lazy import still ties the layers together.
"""

from __future__ import annotations

import ast
from pathlib import Path

import pytest

PACKAGE = Path(__file__).resolve().parents[1] / "src" / "lerobot_dinov3"
LAYERS = [
    {"features", "errors", "stats", "eval_results", "atomic_output", "cli_args", "extras"},
    {"sim"},
    {"envs"},
    {"policy"},
    {"datasets"},
    {"experts"},
    {"hub"},
    {"study"},
    {"grid"},
    {"report"},
    {"cli"},
]
LAYER = {name: index for index, names in enumerate(LAYERS) for name in names}


def unit(module: str) -> str | None:
    """`lerobot_dinov3.sim.state` -> "sim"; None for other packages and the bare package."""
    parts = module.split(".")
    return parts[1] if parts[0] == "lerobot_dinov3" and len(parts) > 1 else None


def imports(path: Path) -> list[tuple[int, str]]:
    found = []
    for node in ast.walk(ast.parse(path.read_text(), str(path))):
        if isinstance(node, ast.ImportFrom) and node.module and node.level == 0:
            found += [(node.lineno, node.module)]
            if node.module == "lerobot_dinov3":
                found += [(node.lineno, f"lerobot_dinov3.{alias.name}") for alias in node.names]
        elif isinstance(node, ast.Import):
            found += [(node.lineno, alias.name) for alias in node.names]
    return found


MODULES = sorted(p for p in PACKAGE.rglob("*.py") if p.name != "__init__.py" or p.parent != PACKAGE)


def test_every_unit_has_a_layer():
    units = {p.relative_to(PACKAGE).parts[0].removesuffix(".py") for p in MODULES}
    assert units <= set(LAYER), f"give these a layer in LAYERS: {sorted(units - set(LAYER))}"


@pytest.mark.parametrize("path", MODULES, ids=lambda p: str(p.relative_to(PACKAGE)))
def test_no_module_imports_a_higher_layer(path):
    own = path.relative_to(PACKAGE).parts[0].removesuffix(".py")
    upward = [
        f"line {line}: {module} (layer {LAYER[unit(module)]} > {own}'s {LAYER[own]})"
        for line, module in imports(path)
        if unit(module) in LAYER and LAYER[unit(module)] > LAYER[own]
    ]
    assert not upward, f"{path.relative_to(PACKAGE)} imports upward: " + "; ".join(upward)


def test_the_checker_sees_an_upward_import(tmp_path):
    module = tmp_path / "m.py"
    module.write_text("def f():\n    from lerobot_dinov3.grid.cells import Cell\n")
    assert (2, "lerobot_dinov3.grid.cells") in imports(module)
