"""laser_lib's modules import one another in one direction, without circles (issue 40, item 2).

Every import counts: at module level and inside functions, ``import laser_lib.x``,
``from laser_lib import x``, ``from laser_lib.x import y`` and relative ones, read with ``ast``
(nothing is imported to find them). The layers, lowest first, are ``LAYERS``: a module may
import modules of its own layer or of a lower one, and the modules of one layer import one
another without a cycle. A new module gets a layer here.
"""

from __future__ import annotations

import ast
from pathlib import Path

import pytest

REPO = Path(__file__).resolve().parents[1]

# Lowest first. "run configs and plans" sits below "experiments": an experiment that lacks its
# expert's data names the sweep command that rebuilds it (sweep_plan.rebuild_command), which
# builds each run's typed config (configs); executing, checking and reporting runs sit above.
LAYERS: tuple[tuple[str, tuple[str, ...]], ...] = (
    ("tasks", ("__init__", "tasks", "sensors", "fastwipe", "fastsim", "paper_tasks", "envs")),
    ("models and spaces", ("seeding", "data", "policy_stats", "runrecord", "laser", "sac", "vecenv", "wrappers",
                           "captions", "online", "online_plots", "agents", "bench")),
    ("run configs and plans", ("configs", "runlock", "sweep_plan")),
    ("experiments", ("stats", "qualitative", "experiments")),
    ("runs", ("expert_choice", "sweep_checks", "sweep_execute", "sweep_status", "sweep")),
    ("results", ("thresholds", "curves", "experts", "laser_space", "report_rules", "verdicts", "report_tables",
                 "head_start", "both_studies", "report", "analysis", "validation")),
)

Graph = dict[str, dict[str, int]]  # module -> {module it imports: line of the first such import}


def package_imports(package_dir: Path, package: str) -> Graph:
    """Each module of the flat package at ``package_dir`` (named ``package``) -> the package's
    modules it imports anywhere in its file, with the line of the first import of each."""
    modules = {p.stem for p in package_dir.glob("*.py")}
    graph: Graph = {}
    for path in sorted(package_dir.glob("*.py")):
        found: dict[str, int] = {}
        for node in ast.walk(ast.parse(path.read_text(), filename=str(path))):
            for name in _imported(node, package, modules):
                if name != path.stem:
                    found.setdefault(name, node.lineno)
        graph[path.stem] = found
    return graph


def _imported(node: ast.AST, package: str, modules: set[str]) -> list[str]:
    """The package's modules one import statement names (empty for any other node)."""
    if isinstance(node, ast.Import):
        parts = [alias.name.split(".") for alias in node.names]
        return [p[1] for p in parts if p[0] == package and len(p) > 1]
    if not isinstance(node, ast.ImportFrom):
        return []
    if node.level == 0 and node.module is not None:
        parts = node.module.split(".")
        if parts[0] != package:
            return []
        if len(parts) > 1:  # from package.x import y
            return [parts[1]]
    elif node.level == 1 and node.module is not None:  # from .x import y
        return [node.module.split(".")[0]]
    elif node.level != 1:
        return []
    return [alias.name for alias in node.names if alias.name in modules]  # from package import x / from . import x


def cycles(graph: Graph) -> list[list[str]]:
    """One cycle through each strongly connected component of more than one module (Tarjan),
    as a path ``[a, b, ..., a]``; empty when the graph has none."""
    index: dict[str, int] = {}
    low: dict[str, int] = {}
    stack: list[str] = []
    components: list[set[str]] = []

    def visit(v: str) -> None:
        index[v] = low[v] = len(index)
        stack.append(v)
        for w in graph.get(v, {}):
            if w not in graph:
                continue
            if w not in index:
                visit(w)
                low[v] = min(low[v], low[w])
            elif w in stack:
                low[v] = min(low[v], index[w])
        if low[v] == index[v]:
            component = set()
            while True:
                w = stack.pop()
                component.add(w)
                if w == v:
                    break
            if len(component) > 1:
                components.append(component)

    for v in sorted(graph):
        if v not in index:
            visit(v)
    return [_cycle_in(graph, component) for component in components]


def _cycle_in(graph: Graph, component: set[str]) -> list[str]:
    """A shortest cycle through the component's first module (breadth-first within the component)."""
    start = min(component)
    paths = {start: [start]}
    frontier = [start]
    while frontier:
        nxt = []
        for v in frontier:
            for w in sorted(graph[v]):
                if w == start:
                    return paths[v] + [start]
                if w in component and w not in paths:
                    paths[w] = paths[v] + [w]
                    nxt.append(w)
        frontier = nxt
    raise AssertionError(f"no cycle through {start} in {sorted(component)}")  # a component always has one


def describe(graph: Graph, cycle: list[str]) -> str:
    """``a -> b (a.py:12) -> a (b.py:40)``: each step with the line that imports it."""
    steps = [cycle[0]] + [f"{b} ({a}.py:{graph[a][b]})" for a, b in zip(cycle, cycle[1:])]
    return " -> ".join(steps)


def layer_of() -> dict[str, int]:
    """Module -> the index of its layer in ``LAYERS`` (0: lowest)."""
    return {module: i for i, (_, modules) in enumerate(LAYERS) for module in modules}


@pytest.fixture(scope="module")
def graph() -> Graph:
    return package_imports(REPO / "laser_lib", "laser_lib")


def test_laser_lib_has_no_import_cycle(graph):
    found = cycles(graph)
    assert not found, "import cycles in laser_lib:\n" + "\n".join(describe(graph, c) for c in found)


def test_every_module_has_a_layer(graph):
    layers = layer_of()
    assert not sorted(set(graph) - set(layers)), f"modules without a layer in LAYERS: {sorted(set(graph) - set(layers))}"
    assert not sorted(set(layers) - set(graph)), f"LAYERS names modules that do not exist: {sorted(set(layers) - set(graph))}"


def test_imports_go_down_the_layers(graph):
    layers = layer_of()
    upward = [f"{m} ({LAYERS[layers[m]][0]}) imports {d} ({LAYERS[layers[d]][0]}) at {m}.py:{line}"
              for m, deps in sorted(graph.items()) for d, line in sorted(deps.items())
              if m in layers and d in layers and layers[d] > layers[m]]
    assert not upward, "imports from a higher layer:\n" + "\n".join(upward)


def _package(root: Path, files: dict[str, str]) -> Path:
    """A flat package ``pkg`` under ``root`` with these modules (name -> source)."""
    pkg = root / "pkg"
    pkg.mkdir(parents=True)
    for name, text in files.items():
        (pkg / f"{name}.py").write_text(text)
    return pkg


def test_the_checker_finds_a_cycle_through_every_kind_of_import(tmp_path):
    """a -> b at module level, b -> c inside a function, c -> a as ``import pkg.a``: one cycle,
    named with its lines; d's relative imports and e's ``from pkg import`` count too."""
    pkg = _package(tmp_path, {
        "__init__": "",
        "a": "from pkg import b\n",
        "b": "def f():\n    from pkg.c import x\n    return x\n",
        "c": "import os\nimport pkg.a as first\nx = 1\n",
        "d": "from . import a\nfrom .c import x\n",
        "e": "from pkg import d, not_a_module\n",
    })
    graph = package_imports(pkg, "pkg")
    assert graph["a"] == {"b": 1} and graph["b"] == {"c": 2} and graph["c"] == {"a": 2}
    assert graph["d"] == {"a": 1, "c": 2} and graph["e"] == {"d": 1}
    found = cycles(graph)
    assert found == [["a", "b", "c", "a"]]
    assert describe(graph, found[0]) == "a -> b (a.py:1) -> c (b.py:2) -> a (c.py:2)"


def test_the_checker_passes_a_package_without_cycles_and_finds_two_apart(tmp_path):
    acyclic = package_imports(_package(tmp_path / "one", {"a": "from pkg import b\n", "b": "import json\n"}), "pkg")
    assert cycles(acyclic) == []
    two = _package(tmp_path / "two", {"a": "from pkg.b import y\n", "b": "from pkg.a import x\n",
                                      "c": "def f():\n    import pkg.d\n", "d": "from pkg import c\n"})
    assert sorted(cycles(package_imports(two, "pkg"))) == [["a", "b", "a"], ["c", "d", "c"]]
