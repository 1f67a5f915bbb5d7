"""The package's shape (issue 11 item 5): every module imports on its own, no import cycles, no module
reaching into another module's private names (nor a bench/ or demos/ script into a shadelab module's), no module
over 600 lines, bench never imports cli.

The import graph is read from the source (``ast``): an edge for every ``import shadelab.x`` /
``from .x import y`` / ``from . import x`` (a package's ``__init__`` re-exporting its modules is
an edge from the package to them; a module naming its package, ``from ..scene import Scene`` inside
``shadelab.scene``, is the edge back that makes a cycle).  Cycles are looked for among the imports
that run at import time (module level, outside ``if TYPE_CHECKING``); imports inside functions are
lazy by design (``cli`` imports ``bench`` only when ``shadelab bench`` runs).
"""

from __future__ import annotations

import ast
import subprocess
import sys
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parent.parent
PKG = ROOT / "shadelab"
MAX_LINES = 600
# TEMPORARY (issue 11): modules over MAX_LINES still to be split (the reshape's next step). Only ever shrinks.
OVER_LIMIT: set[str] = set()  # every module is within the limit


def _modules() -> dict[str, Path]:
    out = {}
    for f in sorted(PKG.rglob("*.py")):
        parts = list(f.relative_to(ROOT).with_suffix("").parts)
        if parts[-1] == "__init__":
            parts = parts[:-1]
        out[".".join(parts)] = f
    return out


MODULES = _modules()


def _is_package(name: str) -> bool:
    return MODULES[name].name == "__init__.py"


def _resolve(mod: str, node: ast.ImportFrom) -> str:
    if not node.level:
        return node.module or ""
    if mod not in MODULES:         # a script's relative import: its own package (demos), not shadelab
        return ""
    base = mod.split(".")
    if not _is_package(mod):
        base = base[:-1]
    base = base[: len(base) - (node.level - 1)]
    return ".".join(base + ([node.module] if node.module else []))


def _type_checking(node: ast.If) -> bool:
    t = node.test
    return (isinstance(t, ast.Name) and t.id == "TYPE_CHECKING") or (
        isinstance(t, ast.Attribute) and t.attr == "TYPE_CHECKING")


class _Imports(ast.NodeVisitor):
    """Every shadelab import of one module: (target module, imported names, at import time?, line)."""

    def __init__(self, mod: str) -> None:
        self.mod, self.depth, self.found = mod, 0, []
        self.aliases: dict[str, str] = {}   # local name -> shadelab module it is bound to

    def _scope(self, node: ast.AST) -> None:
        self.depth += 1
        self.generic_visit(node)
        self.depth -= 1

    visit_FunctionDef = visit_AsyncFunctionDef = visit_Lambda = _scope

    def visit_If(self, node: ast.If) -> None:
        if _type_checking(node):
            self.depth += 1
            for n in node.body:
                self.visit(n)
            self.depth -= 1
            for n in node.orelse:
                self.visit(n)
        else:
            self.generic_visit(node)

    def visit_Import(self, node: ast.Import) -> None:
        for a in node.names:
            if a.name == "shadelab" or a.name.startswith("shadelab."):
                self.found.append((a.name, [], self.depth == 0, node.lineno))
                if a.asname:
                    self.aliases[a.asname] = a.name

    def visit_ImportFrom(self, node: ast.ImportFrom) -> None:
        target = _resolve(self.mod, node)
        if not (target == "shadelab" or target.startswith("shadelab.")):
            return
        names = []
        for a in node.names:
            sub = f"{target}.{a.name}"
            if sub in MODULES:                       # from . import x: the module x
                self.found.append((sub, [], self.depth == 0, node.lineno))
                self.aliases[a.asname or a.name] = sub
            else:
                names.append(a.name)
        if names or not node.names:
            self.found.append((target, names, self.depth == 0, node.lineno))


def _scan_source(mod: str, text: str, filename: str = "<source>") -> _Imports:
    tree = ast.parse(text, filename)
    v = _Imports(mod)
    v.visit(tree)
    v.tree = tree
    return v


def _scan() -> dict[str, _Imports]:
    return {mod: _scan_source(mod, f.read_text(encoding="utf-8"), str(f)) for mod, f in MODULES.items()}


SCAN = _scan()
#: the scripts outside the package held to the private-name rule (tests may reach internals)
SCRIPT_DIRS = ("bench", "demos")


def _scan_scripts() -> dict[str, _Imports]:
    out = {}
    for d in SCRIPT_DIRS:
        for f in sorted((ROOT / d).rglob("*.py")):
            name = ".".join(f.relative_to(ROOT).with_suffix("").parts)
            out[name] = _scan_source(name, f.read_text(encoding="utf-8"), str(f))
    return out


def _private_imports(scan: dict[str, _Imports]) -> list[str]:
    """``from shadelab.x import _y`` and ``alias._y`` (alias bound to a shadelab module) of another module."""
    bad = []
    for mod, v in scan.items():
        for target, names, _eager, line in v.found:
            if target == mod:
                continue
            for n in names:
                if n.startswith("_") and not (n.startswith("__") and n.endswith("__")):
                    bad.append(f"{mod}:{line}: from {target} import {n}")
        for node in ast.walk(v.tree):
            if (isinstance(node, ast.Attribute) and isinstance(node.value, ast.Name)
                    and node.value.id in v.aliases and node.attr.startswith("_")
                    and not node.attr.startswith("__")):
                bad.append(f"{mod}:{node.lineno}: {node.value.id}.{node.attr} ({v.aliases[node.value.id]})")
    return bad


def _graph() -> dict[str, set[str]]:
    g: dict[str, set[str]] = {m: set() for m in MODULES}
    for mod, v in SCAN.items():
        for target, _names, eager, _line in v.found:
            if eager and target in MODULES and target != mod:
                g[mod].add(target)
    return g


def _cycles(g: dict[str, set[str]]) -> list[list[str]]:
    """Tarjan's strongly connected components with more than one module (or a self-loop)."""
    index: dict[str, int] = {}
    low: dict[str, int] = {}
    stack: list[str] = []
    on: set[str] = set()
    out: list[list[str]] = []

    def visit(v: str) -> None:
        index[v] = low[v] = len(index)
        stack.append(v)
        on.add(v)
        for w in sorted(g[v]):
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
                out.append(sorted(comp))

    sys.setrecursionlimit(10000)
    for v in sorted(g):
        if v not in index:
            visit(v)
    return out


def test_the_graph_is_read_from_the_source():
    # the scan sees what it should: a relative import, a lazy one and a package's implicit __init__ edge
    g = _graph()
    assert "shadelab.errors" in g["shadelab.gl.target"]
    assert "shadelab.gl.renderer" in g["shadelab"] and "shadelab.scene.model" in g["shadelab.scene"]
    lazy = [t for t, _n, eager, _l in SCAN["shadelab.cli"].found if not eager]
    assert "shadelab.bench.run" in lazy and "shadelab.bench.run" not in g["shadelab.cli"]
    assert _cycles({"a": {"b"}, "b": {"c"}, "c": {"a"}, "d": {"a"}}) == [["a", "b", "c"]]
    assert len(MODULES) > 40


def test_no_import_cycles():
    assert _cycles(_graph()) == []


def test_no_module_imports_a_private_name_of_another():
    assert _private_imports(SCAN) == []


def test_bench_and_demo_scripts_import_no_private_shadelab_name():
    # bench/ and demos/ use shadelab as a user would: only public names of its modules
    scripts = _scan_scripts()
    assert {"bench.bench_minimal", "bench.bench_stream", "demos.colorcube"} <= set(scripts)
    assert "shadelab.bench.raw" in {t for t, _n, _e, _l in scripts["bench.bench_minimal"].found}   # seen
    # the rule itself: each form is caught in a script (not only in a module of the package)
    probe = _scan_source("bench.probe", "from shadelab.bench.raw import _raw_fs\n"
                                        "import shadelab.gl.rawgl as rawgl\nrawgl._SIGS\n"
                                        "from .helpers import _local\n")
    assert _private_imports({"bench.probe": probe}) == [
        "bench.probe:1: from shadelab.bench.raw import _raw_fs", "bench.probe:3: rawgl._SIGS (shadelab.gl.rawgl)"]
    assert _private_imports(scripts) == []


def test_bench_never_imports_cli_and_only_the_entry_points_do():
    users = sorted(mod for mod, v in SCAN.items() for t, *_ in v.found if t == "shadelab.cli" and mod != t)
    assert users == ["shadelab.__main__"]


def test_no_module_over_600_lines():
    sizes = {mod: len(f.read_text(encoding="utf-8").splitlines()) for mod, f in MODULES.items()}
    over = {mod for mod, n in sizes.items() if n > MAX_LINES}
    assert over <= OVER_LIMIT, {m: sizes[m] for m in over - OVER_LIMIT}
    # the allowance only shrinks: a module split below the limit leaves the list
    assert not (OVER_LIMIT - over), f"now under {MAX_LINES} lines, remove from OVER_LIMIT: {OVER_LIMIT - over}"


@pytest.mark.parametrize("mod", sorted(set(MODULES) - {"shadelab.__main__"}))
def test_every_module_imports_first_in_a_fresh_interpreter(mod):
    r = subprocess.run([sys.executable, "-c", f"import {mod}"], cwd=ROOT, capture_output=True, text=True,
                       timeout=300)
    assert r.returncode == 0, r.stderr


def test_the_main_module_runs_the_cli():  # importing shadelab.__main__ runs the command line
    r = subprocess.run([sys.executable, "-m", "shadelab", "demos"], cwd=ROOT, capture_output=True, text=True,
                       timeout=300)
    assert r.returncode == 0 and "shading" in r.stdout, r.stderr
