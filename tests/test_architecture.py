"""Tests of the package's import graph: no circles, the reference kept off the product's path."""

# The package's import graph, read from the source (``ast``, every import, at module level or
# inside a function): no circles, and the independent reference ODE imported by nothing on the
# product's path that must stay independent of it (docs/architecture.md).

import ast
from pathlib import Path

import pvard_cosim

ROOT = Path(pvard_cosim.__file__).parent
# What must never import the reference: the checks of values and the model they are built from,
# what a run's rows mean, and every analysis (a fault in the reference would bias them and their
# validation alike).
INDEPENDENT = ("pvard_cosim.parameters", "pvard_cosim.catalog", "pvard_cosim.lumped", "pvard_cosim.analysis",
               "pvard_cosim.modes", "pvard_cosim.travel", "pvard_cosim.master", "pvard_cosim.physics",
               "pvard_cosim.execution", "pvard_cosim.sweep", "pvard_cosim.orbits", "pvard_cosim.advisor",
               "pvard_cosim.study")
# Who may: the loader of an engine named by the user (engines.py), the validation, the command
# line's --reference.
ALLOWED = {"pvard_cosim.engines", "pvard_cosim.validation", "pvard_cosim.cli.verbs"}


def module_of(path):
    parts = path.relative_to(ROOT.parent).with_suffix("").parts
    return ".".join(parts[:-1] if parts[-1] == "__init__" else parts)


def modules():
    return {module_of(p): p for p in ROOT.rglob("*.py")}


def imported(module, path, known):
    """The modules of the package that importing ``module`` runs: each named module and the
    packages above it that are not above ``module`` (Python runs a package's __init__ first)."""
    package = module if path.name == "__init__.py" else module.rpartition(".")[0]
    found = set()
    for node in ast.walk(ast.parse(path.read_text())):
        if isinstance(node, ast.Import):
            names = [alias.name for alias in node.names]
        elif isinstance(node, ast.ImportFrom):
            base = node.module or ""
            if node.level:
                anchor = package.split(".")[: len(package.split(".")) - node.level + 1]
                base = ".".join(anchor + ([base] if base else []))
            names = [f"{base}.{alias.name}" if f"{base}.{alias.name}" in known else base for alias in node.names]
        else:
            continue
        for name in names:
            parts = name.split(".")
            for k in range(1, len(parts) + 1):
                target = ".".join(parts[:k])
                if target in known and target != module and not module.startswith(target + "."):
                    found.add(target)
    return found


def graph():
    known = modules()
    return {m: imported(m, p, known) for m, p in known.items()}


def circles(edges):
    """Tarjan's strongly connected components of more than one module."""
    index, low, stack, on, found, counter = {}, {}, [], set(), [], [0]

    def visit(v):
        index[v] = low[v] = counter[0]
        counter[0] += 1
        stack.append(v)
        on.add(v)
        for w in edges.get(v, ()):
            if w not in index:
                visit(w)
                low[v] = min(low[v], low[w])
            elif w in on:
                low[v] = min(low[v], index[w])
        if low[v] == index[v]:
            component = []
            while True:
                w = stack.pop()
                on.discard(w)
                component.append(w)
                if w == v:
                    break
            if len(component) > 1:
                found.append(sorted(component))

    for v in sorted(edges):
        if v not in index:
            visit(v)
    return found


def test_the_circle_finder_finds_a_circle():
    assert circles({"a": {"b"}, "b": {"c"}, "c": {"a"}, "d": {"a"}}) == [["a", "b", "c"]]
    assert circles({"a": {"b"}, "b": set()}) == []


def test_the_package_has_no_import_circles():
    assert circles(graph()) == []


def test_the_product_path_never_imports_the_reference():
    edges = graph()
    offenders = {m: sorted(t for t in targets if t.startswith("pvard_cosim.reference"))
                 for m, targets in edges.items() if m.startswith(INDEPENDENT)}
    assert {m: t for m, t in offenders.items() if t} == {}
    importers = {m for m, targets in edges.items() if not m.startswith("pvard_cosim.reference")
                 and any(t.startswith("pvard_cosim.reference") for t in targets)}
    assert importers <= ALLOWED, sorted(importers - ALLOWED)
    assert "pvard_cosim.lumped" in edges and "pvard_cosim.reference" in edges  # the graph reads both
