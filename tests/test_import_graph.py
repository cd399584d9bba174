"""The liggghts_bpm package has no import cycle: every `import` and `from ... import` of a package module,
at module level or inside a function, is an edge (read with `ast`, nothing imported), and the graph's
strongly connected components are single modules."""
import ast
from pathlib import Path

from conftest import ROOT

TOOLS = ROOT / "tools"
PACKAGE = "liggghts_bpm"


def package_modules():
    """module name -> file, for every .py file of the package (a package is its __init__)."""
    mods = {}
    for p in (TOOLS / PACKAGE).rglob("*.py"):
        name = ".".join(p.relative_to(TOOLS).with_suffix("").parts)
        if name.endswith(".__init__"):
            name = name[:-len(".__init__")]
        mods[name] = p
    return mods


def imported(mods, current, node):
    """The package modules an import statement of module `current` names."""
    pkg = current if mods[current].name == "__init__.py" else current.rsplit(".", 1)[0]
    out = []
    if isinstance(node, ast.ImportFrom):
        if node.level:
            parts = pkg.split(".")
            parts = parts[:len(parts) - node.level + 1]
            base = ".".join(parts + ([node.module] if node.module else []))
        else:
            base = node.module or ""
        for alias in node.names:
            if f"{base}.{alias.name}" in mods:
                out.append(f"{base}.{alias.name}")
            elif base in mods:
                out.append(base)
    else:
        out = [alias.name for alias in node.names if alias.name in mods]
    return [m for m in out if m != current]


def import_graph():
    mods = package_modules()
    graph = {m: set() for m in mods}
    for m, p in mods.items():
        for node in ast.walk(ast.parse(p.read_text())):
            if isinstance(node, (ast.Import, ast.ImportFrom)):
                graph[m].update(imported(mods, m, node))
    return graph


def cycles(graph):
    """Strongly connected components of more than one module (Tarjan, iterative)."""
    index, low, on_stack, stack, found = {}, {}, set(), [], []
    counter = 0
    for root in graph:
        if root in index:
            continue
        work = [(root, iter(sorted(graph[root])))]
        index[root] = low[root] = counter
        counter += 1
        stack.append(root)
        on_stack.add(root)
        while work:
            v, children = work[-1]
            w = next(children, None)
            if w is not None:
                if w not in index:
                    index[w] = low[w] = counter
                    counter += 1
                    stack.append(w)
                    on_stack.add(w)
                    work.append((w, iter(sorted(graph[w]))))
                elif w in on_stack:
                    low[v] = min(low[v], index[w])
                continue
            work.pop()
            if work:
                low[work[-1][0]] = min(low[work[-1][0]], low[v])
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
    return found


def test_the_graph_sees_the_package():
    graph = import_graph()
    assert len(graph) > 20
    assert "liggghts_bpm.params" in graph["liggghts_bpm.static"]
    assert "liggghts_bpm.static" in graph["liggghts_bpm.gap.backend"]     # from .. import static as _static
    assert "liggghts_bpm.generator" in graph["liggghts_bpm.cli"]          # an import inside a function


def test_a_cycle_is_found():
    assert cycles({"a": {"b"}, "b": {"c"}, "c": {"a"}, "d": {"a"}}) == [["a", "b", "c"]]
    assert cycles({"a": {"b"}, "b": set()}) == []


def test_no_import_cycle():
    found = cycles(import_graph())
    assert not found, "import cycles in tools/liggghts_bpm: " + "; ".join(" -> ".join(c) for c in found)
