"""The walk of one main-job run through the package, and the package's size figures.

Runs mainjob.run (`bpm fourpoint`) on a tiny beam under a profiler hook and counts, per module of
tools/liggghts_bpm:
  entries  calls into a module-level function of the module from another module of the package;
  returns  the times the run comes back to the module after it had left it for another one: in the
           sequence of modules that mainjob's own functions call into (the run's steps, repeats in a row
           merged), each visit after the first.
Also, from the source alone: the longest function (lines) and the longest public parameter list
(positional + keyword-only, without self/cls, *args, **kwargs).

    /usr/bin/python3 bench/run_walk.py [--out DIR] [--static-only]
"""
from __future__ import annotations

import argparse
import ast
import sys
import tempfile
from collections import Counter
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
PACKAGE = ROOT / "tools" / "liggghts_bpm"
SCALE = (0.15, 0.4, 0.4)          # tests/test_mainjob.py's beam: ~380 particles


def source_figures():
    """(longest function, longest public parameter lists) over the package's source."""
    functions, params = [], []
    for path in sorted(PACKAGE.rglob("*.py")):
        rel = path.relative_to(PACKAGE.parent).with_suffix("").as_posix().replace("/", ".")
        tree = ast.parse(path.read_text())
        for node, owner in walk_functions(tree):
            name = f"{rel}.{owner + '.' if owner else ''}{node.name}"
            functions.append((node.end_lineno - node.lineno + 1, name))
            if node.name.startswith("_"):
                continue
            a = node.args
            count = len(a.posonlyargs) + len(a.args) + len(a.kwonlyargs)
            if owner and (a.posonlyargs + a.args)[:1] and (a.posonlyargs + a.args)[0].arg in ("self", "cls"):
                count -= 1
            params.append((count, name))
    return sorted(functions, reverse=True), sorted(params, reverse=True)


def walk_functions(tree):
    """(function node, owning class name or '') of the module-level functions and methods."""
    for node in tree.body:
        if isinstance(node, (ast.FunctionDef, ast.AsyncFunctionDef)):
            yield node, ""
        elif isinstance(node, ast.ClassDef):
            for sub in node.body:
                if isinstance(sub, (ast.FunctionDef, ast.AsyncFunctionDef)):
                    yield sub, node.name


def module_of(frame):
    name = frame.f_globals.get("__name__", "")
    return name if name.startswith("liggghts_bpm") else None


def traced_run(out):
    """Entries per module, and the sequence of modules mainjob's functions call."""
    sys.path.insert(0, str(ROOT / "tools"))
    from liggghts_bpm import mainjob
    entries, steps = Counter(), []

    def hook(frame, event, arg):
        if event != "call":
            return
        callee = module_of(frame)
        caller_frame = frame.f_back
        caller = module_of(caller_frame) if caller_frame else None
        if callee is None or caller is None or callee == caller:
            return
        if "." in frame.f_code.co_qualname:        # a method or a nested function: not a module's entry
            return
        entries[callee] += 1
        if caller == mainjob.__name__:
            steps.append((callee, frame.f_code.co_name))

    sys.setprofile(hook)
    try:
        mainjob.run(mainjob.FourPointOptions(out=str(out), scale=SCALE, np=1, dumps=5, quiet=True))
    finally:
        sys.setprofile(None)
    return entries, steps


def returns_of(steps):
    """The walk (module, its functions called there) and, per module, its visits after the first in the
    sequence of step modules (repeats in a row merged)."""
    walk = []
    for m, name in steps:
        if walk and walk[-1][0] == m:
            walk[-1][1].append(name)
        else:
            walk.append((m, [name]))
    walk = [(m, list(dict.fromkeys(names))) for m, names in walk]
    seen, back = set(), Counter()
    for m, _ in walk:
        if m in seen:
            back[m] += 1
        seen.add(m)
    return walk, back


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--out", default=None, help="run folder (default: a temporary one)")
    ap.add_argument("--static-only", action="store_true", help="only the source figures")
    a = ap.parse_args(argv)
    functions, params = source_figures()
    print("longest functions: " + ", ".join(f"{name} ({lines} lines)" for lines, name in functions[:4]))
    print(f"longest public parameter list: {params[0][1]} ({params[0][0]} parameters)")
    over = [p for p in params if p[0] > 8]
    print(f"public functions with more than 8 parameters: {len(over)}")
    for n, name in over:
        print(f"  {n:3d} {name}")
    if a.static_only:
        return 0
    with tempfile.TemporaryDirectory() as tmp:
        entries, steps = traced_run(a.out or tmp)
    walk, back = returns_of(steps)
    print("mainjob's steps: " + " -> ".join(f"{m.removeprefix('liggghts_bpm.')} ({', '.join(names)})"
                                            for m, names in walk))
    print(f"{'module':34s} {'entries':>8s} {'returns':>8s}")
    for m in sorted(entries):
        print(f"{m:34s} {entries[m]:8d} {back[m]:8d}")
    print(f"{'total':34s} {sum(entries.values()):8d} {sum(back.values()):8d}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
