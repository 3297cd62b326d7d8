"""The project's shape, read from its source with ``ast`` (nothing is imported): no import circle,
no module over 500 lines, no import that goes up a floor of ``experiments/``, and a lower house
(``sgxcs``, ``envs``) that never imports torch, ``neural`` or ``experiments``.

Every import counts, a lazy one inside a function included: it is an edge of the graph all the
same. Each check is also run on a small tree that breaks it, so that it cannot pass vacuously.
"""

from __future__ import annotations

import ast
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[1]
PACKAGES = ("sgxcs", "envs", "neural", "experiments")
MAX_LINES = 500

#: The floors of experiments/: an import may go to the same or a lower floor, never up.
FLOORS = {
    "run": 1,
    "study": 2,
    "analysis": 3,
    "paper": 4, "diagnose": 4, "bench": 4, "teach": 4,
    "api": 5,
    "commands": 6, "cli": 6, "__main__": 6,
}  # fmt: skip
#: What the lower house must never import (top-level names).
LOWER, FORBIDDEN_BELOW = ("sgxcs", "envs"), ("torch", "neural", "experiments")

Graph = dict[str, dict[str, int]]  # module -> {imported module or name: first line}


def modules(root: Path, packages=PACKAGES) -> dict[str, Path]:
    """Dotted module name -> file, for every ``.py`` file of ``packages`` under ``root``."""
    out = {}
    for pkg in packages:
        for f in sorted((root / pkg).rglob("*.py")):
            parts = list(f.relative_to(root).with_suffix("").parts)
            if parts[-1] == "__init__":
                parts = parts[:-1]
            out[".".join(parts)] = f
    return out


def imported_names(module: str, path: Path) -> dict[str, int]:
    """Every name ``module`` imports (``a.b`` and, for ``from a.b import c``, ``a.b.c``), with
    the line of its first import; relative imports resolved."""
    names: dict[str, int] = {}
    is_pkg = path.name == "__init__.py"
    for node in ast.walk(ast.parse(path.read_text(), str(path))):
        found = []
        if isinstance(node, ast.Import):
            found = [a.name for a in node.names]
        elif isinstance(node, ast.ImportFrom):
            prefix = node.module or ""
            if node.level:
                base = module.split(".") if is_pkg else module.split(".")[:-1]
                base = base[: len(base) - (node.level - 1)]
                prefix = ".".join(base + ([node.module] if node.module else []))
            found = [prefix] + [f"{prefix}.{a.name}" for a in node.names]
        for name in found:
            names.setdefault(name, node.lineno)
    return names


def import_graph(root: Path, packages=PACKAGES) -> tuple[Graph, dict[str, Path]]:
    """Module -> {project module it imports: line}, a package's own ``__init__`` left out for
    its submodules (importing ``a.b.c`` runs ``a.b`` first whoever asks)."""
    mods = modules(root, packages)

    def resolve(name: str) -> str | None:
        while name and name not in mods:
            name = name.rpartition(".")[0]
        return name or None

    graph: Graph = {}
    for m, path in mods.items():
        edges: dict[str, int] = {}
        for name, line in imported_names(m, path).items():
            r = resolve(name)
            if r and r != m and not m.startswith(r + "."):
                edges.setdefault(r, line)
        graph[m] = edges
    return graph, mods


def circles(graph: Graph) -> list[list[str]]:
    """The strongly connected components of more than one module (Tarjan, iteratively)."""
    index: dict[str, int] = {}
    low: dict[str, int] = {}
    stack: list[str] = []
    on: set[str] = set()
    out: list[list[str]] = []
    for start in graph:
        if start in index:
            continue
        work = [(start, iter(graph[start]))]
        index[start] = low[start] = len(index)
        stack.append(start)
        on.add(start)
        while work:
            v, it = work[-1]
            w = next(it, None)
            if w is not None:
                if w not in index:
                    index[w] = low[w] = len(index)
                    stack.append(w)
                    on.add(w)
                    work.append((w, iter(graph.get(w, {}))))
                elif w in on:
                    low[v] = min(low[v], index[w])
                continue
            work.pop()
            if work:
                low[work[-1][0]] = min(low[work[-1][0]], low[v])
            if low[v] == index[v]:
                comp = []
                while True:
                    w = stack.pop()
                    on.discard(w)
                    comp.append(w)
                    if w == v:
                        break
                if len(comp) > 1:
                    out.append(sorted(comp))
    return out


def long_modules(mods: dict[str, Path], limit: int = MAX_LINES) -> list[str]:
    return [f"{m} ({n} lines)" for m, f in mods.items()
            if (n := len(f.read_text().splitlines())) > limit]  # fmt: skip


def floor(module: str) -> int | None:
    """The floor of an ``experiments`` module (0: the package itself), None: it has none."""
    parts = module.split(".")
    if parts[0] != "experiments":
        return 0
    return 0 if len(parts) == 1 else FLOORS.get(parts[1])


def floor_faults(graph: Graph) -> list[str]:
    """Every import of ``experiments`` that goes up a floor, and every module without one."""
    out = []
    for m, edges in graph.items():
        if not m.startswith("experiments"):
            continue
        mine = floor(m)
        if mine is None:
            out.append(f"{m} has no floor (place it in FLOORS)")
            continue
        for target, line in edges.items():
            theirs = floor(target)
            if theirs is not None and theirs > mine:
                out.append(f"{m} (floor {mine}) imports {target} (floor {theirs}), line {line}")
    return sorted(out)


def lower_faults(mods: dict[str, Path]) -> list[str]:
    """Every import of torch, ``neural`` or ``experiments`` by ``sgxcs`` or ``envs``."""
    out = []
    for m, path in mods.items():
        if m.split(".")[0] not in LOWER:
            continue
        for name, line in imported_names(m, path).items():
            if name.split(".")[0] in FORBIDDEN_BELOW:
                out.append(f"{m} imports {name}, line {line}")
    return sorted(set(out))


# -- the project ---------------------------------------------------------------------------------


@pytest.fixture(scope="module")
def project():
    return import_graph(ROOT)


def test_the_graph_sees_every_package(project):
    graph, mods = project
    assert {m.split(".")[0] for m in mods} == set(PACKAGES)
    assert "experiments.run.build" in graph["experiments.run.execute"]


def test_no_import_circle(project):
    assert circles(project[0]) == []


def test_no_module_over_500_lines(project):
    assert long_modules(project[1]) == []


def test_no_import_goes_up_a_floor_of_experiments(project):
    assert floor_faults(project[0]) == []


def test_the_lower_house_imports_no_torch_neural_or_experiments(project):
    assert lower_faults(project[1]) == []


# -- each check fails on a tree that breaks it ---------------------------------------------------


def _tree(tmp_path: Path, files: dict[str, str]) -> Path:
    for name, text in files.items():
        f = tmp_path / name
        f.parent.mkdir(parents=True, exist_ok=True)
        f.write_text(text)
    for pkg in PACKAGES:
        (tmp_path / pkg).mkdir(exist_ok=True)
        (tmp_path / pkg / "__init__.py").touch()
    return tmp_path


def test_a_circle_is_found_lazy_or_relative(tmp_path):
    root = _tree(tmp_path, {
        "experiments/run/__init__.py": "",
        "experiments/run/a.py": "from experiments.run import b\n",
        "experiments/run/b.py": "def f():\n    from . import c\n",
        "experiments/run/c.py": "import experiments.run.a\n",
        "experiments/run/d.py": "from experiments.run.a import x\n",
    })  # fmt: skip
    graph, _ = import_graph(root)
    assert circles(graph) == [["experiments.run.a", "experiments.run.b", "experiments.run.c"]]


def test_a_long_module_is_found(tmp_path):
    root = _tree(tmp_path, {"sgxcs/big.py": "x = 1\n" * 501, "sgxcs/ok.py": "x = 1\n" * 500})
    assert long_modules(import_graph(root)[1]) == ["sgxcs.big (501 lines)"]


def test_an_upward_import_and_a_module_without_a_floor_are_found(tmp_path):
    root = _tree(tmp_path, {
        "experiments/run/__init__.py": "",
        "experiments/run/loop.py": "def f():\n    from experiments.analysis.tables import t\n",
        "experiments/analysis/__init__.py": "",
        "experiments/analysis/tables.py": "from experiments.run import loop\n",
        "experiments/attic.py": "",
    })  # fmt: skip
    assert floor_faults(import_graph(root)[0]) == [
        "experiments.attic has no floor (place it in FLOORS)",
        "experiments.run.loop (floor 1) imports experiments.analysis.tables (floor 3), line 2",
    ]


def test_the_lower_house_importing_torch_or_the_upper_house_is_found(tmp_path):
    root = _tree(tmp_path, {
        "sgxcs/model.py": "import numpy\ndef f():\n    import torch.nn\n",
        "envs/env.py": "from experiments.run.build import build\n",
        "neural/net.py": "import torch\n",  # the neural package may
    })  # fmt: skip
    assert lower_faults(import_graph(root)[1]) == [
        "envs.env imports experiments.run.build, line 1",
        "envs.env imports experiments.run.build.build, line 1",
        "sgxcs.model imports torch.nn, line 3",
    ]
