"""The import graph of finite_screw/ and validation/ (installed as
finite_screw.validation): no cycle, and every import points down the layers
(docs/model.md, README "Architecture"):

    errors -> vectors, screw, rotations, homogeneous, algebra -> model -> settings
      -> io (readers) -> evaluators, torch_backend, closures -> robot
      -> registry (robots re-exports it), ik, compat, cli -> validation

An import may also stay within its own layer. Every module is parsed with
``ast`` (nothing is imported), and every import counts, function-level lazy
ones included: a lazy import still ties the two modules together, and a
circle of them is what made the old tree hard to follow.

The same parse checks the rest of issue #21's "done when" list: no private
name (``_x``) is imported from, or read off, a project module in another
folder; the peers (pinocchio, mujoco, pydrake, pytorch_kinematics) are
imported only under ``validation/adapters/``; no file is over 800 lines; and
``object.__setattr__`` (mutating a frozen object) appears in ``__post_init__``
only. Each check is a function of the parsed modules, so that it can be run
on a scratch tree too.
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
    "finite_screw.vectors": 1,
    "finite_screw.screw": 1,
    "finite_screw.rotations": 1,
    "finite_screw.homogeneous": 1,
    "finite_screw.algebra": 1,
    # The joint charts (q (+) dv): numpy and torch ops on a Robot's or Model's joints, duck-typed.
    "finite_screw.configuration": 2,
    # The IK's damped least-squares step (numpy; numba and torch imported lazily).
    "finite_screw.dls": 1,
    "finite_screw.model": 2,
    "finite_screw.settings": 3,
    "finite_screw.io": 4,
    "finite_screw.evaluators": 5,
    # The torch face reads a Robot's Model only; Robot.to_torch hands over to it.
    "finite_screw.torch_backend": 5.5,
    # Closed loops: the Robot's public API and the readers' closure records;
    # below Robot, which may hand over to it.
    "finite_screw.closures": 5.5,
    "finite_screw.robot": 6,
    # The package's face re-exports Robot and the layers below it.
    "finite_screw": 6.5,
    # The robot registry; "robots" re-exports it under the name users write.
    "finite_screw.registry": 7,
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
#: A package stands for itself and every module below it (the numpy evaluator
#: package: both orders).
NUMPY_ONLY = ("finite_screw", "finite_screw.robot", "finite_screw.evaluators.numpy",
              "finite_screw.evaluators.frame_columns", "finite_screw.model",
              "finite_screw.rotations", "finite_screw.homogeneous", "finite_screw.io", "finite_screw.settings",
              "finite_screw.registry", "finite_screw.robots", "finite_screw.ik", "finite_screw.cli")
HEAVY = ("numba", "llvmlite", "torch")


# ---------------------------------------------------------------------- the graph


def _modules(roots=None) -> dict[str, tuple[Path, bool]]:
    """module name -> (file, is a package), of every ``.py`` under ``roots``
    (source folder -> package name; ROOTS by default)."""
    found = {}
    for folder, name in (ROOTS if roots is None else roots).items():
        for path in sorted(folder.rglob("*.py")):
            if "__pycache__" in path.parts:
                continue
            parts = list(path.relative_to(folder).with_suffix("").parts)
            is_package = parts[-1] == "__init__"
            if is_package:
                parts = parts[:-1]
            found[".".join([name, *parts])] = (path, is_package)
        # A compiled extension (its C source, or the built library) is a
        # module too, one that imports nothing of ours: without it an import
        # of it would count as one of its package.
        for path in sorted(folder.rglob("*")):
            if path.suffix in (".c", ".so", ".pyd") and "__pycache__" not in path.parts:
                stem = path.name.split(".")[0]
                if stem.isidentifier():
                    parts = [*path.relative_to(folder).parent.parts, stem]
                    found.setdefault(".".join([name, *parts]), (None, False))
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


def test_the_numpy_only_modules_exist():
    stale = [m for m in NUMPY_ONLY if m not in MODULES]
    assert not stale, f"NUMPY_ONLY names modules that are gone (update it): {stale}"


@pytest.mark.parametrize("module", sorted(
    m for m in MODULES if any(m == p or (p != PACKAGE and m.startswith(p + ".")) for p in NUMPY_ONLY)))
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


# ---------------------------------------------------------------------- private names, peers, size, frozen objects
#
# Issue #21's "done when" list. Each finder takes a module table (from
# ``_modules``) and returns its findings as "module (line N): what" strings,
# so that the test says where to look.

#: The peer libraries: only the adapters (validation/adapters/) may import them.
PEERS = ("pinocchio", "mujoco", "pydrake", "pytorch_kinematics")
ADAPTERS = "finite_screw.validation.adapters"
#: Calls that import a module named by a string.
IMPORT_CALLS = ("import_module", "__import__", "import_peer")
MAX_LINES = 800


def _private(name: str) -> bool:
    return name.startswith("_") and not (name.startswith("__") and name.endswith("__"))


def _folder(module: str, modules) -> str:
    """The package whose folder holds ``module``'s file: the folder that may
    share its private names (a package's own names live in its folder)."""
    return module if modules[module][1] else module.rpartition(".")[0]


def _home(module: str, name: str, modules) -> str:
    """The folder (a package name) that private ``name`` read off ``module``
    belongs to: a private submodule belongs to ``module``'s package, a private
    attribute to the folder of ``module``'s file."""
    return module if f"{module}.{name}" in modules else _folder(module, modules)


def _absolute(module: str, is_package: bool, node: ast.ImportFrom) -> str:
    if not node.level:
        return node.module or ""
    base = (module if is_package else module.rpartition(".")[0]).split(".")
    base = base[: len(base) - (node.level - 1)]
    return ".".join(base + ([node.module] if node.module else []))


def _private_path(dotted: str, here: str, modules, line: int, module: str) -> list[str]:
    """Findings for the private components of a module path ``a.b._c.d``
    imported from folder ``here``."""
    parts = dotted.split(".")
    found = []
    for i in range(1, len(parts)):
        if _private(parts[i]) and ".".join(parts[:i]) in modules and ".".join(parts[:i]) != here:
            found.append(f"{module} (line {line}) imports the private module {'.'.join(parts[: i + 1])}")
            break
    return found


class _PrivateReads(ast.NodeVisitor):
    """Private names of project modules in other folders: imported
    (``from pkg.mod import _x``, ``from .. import _mod``, ``import pkg._mod``)
    or read off an imported module (``mod._x``, ``getattr(mod, "_x")``).

    Names bound by imports are looked up through the enclosing function
    scopes; a name a scope also binds otherwise (an argument, an assignment)
    is taken as a module only where the scope imports it."""

    def __init__(self, module: str, is_package: bool, modules):
        self.module, self.is_package, self.modules = module, is_package, modules
        self.here = _folder(module, modules) if module in modules else module.rpartition(".")[0]
        self.found: list[str] = []
        self.scopes: list[dict[str, str | None]] = []

    # -- bindings

    def _bindings(self, body) -> dict[str, str | None]:
        """name -> project module (or None: bound to something else) for one scope."""
        bound: dict[str, str | None] = {}
        for node in _walk_scope(body):
            if isinstance(node, ast.Import):
                for alias in node.names:
                    if alias.asname:
                        if alias.name in self.modules:
                            bound[alias.asname] = alias.name
                    else:
                        top = alias.name.split(".")[0]
                        if top in self.modules:
                            bound[top] = top
            elif isinstance(node, ast.ImportFrom):
                base = _absolute(self.module, self.is_package, node)
                for alias in node.names:
                    full = f"{base}.{alias.name}"
                    if full in self.modules:
                        bound[alias.asname or alias.name] = full
            elif isinstance(node, ast.Name) and isinstance(node.ctx, (ast.Store, ast.Del)):
                bound.setdefault(node.id, None)
            elif isinstance(node, ast.arg):
                bound.setdefault(node.arg, None)
            elif isinstance(node, (ast.FunctionDef, ast.AsyncFunctionDef, ast.ClassDef)):
                bound.setdefault(node.name, None)
        return bound

    def _lookup(self, name: str) -> str | None:
        for scope in reversed(self.scopes):
            if name in scope:
                return scope[name]
        return None

    def visit_Module(self, node):
        self.scopes.append(self._bindings(node.body))
        self.generic_visit(node)
        self.scopes.pop()

    def _function(self, node):
        args = [a for a in ast.walk(node.args) if isinstance(a, ast.arg)]
        body = node.body if isinstance(node.body, list) else [node.body]
        scope = self._bindings(body)
        for a in args:
            scope.setdefault(a.arg, None)
        self.scopes.append(scope)
        self.generic_visit(node)
        self.scopes.pop()

    visit_FunctionDef = visit_AsyncFunctionDef = visit_Lambda = _function

    # -- the reads

    def _report(self, owner: str, name: str, line: int, how: str):
        if _private(name) and _home(owner, name, self.modules) != self.here:
            self.found.append(f"{self.module} (line {line}) {how} {owner}.{name}")

    def visit_Import(self, node):
        for alias in node.names:
            self.found += _private_path(alias.name, self.here, self.modules, node.lineno, self.module)

    def visit_ImportFrom(self, node):
        base = _absolute(self.module, self.is_package, node)
        if base in self.modules:
            self.found += _private_path(base, self.here, self.modules, node.lineno, self.module)
            for alias in node.names:
                self._report(base, alias.name, node.lineno, "imports")

    def _owner(self, node) -> str | None:
        """The project module an expression ``a.b.c`` names, or None."""
        if isinstance(node, ast.Name):
            return self._lookup(node.id)
        if isinstance(node, ast.Attribute):
            owner = self._owner(node.value)
            if owner is not None and f"{owner}.{node.attr}" in self.modules:
                return f"{owner}.{node.attr}"
        return None

    def visit_Attribute(self, node):
        owner = self._owner(node.value)
        if owner is not None:
            self._report(owner, node.attr, node.lineno, "reads")
        self.generic_visit(node)

    def visit_Call(self, node):
        if isinstance(node.func, ast.Name) and node.func.id in ("getattr", "hasattr", "setattr") \
                and len(node.args) >= 2 and isinstance(node.args[1], ast.Constant) \
                and isinstance(node.args[1].value, str):
            owner = self._owner(node.args[0])
            if owner is not None:
                self._report(owner, node.args[1].value, node.lineno, f"{node.func.id}s")
        self.generic_visit(node)


def _walk_scope(body):
    """The nodes of one scope: into blocks, not into nested functions or classes
    (their names are bound here, their bodies are scopes of their own)."""
    todo = list(body)
    while todo:
        node = todo.pop()
        yield node
        if isinstance(node, (ast.FunctionDef, ast.AsyncFunctionDef, ast.ClassDef, ast.Lambda)):
            if not isinstance(node, ast.Lambda):
                todo += node.decorator_list
            continue
        todo += list(ast.iter_child_nodes(node))


def _parse(path: Path) -> ast.Module:
    return ast.parse(path.read_text(encoding="utf-8"), str(path))


def private_reads(modules) -> list[str]:
    found = []
    for m, (path, is_package) in sorted(modules.items(), key=lambda kv: kv[0]):
        if path is not None:
            visitor = _PrivateReads(m, is_package, modules)
            visitor.visit(_parse(path))
            found += visitor.found
    return found


def peer_imports(modules) -> list[str]:
    """Imports of a peer library outside the adapters, lazy ones and
    ``importlib.import_module("mujoco")`` included."""
    found = []
    for m, (path, is_package) in sorted(modules.items(), key=lambda kv: kv[0]):
        if path is None or m == ADAPTERS or m.startswith(ADAPTERS + "."):
            continue
        for node in ast.walk(_parse(path)):
            names = []
            if isinstance(node, ast.Import):
                names = [a.name for a in node.names]
            elif isinstance(node, ast.ImportFrom) and not node.level:
                names = [node.module or ""]
            elif isinstance(node, ast.Call) and node.args and isinstance(node.args[0], ast.Constant) \
                    and isinstance(node.args[0].value, str):
                func = node.func
                called = func.attr if isinstance(func, ast.Attribute) else getattr(func, "id", None)
                if called in IMPORT_CALLS:
                    names = [node.args[0].value]
            for name in names:
                if name.split(".")[0] in PEERS:
                    found.append(f"{m} (line {node.lineno}) imports {name}")
    return found


def long_files(modules) -> list[str]:
    found = []
    for m, (path, _) in sorted(modules.items(), key=lambda kv: kv[0]):
        if path is not None:
            n = len(path.read_text(encoding="utf-8").splitlines())
            if n > MAX_LINES:
                found.append(f"{m} ({path.name}): {n} lines")
    return found


def frozen_mutations(modules, package: str = PACKAGE) -> list[str]:
    """``object.__setattr__`` in ``package`` (not the harness) outside ``__post_init__``."""
    found = []
    for m, (path, _) in sorted(modules.items(), key=lambda kv: kv[0]):
        if path is None or m.startswith(PACKAGE + ".validation") or not (m == package or m.startswith(package + ".")):
            continue

        def visit(node, function):
            if isinstance(node, (ast.FunctionDef, ast.AsyncFunctionDef, ast.Lambda)):
                function = getattr(node, "name", "<lambda>")
            if isinstance(node, ast.Attribute) and node.attr == "__setattr__" \
                    and isinstance(node.value, ast.Name) and node.value.id == "object" and function != "__post_init__":
                found.append(f"{m} (line {node.lineno}) object.__setattr__ in {function or 'module level'}")
            for child in ast.iter_child_nodes(node):
                visit(child, function)

        visit(_parse(path), None)
    return found


def test_no_private_name_crosses_a_folder():
    found = private_reads(MODULES)
    assert not found, "private names read from another folder (give them a public internal name, or move " \
                      "them):\n  " + "\n  ".join(found)


def test_peers_are_imported_only_by_the_adapters():
    found = peer_imports(MODULES)
    assert not found, "peer imports outside validation/adapters/:\n  " + "\n  ".join(found)


def test_no_file_over_800_lines():
    found = long_files(MODULES)
    assert not found, f"files over {MAX_LINES} lines:\n  " + "\n  ".join(found)


def test_no_frozen_object_is_mutated_after_construction():
    found = frozen_mutations(MODULES)
    assert not found, "object.__setattr__ outside __post_init__:\n  " + "\n  ".join(found)


def test_the_checks_find_offenders(tmp_path):
    """Each finder on a scratch tree with one offender of each kind (and
    look-alikes that are fine): what passes above is not a blind check."""
    files = {
        "finite_screw/__init__.py": "_top = 1\n",
        "finite_screw/a/__init__.py": "",
        "finite_screw/a/x.py": "_secret = 1\npublic = 2\n",
        "finite_screw/a/_priv.py": "value = 1\n",
        "finite_screw/a/_ext.c": "",
        "finite_screw/a/same.py": "from .x import _secret\nfrom . import _priv, x\ny = x._secret\n",
        "finite_screw/b/__init__.py": "",
        "finite_screw/b/bad.py": (
            "from ..a.x import _secret\n"            # 1
            "from ..a import _priv\n"                # 2
            "import finite_screw.a._priv as p\n"     # 3
            "from ..a import x as mod\n"
            "from .. import _top\n"                  # 5
            "from ..a._ext import Kernel\n"          # 6
            "def f(mod):\n    return mod._secret\n"  # an argument, not the module: fine
            "z = mod._secret\n"                      # 9
            "w = getattr(mod, '_secret')\n"          # 10
            "ok = mod.public\n"
            "def g():\n    import pinocchio\n"       # 13
            "    __import__('mujoco')\n"             # 14
            "class A:\n"
            "    def __post_init__(self):\n        object.__setattr__(self, 'a', 1)\n"
            "    def later(self):\n        object.__setattr__(self, 'a', 2)\n"),  # 19
        "validation/__init__.py": "",
        "validation/adapters/__init__.py": "import pinocchio\n",
        "validation/other.py": "def f():\n    from pydrake.math import RigidTransform\n",
    }
    files["finite_screw/b/bad.py"] += "x = 0\n" * (MAX_LINES + 1 - files["finite_screw/b/bad.py"].count("\n"))
    for name, text in files.items():
        (tmp_path / name).parent.mkdir(parents=True, exist_ok=True)
        (tmp_path / name).write_text(text)
    modules = _modules({tmp_path / "finite_screw": "finite_screw", tmp_path / "validation": "finite_screw.validation"})
    lines = lambda found: sorted(int(f.split("(line ")[1].split(")")[0]) for f in found)  # noqa: E731
    assert lines(private_reads(modules)) == [1, 2, 3, 5, 6, 9, 10]
    assert [f.split(" (")[0] for f in peer_imports(modules)] == ["finite_screw.b.bad", "finite_screw.b.bad",
                                                                   "finite_screw.validation.other"]
    assert long_files(modules) == [f"finite_screw.b.bad (bad.py): {MAX_LINES + 1} lines"]
    assert lines(frozen_mutations(modules)) == [19]
