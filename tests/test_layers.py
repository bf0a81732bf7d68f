"""The import graph of finite_screw/ and validation/ (installed as
finite_screw.validation): no cycle, and every import points down the layers
(docs/model.md, README "Architecture"):

    errors -> _vec, screw, algebra -> model -> settings -> io (readers)
      -> evaluators -> robot -> robots, torch_backend, compat, cli -> validation

An import may also stay within its own layer. Every module is parsed with
``ast`` (nothing is imported), and every import counts, function-level lazy
ones included: a lazy import still ties the two modules together, and a
circle of them is what made the old tree hard to follow.
"""

from __future__ import annotations

import ast
from pathlib import Path

import pytest

REPO = Path(__file__).resolve().parents[1]
PACKAGE = "finite_screw"
#: Source folder -> the package it installs as (pyproject.toml's package-dir).
ROOTS = {REPO / "finite_screw": "finite_screw", REPO / "validation": "finite_screw.validation"}

#: Layer of each module, by the longest matching name prefix; lower layers sit lower.
LAYERS = {
    "finite_screw.errors": 0,
    "finite_screw._vec": 1,
    "finite_screw.screw": 1,
    "finite_screw.rotations": 1,
    "finite_screw.algebra": 1,
    "finite_screw.model": 2,
    "finite_screw.settings": 3,
    "finite_screw.io": 4,
    "finite_screw.evaluators": 5,
    # The torch backward (compiled and torch VJPs) beside the evaluators.
    "finite_screw._torch_grad": 5,
    # The torch face reads a Robot's Model only; Robot.to_torch hands over to it.
    "finite_screw.torch_backend": 5.5,
    "finite_screw.robot": 6,
    # The package's face re-exports Robot and the layers below it.
    "finite_screw": 6.5,
    "finite_screw.robots": 7,
    "finite_screw.compat": 7,
    "finite_screw.cli": 7,
    "finite_screw.ik": 7,
    "finite_screw.validation": 8,
}

#: Upward imports allowed inside functions only: the command line's
#: ``validate`` and ``bench`` hand over to the harness (nothing below the CLI may).
FRONT_DOORS = {("finite_screw.cli", "finite_screw.validation")}

#: Upward imports the tree still has, each a finding to fix, with why it is
#: there; the cycle check leaves them out too. An entry that no longer occurs
#: fails the test: remove it.
KNOWN_UPWARD: dict[tuple[str, str], str] = {}

#: Modules that must not import numba or torch at module level, directly or
#: through what they import at module level: the numpy path runs on numpy alone.
NUMPY_ONLY = ("finite_screw", "finite_screw.robot", "finite_screw.evaluators.numpy",
              "finite_screw.evaluators.second_order", "finite_screw.model", "finite_screw.io.urdf",
              "finite_screw.io.mjcf", "finite_screw.io.sdf", "finite_screw.settings", "finite_screw.robots",
              "finite_screw.ik", "finite_screw.cli")
HEAVY = ("numba", "llvmlite", "torch")


# ---------------------------------------------------------------------- the graph


def _modules() -> dict[str, tuple[Path, bool]]:
    """module name -> (file, is a package)."""
    found = {}
    for folder, name in ROOTS.items():
        for path in sorted(folder.rglob("*.py")):
            if "__pycache__" in path.parts:
                continue
            parts = list(path.relative_to(folder).with_suffix("").parts)
            is_package = parts[-1] == "__init__"
            if is_package:
                parts = parts[:-1]
            found[".".join([name, *parts])] = (path, is_package)
    # A folder of modules without __init__.py is still a package.
    for module in list(found):
        parent = module.rpartition(".")[0]
        while parent and parent not in found:
            found[parent] = (None, True)
            parent = parent.rpartition(".")[0]
    return found


MODULES = _modules()


class _Imports(ast.NodeVisitor):
    """Every import of one module: (target, line, at module level?)."""

    def __init__(self, module: str, is_package: bool):
        self.package = module if is_package else module.rpartition(".")[0]
        self.found: list[tuple[str, int, bool]] = []
        self.depth = 0  # inside functions

    def _function(self, node):
        self.depth += 1
        self.generic_visit(node)
        self.depth -= 1

    visit_FunctionDef = visit_AsyncFunctionDef = visit_Lambda = _function

    def visit_Import(self, node):
        for alias in node.names:
            self.found.append((alias.name, node.lineno, self.depth == 0))

    def visit_ImportFrom(self, node):
        if node.level:
            base = self.package.split(".")
            base = base[: len(base) - (node.level - 1)]
            module = ".".join(base + ([node.module] if node.module else []))
        else:
            module = node.module
        for alias in node.names:
            # `from pkg import sub` imports the module pkg.sub when there is one.
            target = f"{module}.{alias.name}"
            self.found.append((target if target in MODULES else module, node.lineno, self.depth == 0))


def _imports(module: str) -> list[tuple[str, int, bool]]:
    path, is_package = MODULES[module]
    if path is None:
        return []
    visitor = _Imports(module, is_package)
    visitor.visit(ast.parse(path.read_text(encoding="utf-8"), str(path)))
    return visitor.found


IMPORTS = {m: _imports(m) for m in MODULES}


def _internal(target: str) -> str | None:
    """The module of ours that ``target`` names (its longest known prefix), or None."""
    while target:
        if target in MODULES:
            return target
        target = target.rpartition(".")[0]
    return None


def _edges(module_level_only: bool = False, leave_out=()) -> dict[str, set[str]]:
    graph = {m: set() for m in MODULES}
    for m, found in IMPORTS.items():
        for target, _, top in found:
            t = _internal(target)
            if t is not None and t != m and (top or not module_level_only) and (m, t) not in leave_out:
                graph[m].add(t)
    return graph


def _front_door(m: str, t: str) -> bool:
    return any((m == a or m.startswith(a + ".")) and (t == b or t.startswith(b + ".")) for a, b in FRONT_DOORS)


def _layer(module: str) -> float:
    """The layer of ``module``: its longest prefix in LAYERS. The package's own
    ``__init__`` ("finite_screw") matches only itself, so that a new module
    must be placed in LAYERS by hand (ValueError otherwise)."""
    best = max((p for p in LAYERS if module == p or (p != PACKAGE and module.startswith(p + "."))), key=len)
    return LAYERS[best]


# ---------------------------------------------------------------------- the checks


def test_every_module_is_parsed_and_placed():
    assert "finite_screw.evaluators.numpy" in MODULES and "finite_screw.validation.harness" in MODULES
    unplaced = []
    for m in MODULES:
        try:
            _layer(m)
        except ValueError:
            unplaced.append(m)
    assert not unplaced, f"modules in no layer (add them to LAYERS): {unplaced}"


def test_no_cycle():
    graph = _edges(leave_out=KNOWN_UPWARD)
    state: dict[str, int] = {}  # 1: on the stack, 2: done
    stack: list[str] = []

    def visit(m):
        state[m] = 1
        stack.append(m)
        for t in sorted(graph[m]):
            if state.get(t) == 1:
                cycle = stack[stack.index(t):] + [t]
                pytest.fail("import cycle: " + " -> ".join(cycle))
            if t not in state:
                visit(t)
        stack.pop()
        state[m] = 2

    for m in sorted(graph):
        if m not in state:
            visit(m)


def test_imports_point_down_the_layers():
    upward = {}
    for m, found in IMPORTS.items():
        for target, line, top in found:
            t = _internal(target)
            if t is None or t == m or _layer(t) <= _layer(m):
                continue
            if _front_door(m, t):
                assert not top, f"{m} (line {line}) imports {t} at module level: only lazily"
                continue
            upward.setdefault((m, t), line)
    unexpected = {k: v for k, v in upward.items() if k not in KNOWN_UPWARD}
    assert not unexpected, "upward imports: " + "; ".join(
        f"{m} (line {line}) imports {t}" for (m, t), line in sorted(unexpected.items()))
    stale = sorted(set(KNOWN_UPWARD) - set(upward))
    assert not stale, f"KNOWN_UPWARD entries that no longer occur (remove them): {stale}"


def test_nothing_outside_the_harness_imports_it():
    for m, found in IMPORTS.items():
        if m.startswith("finite_screw.validation"):
            continue
        for target, line, _ in found:
            if _front_door(m, target):
                continue
            assert not (target == "finite_screw.validation" or target.startswith("finite_screw.validation.")), \
                f"{m} (line {line}) imports the harness {target}"


@pytest.mark.parametrize("forbidden", ["tests", "utils", "robot_utils", "conftest", "validation"])
def test_nothing_imports_tests_or_a_top_level_validation(forbidden):
    for m, found in IMPORTS.items():
        for target, line, _ in found:
            assert target.split(".")[0] != forbidden, f"{m} (line {line}) imports {target}"


@pytest.mark.parametrize("module", NUMPY_ONLY)
def test_the_numpy_path_imports_no_numba_or_torch_at_module_level(module):
    """Through every module it imports at module level, too (what runs on ``import``)."""
    graph = _edges(module_level_only=True)
    seen, todo = set(), [module]
    while todo:
        m = todo.pop()
        if m in seen:
            continue
        seen.add(m)
        # Importing a.b.c runs a/__init__ and a/b/__init__ first.
        parts = m.split(".")
        todo += [".".join(parts[:i]) for i in range(1, len(parts)) if ".".join(parts[:i]) in MODULES]
        todo += sorted(graph[m])
    for m in sorted(seen):
        for target, line, top in IMPORTS[m]:
            assert not (top and target.split(".")[0] in HEAVY), \
                f"{module} imports {target} at module level (through {m}, line {line})"
