"""The package's import graph (docs/design.md, "Layout"): every import points to the same floor or down, and there is
no import cycle at any depth. Every import counts: module level, inside functions, under TYPE_CHECKING."""

import ast
import graphlib

import pytest

from tests import ROOT

PACKAGE = ROOT / "fluidbench"
FLOORS = {"world": 1, "planning": 2, "bench": 3, "analysis": 4, "studies": 5}
TOP = 6  # fluidbench/__init__.py and the fluidbench/cli/ package


def _module_name(path) -> str:
    parts = list(path.relative_to(ROOT).with_suffix("").parts)
    return ".".join(parts[:-1] if parts[-1] == "__init__" else parts)


MODULES = {_module_name(p): p for p in sorted(PACKAGE.rglob("*.py")) if "__pycache__" not in p.parts}


def _target(name: str) -> str:
    """The module an import of ``name`` loads (a name imported from a module resolves to the module)."""
    while name not in MODULES:
        name = name.rpartition(".")[0]
    return name


def imports(module: str) -> set[str]:
    """The fluidbench modules ``module`` imports anywhere in its file."""
    out: set[str] = set()
    for node in ast.walk(ast.parse(MODULES[module].read_text(), str(MODULES[module]))):
        if isinstance(node, ast.Import):
            names = [a.name for a in node.names]
        elif isinstance(node, ast.ImportFrom) and node.level == 0 and node.module:
            names = [f"{node.module}.{a.name}" for a in node.names]
        else:
            continue
        out |= {_target(n) for n in names if n == "fluidbench" or n.startswith("fluidbench.")}
    return out - {module}


GRAPH = {m: imports(m) for m in MODULES}


def floor(module: str) -> int:
    parts = module.split(".")
    return FLOORS[parts[1]] if len(parts) > 1 and parts[1] in FLOORS else TOP


def test_the_package_is_laid_out_in_floors():
    # fluidbench.planner: the contract's first module path, kept as an alias (docs/planners.md)
    stray = [m for m in MODULES if floor(m) == TOP and m not in ("fluidbench", "fluidbench.planner")
             and m.split(".")[:2] != ["fluidbench", "cli"]]
    assert not stray, f"modules outside the floors: {stray}"


def test_every_import_points_down_or_along_its_floor():
    upward = sorted(f"{a} (floor {floor(a)}) -> {b} (floor {floor(b)})"
                    for a, targets in GRAPH.items() for b in targets if floor(b) > floor(a))
    assert not upward, "imports pointing up:\n" + "\n".join(upward)


@pytest.mark.parametrize("depth", [2, 3, 4, 5])
def test_no_import_cycle_at_any_depth(depth):
    """Modules collapsed to their package at ``depth`` dotted parts (2: fluidbench.world, fluidbench.bench, ...;
    deeper: subpackages and modules) form a graph without cycles."""
    def at(module: str) -> str:
        return ".".join(module.split(".")[:depth])

    collapsed: dict[str, set[str]] = {}
    for a, targets in GRAPH.items():
        collapsed.setdefault(at(a), set()).update(at(b) for b in targets if at(b) != at(a))
    try:
        graphlib.TopologicalSorter(collapsed).prepare()
    except graphlib.CycleError as error:
        pytest.fail(f"import cycle at depth {depth}: {' -> '.join(error.args[1])}")


def test_the_check_sees_function_level_and_type_checking_imports():
    """The graph is read from the whole file: suite's module-level executor import and registry's function-level
    import of the OMPL planners (made only when a preset is built) are both edges."""
    assert "fluidbench.bench.executor" in GRAPH["fluidbench.bench.suite"]
    assert "fluidbench.planning.ompl.planners" in GRAPH["fluidbench.planning.registry"]
    assert floor("fluidbench.analysis.claims") == 4 and floor("fluidbench.cli") == TOP
