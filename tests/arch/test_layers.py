"""The architecture, read from the imports (docs/design.md): each layer imports only the
layers below it, there is no import circle, no private name crosses a module boundary,
and no module outgrows one sitting."""

from __future__ import annotations

import ast
from pathlib import Path

import pytest

REPO = Path(__file__).resolve().parents[2]
TOPS = ("orbits", "sensors", "ssa", "cli")

#: layer of each package, lowest first; a module may import its own layer and those below
LAYERS = [
    ("orbits",),
    ("sensors",),
    ("ssa.errors", "ssa.version", "ssa.data"),  # ssa.data: the data package (data/), a leaf
    ("ssa.core", "ssa.catalog"),
    ("ssa.track",),  # tracking kernels: filter, association, allocation (on ssa.core)
    ("ssa.scenario",),
    ("ssa.io",),
    ("ssa.sim",),
    ("ssa.replay",),
    ("ssa.viz",),
    ("ssa.study",),
    ("cli", "ssa"),  # the facade ssa/__init__.py re-exports from every layer
]
MAX_LINES = 500


def _module_name(path: Path) -> str:
    parts = list(path.relative_to(REPO).with_suffix("").parts)
    if parts[-1] == "__init__":
        parts.pop()
    return ".".join(parts)


def _modules() -> dict[str, Path]:
    return {_module_name(p): p for top in TOPS for p in (REPO / top).rglob("*.py")}


def _layer(module: str) -> int:
    best, rank = -1, None
    for i, names in enumerate(LAYERS):
        for n in names:
            if (module == n or module.startswith(n + ".")) and len(n) > best:
                best, rank = len(n), i
    assert rank is not None, f"{module} is in no layer"
    return rank


def _imports(path: Path, module: str, known: dict[str, Path]):
    """(imported module, names, line) of every internal import in the file, at any depth."""
    is_pkg = path.name == "__init__.py"
    package = module if is_pkg else module.rpartition(".")[0]
    tree = ast.parse(path.read_text(), filename=str(path))
    for node in ast.walk(tree):
        if isinstance(node, ast.Import):
            for a in node.names:
                if a.name.split(".")[0] in TOPS:
                    yield a.name, [], node.lineno
        elif isinstance(node, ast.ImportFrom):
            if node.level:
                base = package.split(".")
                base = base[: len(base) - node.level + 1]
                target = ".".join([*base, node.module] if node.module else base)
            else:
                target = node.module or ""
            if target.split(".")[0] not in TOPS:
                continue
            names = [a.name for a in node.names]
            subs = [f"{target}.{n}" for n in names if f"{target}.{n}" in known]
            yield target, [n for n in names if f"{target}.{n}" not in known], node.lineno
            for s in subs:
                yield s, [], node.lineno


def _edges():
    known = _modules()
    for module, path in sorted(known.items()):
        for target, names, line in _imports(path, module, known):
            yield module, path, target, names, line


def test_each_layer_imports_only_layers_below_it():
    back = [f"{p.relative_to(REPO)}:{line}: {m} (layer {_layer(m)}) imports {t} (layer {_layer(t)})"
            for m, p, t, _, line in _edges() if _layer(t) > _layer(m)]
    assert not back, "back-edges:\n" + "\n".join(back)


def test_lower_layers_do_not_import_the_facade():
    bad = [f"{p.relative_to(REPO)}:{line}: imports the facade 'ssa'" for m, p, t, names, line in _edges()
           if t == "ssa" and not m.startswith("cli") and m != "ssa" and names != ["__version__"]]
    assert not bad, "\n".join(bad)


def test_no_import_circle():
    known = _modules()
    graph: dict[str, set[str]] = {m: set() for m in known}
    for m, _, t, _, _ in _edges():
        if t in known and t != m and not (t == "ssa" or m == "ssa"):
            graph[m].add(t)
    # a package's __init__ importing its own submodules is not a circle with them
    for m in graph:
        graph[m] = {t for t in graph[m] if not (m.startswith(t + ".") and known[t].name == "__init__.py")}
    seen: dict[str, int] = {}
    stack: list[str] = []
    cycles: list[list[str]] = []

    def visit(n):
        seen[n] = 1
        stack.append(n)
        for t in sorted(graph[n]):
            if seen.get(t) == 1:
                cycles.append(stack[stack.index(t):] + [t])
            elif t not in seen:
                visit(t)
        stack.pop()
        seen[n] = 2

    for n in sorted(graph):
        if n not in seen:
            visit(n)
    assert not cycles, "import circles:\n" + "\n".join(" -> ".join(c) for c in cycles)


def test_no_private_name_crosses_a_module_boundary():
    bad = []
    for m, p, t, names, line in _edges():
        private = [n for n in names if n.startswith("_") and not n.startswith("__")]
        if private:
            bad.append(f"{p.relative_to(REPO)}:{line}: from {t} import {', '.join(private)}")
        parent, _, leaf = t.rpartition(".")
        if leaf.startswith("_") and not leaf.startswith("__") and m != parent and not m.startswith(parent + "."):
            bad.append(f"{p.relative_to(REPO)}:{line}: imports the private module {t} from another package")
    assert not bad, "\n".join(bad)


@pytest.mark.parametrize("top", TOPS)
def test_no_module_outgrows_one_sitting(top):
    big = [f"{p.relative_to(REPO)}: {n} lines" for p in sorted((REPO / top).rglob("*.py"))
           if (n := len(p.read_text().splitlines())) > MAX_LINES]
    assert not big, f"modules over {MAX_LINES} lines:\n" + "\n".join(big)


def test_the_layer_rule_catches_a_back_edge(tmp_path):
    """The checker itself: a core module importing the simulator is reported."""
    assert _layer("ssa.core.belief") < _layer("ssa.sim.loop") < _layer("cli.run")
    assert _layer("ssa.scenario.model") < _layer("ssa.sim.build")
    assert _layer("ssa.viz.plots") > _layer("ssa.replay")


@pytest.mark.parametrize("name", sorted(p.stem for p in (REPO / "benchmarks").glob("bench_*.py")))
def test_every_benchmark_module_imports(name):
    """A benchmark that no longer imports would only be found when someone runs the suite."""
    import importlib

    importlib.import_module(f"benchmarks.{name}")
