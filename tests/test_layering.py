"""SPEC's layers, read from the source (AST): what never imports what.

Every ``import`` and ``from ... import`` statement counts, at module level or inside a
function (a lazy import is still a dependency). The rules:

* ``lmi`` imports only ``lmi`` (and third-party packages): it works on any linear map alone.
  The command-line layer every command shares, ``lmi.cli``, is part of ``lmi`` for that reason;
  ``robustwalk.cli`` adds what the robot's compiled kernels need.
* The command-line layer (:data:`CLI_LAYER`) is imported by command modules only: no library
  module of ``robustwalk``, ``poincare`` or ``lmi`` imports it, even indirectly.
* No module imports a command module of ``robustwalk`` or ``lmi`` (the studies are all
  commands, and may use each other's functions).
* The library layers of ``robustwalk`` (every module but its command modules and its
  command-line layer) never import ``lmi``, ``poincare`` or ``studies``.
* Nothing in ``robustwalk``, ``poincare`` or ``lmi`` imports ``studies``.
* ``robustwalk.params`` and ``robustwalk.terrain`` import nothing of ours.
* The models never import the controllers (nor the controller interface), even indirectly.
* The controllers never import the simulator, the gait (``robustwalk.gait``, whose section,
  map and optimiser run the simulator) or the reflex optimisations (``robustwalk.reflexes``),
  even indirectly.
* ``poincare`` never imports the gait optimiser.

A command module is a ``__main__.py`` or a module with an ``if __name__ == "__main__"`` guard;
:data:`ROBUSTWALK_COMMANDS` and :data:`LMI_COMMANDS` list them, and a test keeps the lists and
the source in step.
"""

from __future__ import annotations

import ast
from functools import lru_cache
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[1]
OURS = ("robustwalk", "poincare", "lmi", "studies")
ROBUSTWALK_COMMANDS = {"robustwalk.bench", "robustwalk.design", "robustwalk.walk",
                       "robustwalk.gait.__main__", "robustwalk.params.__main__",
                       "robustwalk.reflexes.optimise_step_down",
                       "robustwalk.reflexes.optimise_step_up",
                       "robustwalk.reflexes.optimise_recovery"}
LMI_COMMANDS = {"lmi.__main__", "lmi.example"}
#: the command-line layer: argument types, exit codes, atomic writes, JSON; the reflex
#: optimisations' frame; the studies' shared options and their stored runs (written atomically)
CLI_LAYER = {"lmi.cli", "robustwalk.cli", "robustwalk.reflexes.command", "studies.options",
             "studies.storage"}


def _module_files() -> dict[str, Path]:
    out = {}
    for pkg in OURS:
        for path in sorted((ROOT / pkg).rglob("*.py")):
            parts = list(path.relative_to(ROOT).with_suffix("").parts)
            if parts[-1] == "__init__":
                parts.pop()
            out[".".join(parts)] = path
    return out


MODULES = _module_files()


def _is_package(name: str) -> bool:
    return MODULES.get(name, Path()).name == "__init__.py"


def imports_of_source(source: str, module: str) -> set[str]:
    """The modules of ours that ``source`` (the text of ``module``) imports, with every
    package whose ``__init__`` the import runs."""
    found = set()
    package = module if _is_package(module) else module.rpartition(".")[0]
    for node in ast.walk(ast.parse(source)):
        if isinstance(node, ast.Import):
            names = [alias.name for alias in node.names]
        elif isinstance(node, ast.ImportFrom):
            if node.level:
                base = package.split(".")
                base = base[:len(base) - (node.level - 1)]
                origin = ".".join(base + ([node.module] if node.module else []))
            else:
                origin = node.module
            # "from pkg import name" imports the module pkg.name when there is one
            names = [f"{origin}.{a.name}" if f"{origin}.{a.name}" in MODULES else origin
                     for a in node.names]
        else:
            continue
        for name in names:
            if name.split(".")[0] not in OURS:
                continue
            parts = name.split(".")
            found.update(".".join(parts[:k]) for k in range(1, len(parts) + 1))
    found.discard(module)
    return {m for m in found if m in MODULES}


@lru_cache(maxsize=None)
def direct_imports(module: str) -> frozenset[str]:
    return frozenset(imports_of_source(MODULES[module].read_text(), module))


def transitive_imports(module: str) -> set[str]:
    seen, todo = set(), [module]
    while todo:
        for dep in direct_imports(todo.pop()):
            if dep not in seen:
                seen.add(dep)
                todo.append(dep)
    seen.discard(module)
    return seen


def _under(name: str, prefix: str) -> bool:
    return name == prefix or name.startswith(prefix + ".")


def _violations(modules, banned, deps=direct_imports) -> list[str]:
    return sorted(f"{m} imports {d}" for m in modules for d in deps(m)
                  if any(_under(d, b) for b in banned))


def _in(prefix: str) -> list[str]:
    return [m for m in MODULES if _under(m, prefix)]


def _has_main_guard(path: Path) -> bool:
    for node in ast.parse(path.read_text()).body:
        if isinstance(node, ast.If) and isinstance(node.test, ast.Compare):
            left = node.test.left
            if isinstance(left, ast.Name) and left.id == "__name__":
                return True
    return False


def _is_command(module: str) -> bool:
    path = MODULES[module]
    return path.name == "__main__.py" or _has_main_guard(path)


def test_the_command_lists_are_the_source():
    assert {m for m in _in("robustwalk") if _is_command(m)} == ROBUSTWALK_COMMANDS
    assert {m for m in _in("lmi") if _is_command(m)} == LMI_COMMANDS
    assert not [m for m in _in("poincare") if _is_command(m)]
    # the studies' shared library (the rest of the package is commands and their command-line
    # layer): the per-step record, the statistics, the riser placement, the figures of
    # App. H, the attenuation and the falls, and the figures' index page
    assert [m for m in _in("studies") if m != "studies" and not _is_command(m)
            and m not in CLI_LAYER] == \
        ["studies.appendix_h", "studies.attenuation_figure", "studies.course_placement",
         "studies.falls_figure", "studies.figure_index", "studies.per_step",
         "studies.statistics"]


def _libraries() -> list[str]:
    commands = ROBUSTWALK_COMMANDS | LMI_COMMANDS | CLI_LAYER
    return [m for m in _in("robustwalk") + _in("poincare") + _in("lmi") + _in("studies")
            if m not in commands and not (_under(m, "studies") and _is_command(m))]


def test_no_library_module_imports_the_command_line_layer():
    libraries = _libraries()
    assert "robustwalk.simulator" in libraries and "lmi.record" in libraries
    assert "poincare.pipeline" in libraries
    assert _violations(libraries, sorted(CLI_LAYER), deps=transitive_imports) == []


def test_no_module_imports_a_command_module():
    commands = sorted(ROBUSTWALK_COMMANDS | LMI_COMMANDS)
    assert _violations(list(MODULES), commands) == []


def test_the_scanner_sees_imports_of_every_form():
    src = ("import robustwalk.layout as L\n"
           "from robustwalk.gait import section\n"
           "from .outputs import design_state\n"
           "def f():\n    from lmi.cli import write_text\n"
           "import numpy\n")
    got = imports_of_source(src, "robustwalk.controllers.base")
    assert {"robustwalk.layout", "robustwalk.gait.section", "robustwalk.gait",
            "robustwalk.controllers.outputs", "lmi.cli", "lmi"} <= got
    assert "numpy" not in got
    found = _violations(["robustwalk.controllers.base"], ["robustwalk.gait"],
                        deps=lambda m: got)
    assert found == ["robustwalk.controllers.base imports robustwalk.gait",
                     "robustwalk.controllers.base imports "
                     "robustwalk.gait.section"]


def test_lmi_imports_only_lmi():
    assert _violations(_in("lmi"), ["robustwalk", "poincare", "studies"]) == []


def test_robustwalk_library_layers_import_no_outer_package_and_no_command():
    library = [m for m in _in("robustwalk") if m not in ROBUSTWALK_COMMANDS | CLI_LAYER]
    assert "robustwalk.simulator" in library and "robustwalk.gait.section" in library
    banned = ["lmi", "poincare", "studies", *ROBUSTWALK_COMMANDS]
    assert _violations(library, banned) == []


def test_nothing_but_studies_imports_studies():
    assert _violations(_in("robustwalk") + _in("poincare") + _in("lmi"), ["studies"]) == []


@pytest.mark.parametrize("module", ["robustwalk.params", "robustwalk.terrain"])
def test_params_and_terrain_import_nothing_of_ours(module):
    assert direct_imports(module) <= {"robustwalk"}  # the package itself, which imports nothing
    assert direct_imports("robustwalk") == frozenset()


def test_models_never_import_controllers():
    banned = ["robustwalk.controllers", "robustwalk.controllers.interface"]
    assert _violations(_in("robustwalk.models"), banned, deps=transitive_imports) == []


def test_controllers_import_neither_simulator_nor_gait():
    banned = ["robustwalk.simulator", "robustwalk._fastloop", "robustwalk.gait",
              "robustwalk.reflexes"]
    assert _violations(_in("robustwalk.controllers"), banned, deps=transitive_imports) == []


def test_poincare_can_use_the_section_without_the_optimiser():
    assert "robustwalk.gait.optimize" not in transitive_imports("robustwalk.gait.section")
    assert _violations(_in("poincare"), ["robustwalk.gait.optimize"],
                       deps=transitive_imports) == []


#: modules written by a generator (``scripts/generate_dynamics.py``), not by hand
GENERATED = {"robustwalk.models._generated"}
#: the longest a hand-written module may be: one topic, readable in one sitting
MAX_MODULE_LINES = 500


def test_no_hand_written_module_is_over_500_lines():
    long = {m: n for m, p in MODULES.items() if m not in GENERATED
            and (n := len(p.read_text().splitlines())) > MAX_MODULE_LINES}
    assert long == {}
    assert GENERATED <= set(MODULES)


def _import_cycles(graph: dict | None = None) -> list[list[str]]:
    """The circles of the import graph (strongly connected components of more than one
    module). An edge from a module to a package that contains it is left out: importing a
    sibling runs the package's ``__init__``, which is already being imported, so it is no
    circle; every other import, lazy ones included, counts. ``graph``: module -> the modules
    it imports (default: ours, read from the source)."""
    import sys

    if graph is None:
        graph = {m: set(direct_imports(m)) for m in MODULES}
    graph = {m: {d for d in deps if not _under(m, d)} for m, deps in graph.items()}
    index, low, stack, on, cycles = {}, {}, [], set(), []
    counter = [0]
    limit = sys.getrecursionlimit()
    sys.setrecursionlimit(max(limit, 10 * len(graph)))

    def visit(v):
        index[v] = low[v] = counter[0]
        counter[0] += 1
        stack.append(v)
        on.add(v)
        for w in graph[v]:
            if w not in index:
                visit(w)
                low[v] = min(low[v], low[w])
            elif w in on:
                low[v] = min(low[v], index[w])
        if low[v] == index[v]:
            comp = []
            while True:
                w = stack.pop()
                on.discard(w)
                comp.append(w)
                if w == v:
                    break
            if len(comp) > 1:
                cycles.append(sorted(comp))

    try:
        for v in graph:
            if v not in index:
                visit(v)
    finally:
        sys.setrecursionlimit(limit)
    return cycles


def test_no_module_imports_a_module_that_imports_it_back():
    assert _import_cycles() == []


def test_the_cycle_finder_finds_a_circle_and_ignores_a_package_facade():
    # a.handles imports a.adapters, which imports a.handles back (a lazy import counts too)
    mutual = {"a": set(), "a.handles": {"a", "a.adapters"}, "a.adapters": {"a", "a.handles"}}
    assert _import_cycles(mutual) == [["a.adapters", "a.handles"]]
    # the package's __init__ importing its submodules, which import their package: no circle
    facade = {"a": {"a.handles", "a.adapters"}, "a.handles": {"a"}, "a.adapters": {"a"}}
    assert _import_cycles(facade) == []


def test_the_layers_below_the_reflexes_never_import_them():
    """The gait (its optimiser, section and start) sits below the reflex optimisations, which
    walk it; the package's ``__init__`` of the controllers and its command-line facade
    import no controller."""
    assert _violations(_in("robustwalk.gait"), ["robustwalk.reflexes"]) == []
    assert direct_imports("robustwalk.controllers") <= {"robustwalk"}
    assert "robustwalk.gait" not in direct_imports("robustwalk.cli")
