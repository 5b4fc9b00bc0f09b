"""Imports in ``server``: no module-level cycle, the layers of the architecture, and a reason
for every import made inside a function.

The graph is read with ``ast`` from ``server/**/*.py`` (nothing is imported). Importing a
module also runs its packages' ``__init__``, so an import of ``a.b.c`` from outside ``a.b``
counts as an import of ``a.b`` too. Imports under ``if TYPE_CHECKING:`` never run and are left
out of the cycle and function-level checks.

A function-level import is allowed when it defers a heavy dependency (``HEAVY``, directly or
through the server modules it loads) that the importing module does not load already, or
when it is listed in ``CYCLE_BREAKS``. Either way it needs a comment (on its line or on the
line above its group) saying why.
"""

from __future__ import annotations

import ast
import functools
from dataclasses import dataclass
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]

HEAVY = frozenset({
    "fastapi", "gtsam", "httpx", "kiss_icp", "matplotlib", "numba", "ompl", "open3d",
    "pybullet", "pybullet_data", "ray", "scipy.spatial", "small_gicp", "starlette", "trimesh",
    "uvicorn", "viser",
})
"""Third-party modules slow to import (0.5 s to seconds) or needed by one command or process
only. A dotted name is one submodule (``scipy.spatial``: 0.5 s beyond the scipy the engine
loads)."""

LAYERS = ("childproc", "autonomy", "mission", "sim", "campaign", "api", "console", "cli")
"""``server`` packages, each importing only from the ones before it: the architecture's layers,
with ``childproc`` (standard library only) below the engine and the CLI on top."""

CYCLE_BREAKS: dict[tuple[str, str], str] = {}
"""(importer, imported) function-level imports kept to break an unavoidable cycle -> why."""



@dataclass(frozen=True)
class Imp:
    """One import statement of module ``importer``."""

    importer: str
    line: int
    targets: frozenset[str]  # server modules it loads
    externals: frozenset[str]  # the other modules it loads (dotted names)
    module_level: bool  # runs when the module is imported (not inside a def)
    commented: bool  # a comment on its lines or right above its group


def _module_name(path: Path) -> str:
    parts = list(path.relative_to(ROOT).with_suffix("").parts)
    if parts[-1] == "__init__":
        parts.pop()
    return ".".join(parts)


def ancestors(module: str) -> list[str]:
    parts = module.split(".")
    return [".".join(parts[:k]) for k in range(1, len(parts))]


def _is_type_checking(test: ast.expr) -> bool:
    return (isinstance(test, ast.Name) and test.id == "TYPE_CHECKING") or (
        isinstance(test, ast.Attribute) and test.attr == "TYPE_CHECKING")


def _runtime_imports(tree: ast.Module) -> list[tuple[ast.Import | ast.ImportFrom, bool]]:
    """(statement, module_level) for each import that can run, skipping TYPE_CHECKING blocks."""
    out: list[tuple[ast.Import | ast.ImportFrom, bool]] = []

    def visit(nodes: list[ast.stmt], module_level: bool) -> None:
        for node in nodes:
            if isinstance(node, ast.Import | ast.ImportFrom):
                out.append((node, module_level))
            elif isinstance(node, ast.If) and _is_type_checking(node.test):
                visit(node.orelse, module_level)
            elif isinstance(node, ast.FunctionDef | ast.AsyncFunctionDef):
                visit(node.body, False)
            else:
                for name in ("body", "orelse", "finalbody", "handlers", "cases"):
                    children = getattr(node, name, None) or []
                    for child in children:
                        if isinstance(child, ast.stmt):
                            visit([child], module_level)
                        else:  # except handlers and match cases hold statements
                            visit(list(getattr(child, "body", [])), module_level)

    visit(tree.body, True)
    return out


def _resolve(importer: str, is_pkg: bool, node: ast.Import | ast.ImportFrom,
             modules: set[str]) -> tuple[set[str], set[str]]:
    targets: set[str] = set()
    externals: set[str] = set()
    if isinstance(node, ast.Import):
        names = [a.name for a in node.names]
    else:
        base = node.module or ""
        if node.level:
            pkg = importer if is_pkg else importer.rsplit(".", 1)[0]
            for _ in range(node.level - 1):
                pkg = pkg.rsplit(".", 1)[0]
            base = f"{pkg}.{base}" if base else pkg
        # ``from pkg import name``: name may be a submodule; outside server, count it as one
        names = [f"{base}.{a.name}" if f"{base}.{a.name}" in modules
                 or base.split(".")[0] != "server" else base for a in node.names]
    for name in names:
        if name.split(".")[0] == "server":
            while name not in modules and "." in name:
                name = name.rsplit(".", 1)[0]
            targets.add(name)
        else:
            externals.add(name)
    return targets, externals


def _heavy(externals: frozenset[str]) -> set[str]:
    """The HEAVY entries that loading ``externals`` loads (a module loads its packages)."""
    return {h for name in externals for h in HEAVY
            if name == h or name.startswith(h + ".")}


@functools.cache
def scan() -> tuple[frozenset[str], tuple[Imp, ...]]:
    """Every server module and every runtime import statement in them."""
    paths = {_module_name(p): p for p in sorted((ROOT / "server").rglob("*.py"))}
    modules = set(paths)
    imps: list[Imp] = []
    for module, path in paths.items():
        text = path.read_text()
        lines = text.splitlines()
        found = _runtime_imports(ast.parse(text))
        import_lines = {i for node, _ in found
                        for i in range(node.lineno, (node.end_lineno or node.lineno) + 1)}
        for node, module_level in found:
            span = range(node.lineno, (node.end_lineno or node.lineno) + 1)
            above = node.lineno - 1  # past the imports (and blank lines) of its group
            while above in import_lines or (above >= 1 and not lines[above - 1].strip()):
                above -= 1
            commented = any("#" in lines[i - 1] for i in span) or (
                above >= 1 and lines[above - 1].strip().startswith("#"))
            targets, externals = _resolve(module, path.name == "__init__.py", node, modules)
            imps.append(Imp(module, node.lineno, frozenset(targets), frozenset(externals),
                            module_level, commented))
    return frozenset(modules), tuple(imps)


def _edges(function_level: bool) -> dict[str, set[str]]:
    """importer -> imported modules (with their packages), module-level imports only or all.

    ``CYCLE_BREAKS`` edges are left out of the graph of all imports.
    """
    modules, imps = scan()
    edges: dict[str, set[str]] = {m: set() for m in modules}
    for imp in imps:
        if not imp.module_level and not function_level:
            continue
        own = {imp.importer, *ancestors(imp.importer)}
        for t in imp.targets:
            if not imp.module_level and (imp.importer, t) in CYCLE_BREAKS:
                continue
            edges[imp.importer].add(t)
            edges[imp.importer].update(a for a in ancestors(t) if a not in own)
    return edges


@functools.cache
def heavy_loaded(module: str) -> frozenset[str]:
    """HEAVY packages that importing ``module`` loads (through module-level imports)."""
    _, imps = scan()
    by_module: dict[str, list[Imp]] = {}
    for imp in imps:
        if imp.module_level:
            by_module.setdefault(imp.importer, []).append(imp)
    heavy: set[str] = set()
    seen: set[str] = set()
    stack = [module, *ancestors(module)]
    while stack:
        m = stack.pop()
        if m in seen:
            continue
        seen.add(m)
        for imp in by_module.get(m, []):
            heavy |= _heavy(imp.externals)
            for t in imp.targets:
                stack += [t, *ancestors(t)]
    return frozenset(heavy)


def cycles(function_level: bool = False) -> list[list[str]]:
    """Strongly connected components of more than one module (Tarjan, iterative)."""
    edges = _edges(function_level)
    index: dict[str, int] = {}
    low: dict[str, int] = {}
    stack: list[str] = []
    on_stack: set[str] = set()
    found: list[list[str]] = []
    for root in sorted(edges):
        if root in index:
            continue
        work = [(root, iter(sorted(edges[root])))]
        index[root] = low[root] = len(index)
        stack.append(root)
        on_stack.add(root)
        while work:
            v, it = work[-1]
            w = next(it, None)
            if w is not None:
                if w not in index:
                    index[w] = low[w] = len(index)
                    stack.append(w)
                    on_stack.add(w)
                    work.append((w, iter(sorted(edges[w]))))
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


def _describe(found: list[list[str]], function_level: bool) -> str:
    edges = _edges(function_level)
    return "\n".join(
        "  " + ", ".join(f"{m} -> {sorted(edges[m] & set(c))}" for m in c) for c in found)


def test_server_has_no_module_level_import_cycle() -> None:
    found = cycles()
    assert not found, ("module-level import cycles in server (break each one):\n"
                       + _describe(found, False))


def test_no_cycle_hides_behind_a_function_level_import() -> None:
    found = cycles(function_level=True)
    assert not found, ("import cycles through function-level imports (break them, or list "
                       "an unavoidable one in CYCLE_BREAKS with its reason):\n"
                       + _describe(found, True))


def test_each_package_imports_only_from_the_layers_before_it() -> None:
    _, imps = scan()
    bad = []
    for imp in imps:
        src = imp.importer.split(".")[1] if "." in imp.importer else None
        for t in imp.targets:
            dst = t.split(".")[1] if "." in t else None
            if src is None or dst is None or src == dst:
                continue
            for pkg in (src, dst):
                assert pkg in LAYERS, (f"server/{pkg} is in no layer: add it to LAYERS in "
                                       f"{Path(__file__).name} (and to docs/architecture.md)")
            if LAYERS.index(dst) > LAYERS.index(src):
                bad.append(f"{imp.importer}:{imp.line} imports {t}")
    assert not bad, "imports against the layers " + " < ".join(LAYERS) + ":\n  " + "\n  ".join(bad)


def unjustified_function_level_imports() -> list[str]:
    _, imps = scan()
    bad = []
    for imp in imps:
        if imp.module_level:
            continue
        where = f"{imp.importer.replace('.', '/')}:{imp.line}"
        brings = _heavy(imp.externals)
        for t in imp.targets:
            brings |= heavy_loaded(t)
        deferred = brings - heavy_loaded(imp.importer)
        breaks = [t for t in imp.targets if (imp.importer, t) in CYCLE_BREAKS]
        if not deferred and not breaks:
            what = sorted(imp.targets | imp.externals)
            bad.append(f"{where} imports {what} inside a function but defers nothing heavy: "
                       "move it to the top of the module")
        elif not imp.commented:
            bad.append(f"{where} defers {sorted(deferred) or 'a cycle'}: say so in a comment")
    return bad


def test_function_level_imports_defer_a_heavy_dependency_and_say_so() -> None:
    bad = unjustified_function_level_imports()
    assert not bad, "function-level imports without a reason:\n  " + "\n  ".join(bad)
