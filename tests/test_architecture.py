"""The package's import graph: no cycles, and dependencies that run one way (docs/architecture.md).

Every import statement of every module under ``src/airwayfsi`` (module level, inside functions
and under ``TYPE_CHECKING`` alike) is an edge of the graph. Each module belongs to a room (the
first component below ``airwayfsi``) and each room to a layer; a module may import its own room
and rooms of strictly lower layers, never a room of its own layer or above. Rooms of one layer
(geometry, solid and fluid; studies and reproduce) are therefore independent of each other.
"""

from __future__ import annotations

import ast
import importlib
from pathlib import Path

import airwayfsi as af
from airwayfsi.coupling import FEWall, Wall, WinklerWall
from airwayfsi.fluid import RNSP, Bernoulli, FluidModel, NavierStokes

PACKAGE = Path(af.__file__).resolve().parent

#: room → layer (low imports nothing above it). The package root (its ``__init__``) is above all.
LAYERS: dict[str, int] = {
    "_version": 0, "_types": 0, "errors": 0, "constants": 0,
    "config": 1, "cache": 1,
    "geometry": 2, "solid": 2, "fluid": 2,
    "coupling": 3, "kernels": 3,
    "plotting": 4,
    "io": 5,
    "cases": 6,
    "studies": 7, "reproduce": 7,
    "cli": 8,
    "": 9, "__main__": 9,
}


def module_name(path: Path, root: Path = PACKAGE) -> str:
    """``airwayfsi.a.b`` of ``root/a/b.py`` (a package's ``__init__.py`` names the package)."""
    parts = list(path.relative_to(root).with_suffix("").parts)
    if parts[-1] == "__init__":
        parts = parts[:-1]
    return ".".join([root.name, *parts])


def import_graph(root: Path = PACKAGE) -> dict[str, set[str]]:
    """Module → the package modules it imports (``from x import y`` counts ``x.y`` when that is
    a module, else ``x``)."""
    files = {module_name(p, root): p for p in sorted(root.rglob("*.py"))}
    graph: dict[str, set[str]] = {}
    for name, path in files.items():
        is_package = path.name == "__init__.py"
        here = name.split(".") if is_package else name.split(".")[:-1]
        edges: set[str] = set()
        for node in ast.walk(ast.parse(path.read_text(encoding="utf-8"))):
            targets: list[str] = []
            if isinstance(node, ast.Import):
                targets = [a.name for a in node.names]
            elif isinstance(node, ast.ImportFrom):
                if node.level:
                    base = here[: len(here) - node.level + 1]
                    module = ".".join(base + ([node.module] if node.module else []))
                else:
                    module = node.module or ""
                targets = [f"{module}.{a.name}" if f"{module}.{a.name}" in files else module
                           for a in node.names]
            edges |= {t for t in targets if t in files and t != name}
        graph[name] = edges
    return graph


def room(module: str) -> str:
    """The room of a module: ``airwayfsi.fluid.rnsp.march`` → ``fluid``; the root → ``""``."""
    parts = module.split(".")
    return parts[1] if len(parts) > 1 else ""


def cycles(graph: dict[str, set[str]]) -> list[list[str]]:
    """Strongly connected components with more than one module (Tarjan)."""
    index: dict[str, int] = {}
    low: dict[str, int] = {}
    stack: list[str] = []
    on_stack: set[str] = set()
    found: list[list[str]] = []

    def visit(v: str) -> None:
        index[v] = low[v] = len(index)
        stack.append(v)
        on_stack.add(v)
        for w in sorted(graph.get(v, ())):
            if w not in index:
                visit(w)
                low[v] = min(low[v], low[w])
            elif w in on_stack:
                low[v] = min(low[v], index[w])
        if low[v] == index[v]:
            comp = []
            while True:
                w = stack.pop()
                on_stack.discard(w)
                comp.append(w)
                if w == v:
                    break
            if len(comp) > 1:
                found.append(sorted(comp))

    for v in sorted(graph):
        if v not in index:
            visit(v)
    return found


def layer_violations(graph: dict[str, set[str]], layers: dict[str, int]) -> list[str]:
    """Every import of a room of the same or a higher layer, as ``a -> b``."""
    bad = []
    for a, targets in sorted(graph.items()):
        for b in sorted(targets):
            ra, rb = room(a), room(b)
            if ra != rb and layers[rb] >= layers[ra]:
                bad.append(f"{a} (layer {layers[ra]}) -> {b} (layer {layers[rb]})")
    return bad


# --------------------------------------------------------------------------- the package


def test_every_room_has_a_layer() -> None:
    rooms = {room(m) for m in import_graph()}
    assert rooms - set(LAYERS) == set(), "add the new room to LAYERS and docs/architecture.md"
    assert set(LAYERS) - rooms == set(), "a room in LAYERS no longer exists"


def test_the_import_graph_has_no_cycles() -> None:
    assert cycles(import_graph()) == []


def test_dependencies_run_one_way() -> None:
    assert layer_violations(import_graph(), LAYERS) == []


def test_physics_imports_no_higher_layer() -> None:
    """geometry, solid and fluid import nothing of coupling, cases, studies, io, plotting, cli
    (nor config: physics takes arrays and dataclasses, never a configuration)."""
    forbidden = {"config", "cache", "coupling", "cases", "studies", "reproduce", "io",
                 "plotting", "cli", ""}
    graph = import_graph()
    for module, targets in graph.items():
        if room(module) in {"geometry", "solid", "fluid"}:
            assert {room(t) for t in targets} & forbidden == set(), module


def test_public_api_is_importable() -> None:
    for name in af.__all__:
        assert getattr(af, name) is not None, name
    for package in ("cases", "coupling", "fluid", "geometry", "io", "plotting", "solid",
                    "studies", "reproduce"):
        mod = importlib.import_module(f"airwayfsi.{package}")
        for name in getattr(mod, "__all__", []):
            assert hasattr(mod, name), f"airwayfsi.{package}.{name}"


def test_fluid_models_declare_their_capabilities() -> None:
    for model in (Bernoulli(), RNSP(), NavierStokes()):
        assert isinstance(model, FluidModel), type(model).__name__
        assert model.jacobian_kind in ("exact", "approximate", "finite-difference")
    assert Bernoulli().jacobian_kind == "exact"
    assert RNSP().jacobian_kind == "exact"


def test_walls_declare_their_capabilities() -> None:
    import numpy as np

    w: Wall = WinklerWall(np.linspace(0, 1, 5), np.ones(5), 1e3, 1.0, 2.0)
    assert w.applies_shear is False
    assert w.compliance is not None and w.compliance.shape == (5, 5)
    assert issubclass(FEWall, af.coupling.LinearFEWall)


# --------------------------------------------------------------------------- the checker bites


def test_checker_finds_a_cycle_and_an_upward_import() -> None:
    graph = {"airwayfsi.fluid.a": {"airwayfsi.fluid.b"}, "airwayfsi.fluid.b": {"airwayfsi.fluid.a"},
             "airwayfsi.solid.s": {"airwayfsi.coupling.w"}, "airwayfsi.coupling.w": set(),
             "airwayfsi.geometry.g": {"airwayfsi.solid.s"}}
    assert cycles(graph) == [["airwayfsi.fluid.a", "airwayfsi.fluid.b"]]
    bad = layer_violations(graph, LAYERS)
    assert any("solid.s" in b and "coupling.w" in b for b in bad)  # upward
    assert any("geometry.g" in b and "solid.s" in b for b in bad)  # same layer


def test_checker_reads_relative_imports(tmp_path: Path) -> None:
    pkg = tmp_path / "airwayfsi"
    (pkg / "fluid").mkdir(parents=True)
    (pkg / "__init__.py").write_text("")
    (pkg / "config.py").write_text("")
    (pkg / "fluid" / "__init__.py").write_text("from .model import M\n")
    (pkg / "fluid" / "model.py").write_text("def f():\n    from ..config import X\n")
    graph = import_graph(pkg)
    assert graph["airwayfsi.fluid"] == {"airwayfsi.fluid.model"}
    assert graph["airwayfsi.fluid.model"] == {"airwayfsi.config"}  # inside a function too
    assert graph["airwayfsi.config"] == set()
