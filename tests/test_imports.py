"""The package's import graph: no cycles, so no function-level imports to dodge them.

``network`` is imported by ``io`` and ``fuzzy`` (they build networks); the concrete
classes take ``save`` / ``rules`` / ``to_fis`` from ``rlwpr._mixins`` and are found by
name in ``network.NETWORK_CLASSES``. The tests read the source (AST) and import every
core module on its own, without the package ``__init__`` deciding the order.
"""

from __future__ import annotations

import ast
import subprocess
import sys
from pathlib import Path

import rlwpr
from rlwpr import LWPR, RFWR, RLWPR
from rlwpr.network import NETWORK_CLASSES

SRC = Path(rlwpr.__file__).resolve().parent

#: The learner, its files and its fuzzy view: no function-level import of another rlwpr
#: module here (optional dependencies — matplotlib, scipy, scikit-learn — may be lazy).
CORE = ["network", "_params", "_version", "_layout", "_files", "_mixins", "linear_part",
        "lwpr", "recurrent", "io", "lwpr_c", "ssgpr", "fuzzy", "fuzzy.rules", "fuzzy.tsk",
        "fuzzy.seed", "fuzzy.fis", "fuzzy.linguistic", "fuzzy.plot"]


def _path(mod: str) -> Path:
    p = SRC.joinpath(*mod.split("."))
    return p / "__init__.py" if p.is_dir() else p.with_suffix(".py")


def _resolve(mod: str, node: ast.ImportFrom | ast.Import) -> list[str]:
    """rlwpr module names (dotted, relative to the package) an import statement loads."""
    if isinstance(node, ast.Import):
        return [a.name[len("rlwpr."):] for a in node.names if a.name.startswith("rlwpr.")]
    pkg = mod.split(".") if _path(mod).name == "__init__.py" else mod.split(".")[:-1]
    if node.level == 0:
        if not (node.module or "").startswith("rlwpr"):
            return []
        base = (node.module or "").split(".")[1:]
    else:
        base = pkg[:len(pkg) - (node.level - 1)] + (node.module.split(".") if node.module else [])
    out = []
    for a in node.names:  # "from . import io" loads the module io; "from .x import y" loads x
        sub = ".".join([*base, a.name])
        out.append(sub if sub and _path(sub).exists() else ".".join(base))
    return [o for o in out if o]


def _imports(mod: str) -> tuple[set[str], list[tuple[int, str]]]:
    """(modules imported when ``mod`` runs, [(line, module) imported inside functions])."""
    tree = ast.parse(_path(mod).read_text(encoding="utf-8"))
    top: set[str] = set()
    lazy: list[tuple[int, str]] = []

    def visit(node: ast.AST, in_func: bool) -> None:
        for child in ast.iter_child_nodes(node):
            if isinstance(child, ast.If) and "TYPE_CHECKING" in ast.unparse(child.test):
                continue  # annotations only: never run
            if isinstance(child, ast.Import | ast.ImportFrom):
                for m in _resolve(mod, child):
                    (lazy.append((child.lineno, m)) if in_func else top.add(m))
            visit(child, in_func or isinstance(child, ast.FunctionDef | ast.AsyncFunctionDef))

    visit(tree, False)
    return top, lazy


def test_core_modules_import_nothing_of_rlwpr_inside_functions():
    found = {mod: lazy for mod in CORE if (lazy := _imports(mod)[1])}
    assert found == {}, f"function-level imports of rlwpr modules (an import cycle?): {found}"


def test_the_import_graph_has_no_cycle():
    """Depth-first search over the modules' top-level imports, the whole package."""
    mods = sorted(".".join(p.relative_to(SRC).with_suffix("").parts).removesuffix(".__init__")
                  for p in SRC.rglob("*.py") if p.name != "__main__.py")
    mods = [m for m in mods if m != "__init__"]
    graph = {m: {d for d in _imports(m)[0] if d in mods and d != m} for m in mods}
    # a submodule import runs its package's __init__ first (unless it is the importer's own)
    for m in mods:
        own = {".".join(m.split(".")[:i]) for i in range(1, m.count(".") + 2)}
        for d in list(graph[m]):
            parts = d.split(".")
            graph[m] |= {".".join(parts[:i]) for i in range(1, len(parts))
                         if ".".join(parts[:i]) in mods} - own
    assert graph["network"] >= {"_kernels", "_layout", "_params"}
    assert "io" in graph["_mixins"] and "network" in graph["io"]  # the graph is read
    state: dict[str, int] = {}
    stack: list[str] = []

    def dfs(m: str) -> None:
        state[m] = 1
        stack.append(m)
        for d in sorted(graph[m]):
            if state.get(d) == 1:
                raise AssertionError(f"import cycle: {' -> '.join(stack[stack.index(d):])} -> {d}")
            if d not in state:
                dfs(d)
        stack.pop()
        state[m] = 2

    for m in mods:
        if m not in state:
            dfs(m)


_ALONE = """
import importlib, sys, types
pkg = types.ModuleType("rlwpr")
pkg.__path__ = [{src!r}]
sys.modules["rlwpr"] = pkg  # the package without its __init__: no import order imposed
for name in {mods!r}:
    for k in [k for k in sys.modules if k.startswith("rlwpr.")]:
        del sys.modules[k]
    importlib.import_module("rlwpr." + name)
    print("ok", name)
"""


def test_each_core_module_imports_on_its_own():
    mods = [*CORE, "sklearn"]
    r = subprocess.run([sys.executable, "-c", _ALONE.format(src=str(SRC), mods=mods)],
                       capture_output=True, text=True, timeout=300)
    assert r.returncode == 0, r.stderr[-3000:]
    assert r.stdout.split() == [w for m in mods for w in ("ok", m)]


def test_io_and_fuzzy_find_the_classes_by_name():
    assert NETWORK_CLASSES == {"LWPR": LWPR, "RFWR": RFWR, "RLWPR": RLWPR}
    for cls in (LWPR, RFWR, RLWPR):  # the methods of rlwpr._mixins
        assert callable(cls.save) and callable(cls.rules) and callable(cls.to_fis)
