"""The architecture holds: layers import downward only, without cycles; no module uses
another's private names; modules, classes and functions stay small; and the 3D task
runs none of the planar-only code (nor the planar task the 3D code)."""

from __future__ import annotations

import ast
import sys
from pathlib import Path

import numpy as np
import pytest

import socs_mj
from socs_mj.config import load_scenario, parse_override
from socs_mj.env.rollout import run_episode

PACKAGE = Path(socs_mj.__file__).parent
LAYERS = ("core", "config", "sim", "control", "env", "io", "analysis", "cli")
MAX_MODULE_LINES, MAX_CLASS_LINES, MAX_FUNCTION_LINES = 400, 300, 60
PLANAR_ONLY = (
    "control/deformation.py",
    "control/actions/split_merge.py",
    "control/geometry/arc.py",
    "control/navigation/grid.py",
)
VOLUME_ONLY = ("control/geometry/net.py", "control/navigation/voxel.py")


def _modules() -> dict[str, Path]:
    """Every module of the package by dotted name (a package by its own name)."""
    found = {}
    for path in sorted(PACKAGE.rglob("*.py")):
        parts = path.relative_to(PACKAGE.parent).with_suffix("").parts
        if parts[-1] == "__init__":
            parts = parts[:-1]
        found[".".join(parts)] = path
    return found


MODULES = _modules()


ADAPTERS = ("socs_mj.gym", "socs_mj.marl")  # the optional RL adapters, atop the package


def _layer(module: str) -> int:
    """Position of a module's layer; the package's own __init__ and the adapters sit on top."""
    parts = module.split(".")
    on_top = len(parts) == 1 or module in ADAPTERS
    return len(LAYERS) if on_top else LAYERS.index(parts[1])


def _imports(module: str) -> set[str]:
    """socs_mj modules a module imports, anywhere in it (deferred imports included)."""
    tree = ast.parse(MODULES[module].read_text())
    targets = set()
    for node in ast.walk(tree):
        if isinstance(node, ast.Import):
            targets |= {alias.name for alias in node.names}
        elif isinstance(node, ast.ImportFrom) and node.module and node.level == 0:
            for alias in node.names:
                name = f"{node.module}.{alias.name}"
                targets.add(name if name in MODULES else node.module)
    return {t for t in targets if t.split(".")[0] == "socs_mj"}


def test_every_module_is_in_a_layer():
    assert all(
        name == "socs_mj" or name in ADAPTERS or name.split(".")[1] in LAYERS for name in MODULES
    )


@pytest.mark.parametrize("module", sorted(MODULES), ids=str)
def test_imports_point_down_the_layers(module):
    upward = [t for t in _imports(module) if _layer(t) > _layer(module)]
    assert not upward, f"{module} imports from a higher layer: {upward}"


def test_the_imports_have_no_cycle():
    graph = {m: _imports(m) & MODULES.keys() for m in MODULES}
    done, path = set(), []

    def visit(module):
        if module in path:
            cycle = path[path.index(module) :] + [module]
            pytest.fail("import cycle: " + " -> ".join(cycle))
        if module in done:
            return
        path.append(module)
        for target in sorted(graph[module]):
            visit(target)
        path.pop()
        done.add(module)

    for module in sorted(graph):
        visit(module)


def _own_names(tree: ast.Module) -> set[str]:
    """Names a module defines: functions, classes, and attributes it assigns."""
    names = set()
    for node in ast.walk(tree):
        if isinstance(node, ast.FunctionDef | ast.AsyncFunctionDef | ast.ClassDef):
            names.add(node.name)
        elif isinstance(node, ast.Attribute) and isinstance(node.ctx, ast.Store):
            names.add(node.attr)
        elif isinstance(node, ast.Name) and isinstance(node.ctx, ast.Store):
            names.add(node.id)
        elif isinstance(node, ast.AnnAssign) and isinstance(node.target, ast.Name):
            names.add(node.target.id)
    return names


def _private(name: str) -> bool:
    return name.startswith("_") and not name.startswith("__")


@pytest.mark.parametrize("module", sorted(MODULES), ids=str)
def test_no_module_uses_another_modules_private_names(module):
    tree = ast.parse(MODULES[module].read_text())
    own = _own_names(tree)
    used = []
    for node in ast.walk(tree):
        if isinstance(node, ast.ImportFrom) and (node.module or "").startswith("socs_mj"):
            used += [alias.name for alias in node.names if _private(alias.name)]
        elif isinstance(node, ast.Attribute) and _private(node.attr) and node.attr not in own:
            used.append(node.attr)
    assert not used, f"{module} uses private names defined elsewhere: {sorted(set(used))}"


def _spans(tree: ast.Module, kinds) -> list[tuple[int, str]]:
    return [
        (node.end_lineno - node.lineno + 1, node.name)
        for node in ast.walk(tree)
        if isinstance(node, kinds)
    ]


@pytest.mark.parametrize("module", sorted(MODULES), ids=str)
def test_modules_classes_and_functions_stay_small(module):
    text = MODULES[module].read_text()
    tree = ast.parse(text)
    assert len(text.splitlines()) <= MAX_MODULE_LINES
    classes = _spans(tree, ast.ClassDef)
    functions = _spans(tree, ast.FunctionDef | ast.AsyncFunctionDef)
    assert all(lines <= MAX_CLASS_LINES for lines, _ in classes), classes
    assert all(lines <= MAX_FUNCTION_LINES for lines, _ in functions), functions


def test_the_controller_class_stays_small():
    tree = ast.parse(MODULES["socs_mj.control.controller"].read_text())
    ((lines, _),) = [s for s in _spans(tree, ast.ClassDef) if s[1] == "FlockController"]
    assert lines <= 265  # 250, and the tick's halves an outside supervisor decides between


def _files_run(scenario, seed: int = 0) -> set[str]:
    """Package files (relative paths) whose functions run during an episode."""
    seen: set[str] = set()

    def profile(frame, event, arg):
        if event == "call":
            seen.add(frame.f_code.co_filename)

    sys.setprofile(profile)
    try:
        result = run_episode(scenario, seed)
    finally:
        sys.setprofile(None)
    assert np.isfinite(result.summary["path_length_m"])
    root = str(PACKAGE) + "/"
    return {name[len(root) :] for name in seen if name.startswith(root)}


def test_the_3d_task_runs_no_planar_only_code():
    sets = [
        "supervisor.t_max=12.0",
        "supervisor.t_min=6.0",
        "particles.clusters=[{center=[6.0, 8.0, 5.0], count=20, spread=0.7}]",
    ]
    scenario = load_scenario("fishnet_3d", dict(parse_override(text) for text in sets))
    ran = _files_run(scenario)
    assert "control/geometry/net.py" in ran and "control/navigation/voxel.py" in ran
    assert not ran & set(PLANAR_ONLY)


def test_the_planar_task_runs_no_3d_code():
    scenario = load_scenario("narrow_passage", {"supervisor.t_max": 30.0, "supervisor.t_min": 15.0})
    ran = _files_run(scenario)
    assert "control/deformation.py" in ran and "control/geometry/arc.py" in ran
    assert not ran & set(VOLUME_ONLY)
