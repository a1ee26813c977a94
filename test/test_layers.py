"""The package's layering, read from the source (ast over every module, function-level imports
and importlib calls with a literal name included): imports point down only, there is no
cycle between packages, only ros and cli import rclpy or ROS message packages, and rclpy's
private API is used in one module.

Layers (README, "Package layout"), bottom up: core < io < bag, examples < pipeline <
analysis, ros < cli. A package imports only packages of a lower level; nurbs_cnc.resources
(where config/ lives) sits below core.
"""
from __future__ import annotations

import ast
import sys
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[1] / "nurbs_cnc"
LEVEL = {"core": 0, "io": 1, "bag": 2, "examples": 2, "pipeline": 3, "analysis": 4, "ros": 4, "cli": 5}
ROS_TOP = ("rclpy", "rosidl_", "rmw", "rcl_", "rcutils", "launch")
ROS_SUFFIX = ("_msgs", "_srvs", "_interfaces")
RCLPY_INTERNALS = "nurbs_cnc/ros/rclpy_private.py"
# Private rclpy names used outside rclpy_private.py: none (the fitter's launch-time override logic
# went with the examples' own fit settings, issue 13).
ELSEWHERE = {}


def _modules() -> list[Path]:
    return sorted(p for p in ROOT.rglob("*.py") if "__pycache__" not in p.parts)


def _name(path: Path) -> str:
    parts = path.relative_to(ROOT.parent).with_suffix("").parts
    return ".".join(parts[:-1] if parts[-1] == "__init__" else parts)


def _relative(path: Path) -> str:
    return path.relative_to(ROOT.parent).as_posix()


def _imports(path: Path, package: str | None = None) -> list[tuple[int, str]]:
    """(line, module) of every import in ``path`` (a module of ``package``, by default the one
    its place under nurbs_cnc/ says): statements anywhere in it, relative ones resolved, and
    importlib.import_module / __import__ of a literal (or the literal head of an f-string)."""
    tree = ast.parse(path.read_text(), str(path))
    if package is None:
        package = _name(path) if path.name == "__init__.py" else _name(path).rpartition(".")[0]
    found = []
    for node in ast.walk(tree):
        if isinstance(node, ast.Import):
            found += [(node.lineno, alias.name) for alias in node.names]
        elif isinstance(node, ast.ImportFrom):
            base = node.module or ""
            if node.level:
                base = ".".join(package.split(".")[:len(package.split(".")) - node.level + 1] + ([base] if base else []))
            found.append((node.lineno, base))
            found += [(node.lineno, f"{base}.{alias.name}") for alias in node.names if alias.name != "*"]
        elif isinstance(node, ast.Call) and node.args and (
                getattr(node.func, "attr", None) == "import_module" or getattr(node.func, "id", None) == "__import__"):
            arg = node.args[0]
            if isinstance(arg, ast.Constant) and isinstance(arg.value, str):
                found.append((node.lineno, arg.value))
            elif isinstance(arg, ast.JoinedStr) and arg.values and isinstance(arg.values[0], ast.Constant):
                found.append((node.lineno, str(arg.values[0].value).rstrip(".")))
    return found


def _package(module: str) -> str | None:
    """The layer package of a nurbs_cnc module name, None for the base modules."""
    parts = module.split(".")
    if parts[0] != "nurbs_cnc" or len(parts) < 2 or not (ROOT / parts[1]).is_dir():
        return None                  # not ours, or a base module (nurbs_cnc.resources, __version__)
    return parts[1]


def _is_ros(module: str) -> bool:
    top = module.split(".")[0]
    return top.startswith(ROS_TOP) or top.endswith(ROS_SUFFIX)


def _violations(rule) -> list[str]:
    out = []
    for path in _modules():
        here = _package(_name(path))
        for line, module in _imports(path):
            why = rule(here, module)
            if why:
                out.append(f"{_relative(path)}:{line} imports {module} ({why})")
    return sorted(set(out))


def test_every_module_is_in_a_known_layer():
    packages = {_package(_name(p)) for p in _modules()} - {None}
    assert packages == set(LEVEL), f"packages without a layer (add them to the README table and LEVEL): " \
                                   f"{sorted(packages - set(LEVEL))}"


def test_the_scanner_sees_function_level_and_dynamic_imports(tmp_path):
    """The rules below are only as good as the scan: it finds imports inside functions,
    relative imports and importlib calls with literal names."""
    probe = tmp_path / "probe.py"
    probe.write_text("import importlib\n\n\ndef f():\n    from nurbs_cnc.io import toolpath_document\n"
                     "    from ..pipeline import program\n    return importlib.import_module(f'nurbs_cnc.ros.{x}')\n")
    seen = [m for _, m in _imports(probe, package="nurbs_cnc.core")]
    assert "nurbs_cnc.io" in seen and "nurbs_cnc.pipeline.program" in seen and "nurbs_cnc.ros" in seen


@pytest.mark.parametrize("layer", sorted(LEVEL, key=LEVEL.get))
def test_a_layer_imports_only_layers_below_it(layer):
    """core imports none of io, bag, examples, pipeline, analysis, ros, cli; io, bag and
    examples none of pipeline, analysis, ros, cli; pipeline none of analysis, ros, cli;
    analysis and ros neither each other nor cli."""
    def rule(here, module):
        there = _package(module)
        if here != layer or there is None or there == here:
            return None
        return None if LEVEL[there] < LEVEL[here] else f"{here} is at level {LEVEL[here]}, {there} at {LEVEL[there]}"

    assert _violations(rule) == []


def test_no_cycle_between_packages():
    edges: dict[str, set[str]] = {p: set() for p in LEVEL}
    for path in _modules():
        here = _package(_name(path))
        for _, module in _imports(path):
            there = _package(module)
            if here and there and there != here:
                edges[here].add(there)
    state: dict[str, int] = {}

    def visit(node, trail):
        if state.get(node) == 1:
            raise AssertionError(f"import cycle: {' -> '.join(trail + [node])}")
        if state.get(node) == 2:
            return
        state[node] = 1
        for nxt in sorted(edges[node]):
            visit(nxt, trail + [node])
        state[node] = 2

    for package in sorted(edges):
        visit(package, [])


def test_only_ros_and_cli_import_rclpy_or_ros_messages():
    assert _violations(lambda here, module: "ROS Python package" if _is_ros(module) and here not in ("ros", "cli")
                       else None) == []


def _rclpy_private_names() -> set[str]:
    """Names rclpy keeps private: every ``_name`` it defines or assigns on an object (dunders
    aside), read from its own source."""
    import rclpy

    names = set()
    for path in Path(rclpy.__file__).parent.rglob("*.py"):
        names |= _own_names(ast.parse(path.read_text(), str(path)), arguments=False)
    return {n for n in names if n.startswith("_") and not n.endswith("__")}


def _own_names(tree, arguments: bool = True) -> set[str]:
    """What a module defines itself: functions, classes, assigned names and attributes (and, with
    ``arguments``, its functions' parameter names)."""
    own = set()
    for node in ast.walk(tree):
        if isinstance(node, (ast.FunctionDef, ast.AsyncFunctionDef, ast.ClassDef)):
            own.add(node.name)
        elif isinstance(node, ast.Attribute) and isinstance(node.ctx, ast.Store):
            own.add(node.attr)
        elif isinstance(node, ast.Name) and isinstance(node.ctx, ast.Store):
            own.add(node.id)
        elif arguments and isinstance(node, ast.arg):
            own.add(node.arg)
    return own


def _private_uses(path: Path, private: set[str]) -> set[str]:
    tree = ast.parse(path.read_text(), str(path))
    own = _own_names(tree)
    used = set()
    for node in ast.walk(tree):
        if isinstance(node, ast.Attribute) and node.attr in private and node.attr not in own:
            used.add(node.attr)
        elif isinstance(node, ast.Call) and getattr(node.func, "id", None) in ("getattr", "hasattr", "setattr") \
                and len(node.args) >= 2 and isinstance(node.args[1], ast.Constant) and node.args[1].value in private \
                and node.args[1].value not in own:
            used.add(node.args[1].value)
    for _, module in _imports(path):
        if module.startswith("rclpy") and any(p.startswith("_") or p == "impl" for p in module.split(".")[1:]):
            used.add(module)
    return used


def test_private_rclpy_names_are_used_in_one_module():
    """Private rclpy attributes (``x._guard``, ``getattr(node, '_parameter_overrides')``) and
    rclpy.impl imports appear only in nurbs_cnc/ros/rclpy_private.py, which guards them."""
    private = _rclpy_private_names()
    assert {"_guard", "_tasks", "_set_executor", "_callback_type"} <= private     # the scan sees rclpy's names
    found = {}
    for path in _modules():
        if _relative(path) == RCLPY_INTERNALS:
            continue
        used = _private_uses(path, private)
        if used:
            found[_relative(path)] = used
    assert found == ELSEWHERE
    assert "rclpy.impl.implementation_singleton" in _private_uses(ROOT.parent / RCLPY_INTERNALS, private)


if __name__ == "__main__":
    sys.exit(pytest.main([__file__, "-q"]))
