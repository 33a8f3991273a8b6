"""The package's imports form no circle, and its layers only point down.

Read from each module's ``ast`` (every ``import`` and ``from ... import``, also those inside
functions), so what is checked is what the code says, not what happens to be imported at test time.
Layers, low to high: errors < config < model < control < sim < robot < learn < scenarios <
robustness < stages < pipeline < cli. ``io``, ``plots``, ``report`` and ``parallel`` are services that
read results: any layer from ``learn`` up may use them, and they use nothing above ``scenarios``.
"""

from __future__ import annotations

import ast
from pathlib import Path

import pytest

PACKAGE = Path(__file__).resolve().parents[1] / "deadbeat_cli"

LAYERS = ("errors", "config", "model", "control", "sim", "robot", "learn", "scenarios", "robustness",
          "stages", "pipeline", "cli")
RANK = {"__init__": 0, **{name: i for i, name in enumerate(LAYERS)}}
SERVICES = ("io", "plots", "report", "parallel")
#: services read results up to this layer, and are used from this layer up ("learn")
SERVICE_CEILING, SERVICE_FLOOR = RANK["scenarios"], RANK["learn"]


def module_graph(package: Path) -> dict[str, set[str]]:
    """``{module: {modules of the same package it imports}}``, dotted names below the package."""
    root = package.name
    modules: dict[str, Path] = {}
    for path in sorted(package.rglob("*.py")):
        parts = (root, *path.relative_to(package).with_suffix("").parts)
        modules[".".join(parts[:-1] if parts[-1] == "__init__" else parts)] = path
    graph: dict[str, set[str]] = {m: set() for m in modules}
    for name, path in modules.items():
        here = name if path.name == "__init__.py" else name.rpartition(".")[0]
        for node in ast.walk(ast.parse(path.read_text(), str(path))):
            if isinstance(node, ast.Import):
                targets = [a.name for a in node.names]
            elif isinstance(node, ast.ImportFrom):
                if node.level:
                    base = here.split(".")[: len(here.split(".")) - node.level + 1]
                    mod = ".".join(base + ([node.module] if node.module else []))
                else:
                    mod = node.module or ""
                targets = [mod, *(f"{mod}.{a.name}" for a in node.names)]
            else:
                continue
            graph[name].update(t for t in targets if t in modules and t != name)
    return graph


def cycles(graph: dict[str, set[str]]) -> list[list[str]]:
    """The strongly connected components with more than one module (Tarjan), each sorted."""
    index: dict[str, int] = {}
    low: dict[str, int] = {}
    stack: list[str] = []
    on_stack: set[str] = set()
    found: list[list[str]] = []

    def visit(v: str) -> None:
        index[v] = low[v] = len(index)
        stack.append(v)
        on_stack.add(v)
        for w in sorted(graph[v]):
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


def upward_imports(graph: dict[str, set[str]]) -> list[str]:
    """Every import that breaks the layer rule of the module docstring, as ``a -> b (why)``."""
    def layer(module: str) -> str:
        parts = module.split(".")
        return parts[1] if len(parts) > 1 else "__init__"

    bad = []
    for a, targets in sorted(graph.items()):
        la = layer(a)
        for b in sorted(targets):
            lb = layer(b)
            if la == lb:
                continue
            if la in SERVICES and lb in SERVICES:
                continue
            if la in SERVICES:
                if RANK[lb] > SERVICE_CEILING:
                    bad.append(f"{a} -> {b} (a service reads results, never the layers above scenarios)")
            elif lb in SERVICES:
                if RANK[la] < SERVICE_FLOOR:
                    bad.append(f"{a} -> {b} (a layer below learn uses no files or plots)")
            elif RANK[lb] > RANK[la]:
                bad.append(f"{a} -> {b} ({la} is below {lb})")
    return bad


def test_every_subpackage_has_a_layer():
    tops = {p.stem if p.is_file() else p.name for p in PACKAGE.iterdir()
            if (p.suffix == ".py" or (p.is_dir() and (p / "__init__.py").exists()))}
    assert tops <= set(RANK) | set(SERVICES), sorted(tops - set(RANK) - set(SERVICES))


def test_the_package_has_no_import_cycle():
    assert cycles(module_graph(PACKAGE)) == []


def test_layers_only_point_down():
    assert upward_imports(module_graph(PACKAGE)) == []


def _tiny(tmp_path: Path, files: dict[str, str]) -> Path:
    pkg = tmp_path / "deadbeat_cli"
    for rel, text in files.items():
        path = pkg / rel
        path.parent.mkdir(parents=True, exist_ok=True)
        path.write_text(text)
    return pkg


def test_a_cycle_is_found(tmp_path):
    pkg = _tiny(tmp_path, {
        "__init__.py": "",
        "sim/__init__.py": "",
        "sim/a.py": "from .b import f\n",
        "sim/b.py": "def f():\n    from . import c\n",  # inside a function counts too
        "sim/c.py": "from deadbeat_cli.sim.a import f\n",
        "model/__init__.py": "",
        "model/d.py": "import deadbeat_cli.sim.a\n",  # points at the circle, is not in it
    })
    assert cycles(module_graph(pkg)) == [["deadbeat_cli.sim.a", "deadbeat_cli.sim.b", "deadbeat_cli.sim.c"]]


def test_an_upward_import_is_found(tmp_path):
    pkg = _tiny(tmp_path, {
        "__init__.py": "",
        "config.py": "from .model import params\n",
        "model/__init__.py": "",
        "model/params.py": "from ..config import X\n",
        "plots/__init__.py": "",
        "plots/fig.py": "from ..stages import build\n",
        "stages.py": "",
    })
    graph = module_graph(pkg)
    assert cycles(graph) == [["deadbeat_cli.config", "deadbeat_cli.model.params"]]
    bad = upward_imports(graph)
    assert any(b.startswith("deadbeat_cli.config -> deadbeat_cli.model.params") for b in bad), bad
    assert any(b.startswith("deadbeat_cli.plots.fig -> deadbeat_cli.stages") for b in bad), bad
    assert not any(b.startswith("deadbeat_cli.model.params ->") for b in bad), bad


@pytest.mark.parametrize("source", ["import deadbeat_cli.sim.b\n", "from deadbeat_cli.sim import b\n",
                                    "from . import b\n", "from .b import g\n"])
def test_each_import_form_is_an_edge(tmp_path, source):
    pkg = _tiny(tmp_path, {"__init__.py": "", "sim/__init__.py": "", "sim/a.py": source, "sim/b.py": ""})
    assert "deadbeat_cli.sim.b" in module_graph(pkg)["deadbeat_cli.sim.a"]
