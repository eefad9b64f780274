"""The layout is the data flow: every import between graspkb's modules points down a layer.

The layers, bottom to top (README, "Architecture"): the core that everything may import;
the knowledge base; decomposition; learning and the bundled data; the hand model; planning
and its file formats; the simulation; the experiments; the command line. A module may import
its own layer or a lower one, never a higher one, and no two modules (nor two packages)
import each other, directly or around a circle. The imports are read from the source with
``ast`` (function-level imports included), so this holds for lazy imports too.
"""

from __future__ import annotations

import ast
from pathlib import Path

import pytest

REPO = Path(__file__).resolve().parents[1]
FOLDERS = ("kb", "learning", "decomposition", "synthesis", "datasets")

# (layer, module-name prefixes), bottom first. A module's layer is its longest prefix's.
LAYERS: tuple[tuple[str, tuple[str, ...]], ...] = (
    ("core", ("kb", "kb._lazy", "kb.vocabulary", "kb.constants", "kb.files", "kb.urdf",
              "kb.validation", "kb.rotations", "kb.paths")),
    ("knowledge", ("kb.store", "kb.inference", "kb.rank_pool", "kb.tables", "kb.plotting",
                   "kb.schema", "kb.database", "kb.queries", "kb.trials")),
    ("decomposition", ("decomposition",)),
    ("learning and data", ("learning", "datasets")),
    ("hand", ("synthesis.hand", "synthesis.urdf")),
    ("planning and formats", ("synthesis", "synthesis.planning", "synthesis.formats",
                              "synthesis.poses",
                              "synthesis.feasibility", "synthesis.ranking",
                              "synthesis.plotting")),
    ("simulation", ("synthesis.sim", "synthesis.execution", "synthesis.replay",
                    "synthesis.plans")),
    ("experiments", ("synthesis.experiments", "synthesis.evaluation", "synthesis.object_folder")),
    ("command line", ("synthesis.cli", "synthesis.commands")),
)


def _modules() -> dict[str, Path]:
    out = {}
    for folder in FOLDERS:
        for path in (REPO / folder).rglob("*.py"):
            parts = path.relative_to(REPO).with_suffix("").parts
            name = ".".join(parts[:-1] if parts[-1] == "__init__" else parts)
            out[name] = path
    return out


def _imports(name: str, path: Path, modules: dict[str, Path]) -> set[str]:
    """The graspkb modules ``name`` imports (``graspkb.`` stripped)."""
    tree = ast.parse(path.read_text(), filename=str(path))
    package = name if path.name == "__init__.py" else name.rpartition(".")[0]
    found: set[str] = set()
    for node in ast.walk(tree):
        targets: list[str] = []
        if isinstance(node, ast.Import):
            targets = [a.name for a in node.names]
        elif isinstance(node, ast.ImportFrom):
            if node.level:
                base = package.split(".")[: len(package.split(".")) - node.level + 1]
                module = ".".join(base + ([node.module] if node.module else []))
            else:
                module = node.module or ""
            targets = [module] + [f"{module}.{a.name}" for a in node.names]
        for target in targets:
            target = target.removeprefix("graspkb.")
            # the longest known module the target names (`from a.b import c`: a.b or a.b.c)
            while target and target not in modules:
                target = target.rpartition(".")[0]
            if target and target != name:
                found.add(target)
    return found


def _graph() -> dict[str, set[str]]:
    modules = _modules()
    return {name: _imports(name, path, modules) for name, path in modules.items()}


def _layer(module: str) -> int:
    best, best_len = None, -1
    for index, (_, prefixes) in enumerate(LAYERS):
        for prefix in prefixes:
            if (module == prefix or module.startswith(prefix + ".")) and len(prefix) > best_len:
                best, best_len = index, len(prefix)
    if best is None:
        raise AssertionError(f"module {module} is in no layer: add it to LAYERS")
    return best


def _cycle(graph: dict[str, set[str]]) -> list[str] | None:
    """One circle of ``graph``, or None."""
    state: dict[str, int] = {}
    stack: list[str] = []

    def visit(node: str) -> list[str] | None:
        state[node] = 1
        stack.append(node)
        for nxt in sorted(graph.get(node, ())):
            if state.get(nxt) == 1:
                return stack[stack.index(nxt):] + [nxt]
            if nxt not in state:
                found = visit(nxt)
                if found:
                    return found
        stack.pop()
        state[node] = 2
        return None

    for node in sorted(graph):
        if node not in state:
            found = visit(node)
            if found:
                return found
    return None


def _package_graph(graph: dict[str, set[str]]) -> dict[str, set[str]]:
    """Top-level folders, with an edge where a module of one imports a module of another;
    a package's lazy ``__init__`` names are not counted (they are its own modules)."""
    out: dict[str, set[str]] = {folder: set() for folder in FOLDERS}
    for module, targets in graph.items():
        for target in targets:
            a, b = module.split(".")[0], target.split(".")[0]
            if a != b:
                out[a].add(b)
    return out


def test_every_module_is_in_a_layer():
    for module in _modules():
        _layer(module)


def test_imports_point_down():
    upward = []
    for module, targets in sorted(_graph().items()):
        for target in sorted(targets):
            if _layer(target) > _layer(module):
                upward.append(f"{module} ({LAYERS[_layer(module)][0]}) imports {target} "
                              f"({LAYERS[_layer(target)][0]})")
    assert not upward, "\n".join(upward)


def test_no_circle_among_modules():
    cycle = _cycle(_graph())
    assert cycle is None, " -> ".join(cycle or [])


def test_no_circle_among_packages():
    cycle = _cycle(_package_graph(_graph()))
    assert cycle is None, " -> ".join(cycle or [])


def test_the_checker_finds_a_circle():
    """The circle finder on a graph drawn by hand: a -> b -> c -> a, and d apart."""
    assert _cycle({"a": {"b"}, "b": {"c"}, "c": {"a"}, "d": set()}) == ["a", "b", "c", "a"]
    assert _cycle({"a": {"b"}, "b": {"c"}, "c": set()}) is None
    with pytest.raises(AssertionError, match="in no layer"):
        _layer("nowhere.module")
