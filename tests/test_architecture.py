"""The package's architecture, read from its source: imports parsed with ``ast``, nothing imported.

- no module imports another module's private (``_underscore``) name;
- no module reaches into a private attribute that another kinesynth module owns (``robot._cache = ...``,
  ``module._helper``, ``getattr(x, "_name")``);
- no import cycles among kinesynth modules (imports inside functions count: a cycle that only works
  because one side imports lazily is still a cycle);
- dependencies point one way: robots <- solvers <- synthesis <- scenario / cli (the shared base modules
  errors, io, validation, trajectory import none of these; the package's ``__init__`` is the facade
  over robots, solvers and synthesis).

The checks are functions of ``{module name: source}`` so that the tests at the end can run them on small
made-up packages, where each violation is known.
"""

from __future__ import annotations

import ast
import functools
from collections.abc import Iterator
from dataclasses import dataclass
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[1]
PACKAGE = "kinesynth"

#: the layer of each top-level part of the package: a module may import only from layers <= its own
LAYERS = {
    "errors": 0,
    "io": 0,
    "validation": 0,
    "trajectory": 0,
    "robots": 1,
    "solvers": 2,
    "synthesis": 3,
    "": 4,  # kinesynth/__init__.py: the public facade
    "scenario": 5,
    "cli": 5,
}


@dataclass(frozen=True)
class Module:
    name: str
    source: str
    is_package: bool = False

    @functools.cached_property
    def tree(self) -> ast.Module:
        return ast.parse(self.source, filename=self.name)


@dataclass(frozen=True)
class Import:
    """One name imported by ``module`` (line ``line``): ``target`` is the module it comes from (the
    submodule itself for ``from pkg import submodule``), ``name`` the name (None for ``import x``)."""

    module: str
    line: int
    target: str
    name: str | None


def package_modules(root: Path = ROOT, package: str = PACKAGE) -> dict[str, Module]:
    modules = {}
    for path in sorted((root / package).rglob("*.py")):
        parts = list(path.relative_to(root).with_suffix("").parts)
        is_package = parts[-1] == "__init__"
        if is_package:
            parts = parts[:-1]
        modules[".".join(parts)] = Module(".".join(parts), path.read_text(encoding="utf-8"), is_package)
    return modules


def _absolute(module: Module, level: int, name: str | None) -> str:
    """The absolute module name of a (possibly relative) ``from`` import."""
    if level == 0:
        return name or ""
    base = module.name.split(".")
    base = base if module.is_package else base[:-1]
    base = base[: len(base) - (level - 1)]
    return ".".join(base + ([name] if name else []))


def imports(module: Module, known: set[str]) -> Iterator[Import]:
    """Every import of a kinesynth module by ``module`` (anywhere in the file, functions included)."""
    for node in ast.walk(module.tree):
        if isinstance(node, ast.Import):
            for alias in node.names:
                if alias.name.split(".")[0] == PACKAGE:
                    yield Import(module.name, node.lineno, alias.name, None)
        elif isinstance(node, ast.ImportFrom):
            origin = _absolute(module, node.level, node.module)
            if origin.split(".")[0] != PACKAGE:
                continue
            for alias in node.names:
                submodule = f"{origin}.{alias.name}"
                if submodule in known:
                    yield Import(module.name, node.lineno, submodule, None)
                else:
                    yield Import(module.name, node.lineno, origin, alias.name)


def _private(name: str) -> bool:
    return name.startswith("_") and not (name.startswith("__") and name.endswith("__"))


# ----------------------------------------------------------------------------------------------------
# The checks
# ----------------------------------------------------------------------------------------------------
def private_imports(modules: dict[str, Module]) -> list[str]:
    """``from kinesynth.x import _name`` in a module other than kinesynth.x."""
    known = set(modules)
    return [
        f"{i.module}:{i.line}: imports the private name {i.name!r} of {i.target}"
        for module in modules.values()
        for i in imports(module, known)
        if i.name is not None and _private(i.name) and i.target != i.module
    ]


def _members(tree: ast.Module) -> set[str]:
    """The private attributes a module's classes own: class attributes and methods, and what their
    methods assign on ``self`` / ``cls`` (what another module could reach as ``obj._x``)."""
    owned = set()
    for cls in (n for n in ast.walk(tree) if isinstance(n, ast.ClassDef)):
        for node in cls.body:
            if isinstance(node, ast.FunctionDef | ast.AsyncFunctionDef | ast.ClassDef):
                owned.add(node.name)
            elif isinstance(node, ast.Assign):
                owned.update(t.id for t in node.targets if isinstance(t, ast.Name))
            elif isinstance(node, ast.AnnAssign) and isinstance(node.target, ast.Name):
                owned.add(node.target.id)
        for node in ast.walk(cls):
            if isinstance(node, ast.Attribute) and isinstance(node.ctx, ast.Store) and _is_self(node.value):
                owned.add(node.attr)
    return {name for name in owned if _private(name)}


def _owned(tree: ast.Module) -> set[str]:
    """Every private name a module defines or assigns (its own, whatever it is bound to)."""
    owned = set(_members(tree))
    for node in ast.walk(tree):
        if isinstance(node, ast.FunctionDef | ast.AsyncFunctionDef | ast.ClassDef):
            owned.add(node.name)
        elif isinstance(node, ast.Name) and isinstance(node.ctx, ast.Store):
            owned.add(node.id)
    return {name for name in owned if _private(name)}


def _is_self(node: ast.expr) -> bool:
    return isinstance(node, ast.Name) and node.id in ("self", "cls")


def _attribute_reaches(tree: ast.Module) -> Iterator[tuple[int, ast.expr | None, str]]:
    """(line, object, private name) of every ``obj._name`` and ``getattr/setattr/hasattr(obj, "_name")``."""
    for node in ast.walk(tree):
        if isinstance(node, ast.Attribute) and _private(node.attr):
            yield node.lineno, node.value, node.attr
        elif (
            isinstance(node, ast.Call)
            and isinstance(node.func, ast.Name)
            and node.func.id in ("getattr", "setattr", "hasattr", "delattr")
            and len(node.args) >= 2
            and isinstance(node.args[1], ast.Constant)
            and isinstance(node.args[1].value, str)
            and _private(node.args[1].value)
        ):
            yield node.lineno, node.args[0], node.args[1].value


def _module_aliases(module: Module, known: set[str]) -> dict[str, str]:
    """Local names bound to kinesynth modules (``from kinesynth.solvers import timing``, ``import x as y``)."""
    aliases = {}
    for node in ast.walk(module.tree):
        if isinstance(node, ast.Import):
            for alias in node.names:
                if alias.name in known and alias.asname:
                    aliases[alias.asname] = alias.name
        elif isinstance(node, ast.ImportFrom):
            origin = _absolute(module, node.level, node.module)
            for alias in node.names:
                if f"{origin}.{alias.name}" in known:
                    aliases[alias.asname or alias.name] = f"{origin}.{alias.name}"
    return aliases


def private_reaches(modules: dict[str, Module]) -> list[str]:
    """Private attributes a module uses but does not own, when a class of another kinesynth module owns
    them (or when they are read off a kinesynth module). Third-party private attributes are not
    kinesynth's to police here."""
    known = set(modules)
    owners: dict[str, set[str]] = {}
    for module in modules.values():
        for name in _members(module.tree):
            owners.setdefault(name, set()).add(module.name)
    problems = []
    for module in modules.values():
        mine = _owned(module.tree)
        aliases = _module_aliases(module, known)
        for line, obj, name in _attribute_reaches(module.tree):
            if isinstance(obj, ast.Name) and obj.id in aliases and aliases[obj.id] != module.name:
                problems.append(f"{module.name}:{line}: uses {name!r} of module {aliases[obj.id]}")
            elif name not in mine and owners.get(name, set()) - {module.name}:
                where = ", ".join(sorted(owners[name]))
                problems.append(
                    f"{module.name}:{line}: reaches the private attribute {name!r} owned by {where}"
                )
    return problems


def import_graph(modules: dict[str, Module]) -> dict[str, set[str]]:
    known = set(modules)
    graph: dict[str, set[str]] = {name: set() for name in modules}
    for module in modules.values():
        for i in imports(module, known):
            target = i.target
            while target not in known and "." in target:
                target = target.rsplit(".", 1)[0]
            if target in known and target != module.name:
                graph[module.name].add(target)
    return graph


def cycles(modules: dict[str, Module]) -> list[list[str]]:
    """The strongly connected components of the import graph with more than one module (Tarjan)."""
    graph = import_graph(modules)
    index: dict[str, int] = {}
    low: dict[str, int] = {}
    stack: list[str] = []
    on_stack: set[str] = set()
    found: list[list[str]] = []

    def visit(node: str) -> None:
        index[node] = low[node] = len(index)
        stack.append(node)
        on_stack.add(node)
        for nxt in sorted(graph[node]):
            if nxt not in index:
                visit(nxt)
                low[node] = min(low[node], low[nxt])
            elif nxt in on_stack:
                low[node] = min(low[node], index[nxt])
        if low[node] == index[node]:
            component = []
            while True:
                top = stack.pop()
                on_stack.discard(top)
                component.append(top)
                if top == node:
                    break
            if len(component) > 1:
                found.append(sorted(component))

    for node in sorted(graph):
        if node not in index:
            visit(node)
    return found


def layer(name: str) -> int | None:
    parts = name.split(".")
    if parts[0] != PACKAGE:
        return None
    return LAYERS.get(parts[1] if len(parts) > 1 else "")


def upward_imports(modules: dict[str, Module]) -> list[str]:
    known = set(modules)
    problems = []
    for module in modules.values():
        own = layer(module.name)
        for i in imports(module, known):
            theirs = layer(i.target)
            if own is not None and theirs is not None and theirs > own:
                problems.append(f"{module.name}:{i.line}: imports {i.target} (a layer above it)")
    return problems


def unlayered(modules: dict[str, Module]) -> list[str]:
    return [name for name in modules if layer(name) is None]


# ----------------------------------------------------------------------------------------------------
# The package
# ----------------------------------------------------------------------------------------------------
MODULES = package_modules()


def _report(problems: list[str]) -> str:
    return "\n".join(["", *problems])


def test_every_module_is_found_and_has_a_layer() -> None:
    assert {"kinesynth", "kinesynth.cli", "kinesynth.scenario.runner", "kinesynth.robots.model"} <= set(
        MODULES
    )
    assert unlayered(MODULES) == []


def test_no_module_imports_another_modules_private_name() -> None:
    problems = private_imports(MODULES)
    assert not problems, _report(problems)


def test_no_module_reaches_into_another_modules_private_attributes() -> None:
    problems = private_reaches(MODULES)
    assert not problems, _report(problems)


def test_no_import_cycles() -> None:
    found = cycles(MODULES)
    assert not found, _report([" <-> ".join(c) for c in found])


def test_dependencies_point_one_way() -> None:
    problems = upward_imports(MODULES)
    assert not problems, _report(problems)


# ----------------------------------------------------------------------------------------------------
# The checks themselves, on made-up packages
# ----------------------------------------------------------------------------------------------------
def made_up(**sources: str) -> dict[str, Module]:
    """Modules ``kinesynth.<name>`` (``__`` for a dot; a trailing ``__init`` makes a package)."""
    modules = {}
    for key, source in sources.items():
        dotted = key.replace("__", ".")
        is_package = dotted.endswith(".init")
        name = PACKAGE + ("." + dotted.removesuffix(".init") if dotted != "init" else "")
        modules[name.removesuffix(".init")] = Module(name.removesuffix(".init"), source, is_package)
    return modules


def test_private_imports_are_found() -> None:
    modules = made_up(
        robots__model="_CACHE = {}\ndef _helper(): ...\n",
        solvers__posture="from kinesynth.robots.model import _helper, load\n",
        solvers__qp="from ..robots.model import _CACHE\n",
        robots__skin="from kinesynth.robots.model import load\n",
    )
    problems = private_imports(modules)
    assert len(problems) == 2
    assert "kinesynth.solvers.posture:1: imports the private name '_helper'" in problems[0] + problems[1]
    assert any("kinesynth.solvers.qp" in p and "'_CACHE'" in p for p in problems)


def test_private_attribute_reaches_are_found() -> None:
    modules = made_up(
        robots__model="class Robot:\n    def __init__(self):\n        self._fk_key = None\n",
        solvers__linearisation="def reset(robot):\n    robot._fk_key = None\n",
        solvers__other="from kinesynth.robots import model\nx = model._anything\n",
        solvers__lookup="def f(robot):\n    return getattr(robot, '_fk_key')\n",
        solvers__fine="class A:\n    def __init__(self):\n        self._own = 1\n    def f(self, o):\n        return o._own\n",
        solvers__helpers="def _scale(x):\n    return x\n",
        synthesis__third_party="def f(interpolator):\n    return interpolator._scale\n",
    )
    problems = private_reaches(modules)
    assert sorted(p.split(":")[0] for p in problems) == [
        "kinesynth.solvers.linearisation",
        "kinesynth.solvers.lookup",
        "kinesynth.solvers.other",
    ]


def test_cycles_are_found_through_lazy_imports_and_packages() -> None:
    modules = made_up(
        scenario__init="from kinesynth.scenario.schema import load\n",
        scenario__schema="def load():\n    from kinesynth.scenario import checks\n",
        scenario__checks="from kinesynth.scenario.schema import load\n",
        scenario__plots="import numpy\n",
        scenario__runner="from kinesynth.scenario import plots\n",
    )
    assert cycles(modules) == [["kinesynth.scenario.checks", "kinesynth.scenario.schema"]]
    acyclic = made_up(
        scenario__init="from kinesynth.scenario.runner import run\n",
        scenario__runner="from kinesynth.scenario import plots\n",
        scenario__plots="import numpy\n",
    )
    assert cycles(acyclic) == []


def test_upward_imports_are_found() -> None:
    modules = made_up(
        robots__model="from kinesynth.solvers.posture import project\n",
        solvers__posture="from kinesynth.robots import model\n",
        synthesis__verbs="def f():\n    from kinesynth.scenario import runner\n",
        scenario__runner="from kinesynth.synthesis.verbs import f\nimport kinesynth\n",
        trajectory="from kinesynth.robots.model import Robot\n",
    )
    problems = upward_imports(modules)
    assert sorted(p.split(":")[0] for p in problems) == [
        "kinesynth.robots.model",
        "kinesynth.synthesis.verbs",
        "kinesynth.trajectory",
    ]


@pytest.mark.parametrize("check", [private_imports, private_reaches, upward_imports])
def test_checks_are_quiet_on_a_clean_package(check) -> None:
    modules = made_up(
        robots__model="class Robot:\n    def __init__(self):\n        self._key = 1\n    def clear(self):\n        self._key = None\n",
        solvers__posture="from kinesynth.robots.model import Robot\ndef f(r: Robot):\n    r.clear()\n",
    )
    assert check(modules) == []
