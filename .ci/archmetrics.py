"""Prints the house's architecture figures: import circles, upward imports, project imports
inside functions, the longest functions and the lines of code of the three packages.

Run from the repository root: ``python .ci/archmetrics.py [--json OUT] [--check]``; with
``--check`` it exits 1 when there is an import circle or an upward import. An import statement
inside a function counts once per imported project module.
"""

from __future__ import annotations

import ast
import json
import sys
from pathlib import Path

PACKAGES = ("suite", "baselines", "leaderboard")
LAYER = {"suite": 0, "baselines": 1, "leaderboard": 2}


def _modules(root: Path) -> dict[str, Path]:
    out = {}
    for pkg in PACKAGES:
        for path in sorted((root / pkg).rglob("*.py")):
            parts = list(path.relative_to(root).with_suffix("").parts)
            if parts[-1] == "__init__":
                parts = parts[:-1]
            out[".".join(parts)] = path
    return out


def _resolve(name: str, modules: dict[str, Path]) -> str | None:
    while name and name not in modules:
        name = name.rpartition(".")[0]
    return name or None


def _imports(mod: str, path: Path, modules: dict[str, Path]):
    """Yields (target module, inside a function?) for each project import of one module."""
    tree = ast.parse(path.read_text())
    is_pkg = path.name == "__init__.py"

    def visit(node, in_func):
        for child in ast.iter_child_nodes(node):
            f = in_func or isinstance(child, ast.FunctionDef | ast.AsyncFunctionDef | ast.Lambda)
            if isinstance(child, ast.Import):
                for alias in child.names:
                    t = _resolve(alias.name, modules)
                    if t:
                        yield t, in_func
            elif isinstance(child, ast.ImportFrom):
                if child.level:
                    base = mod.split(".")
                    base = base if is_pkg else base[:-1]
                    base = base[: len(base) - (child.level - 1)]
                    src = ".".join(base + ([child.module] if child.module else []))
                else:
                    src = child.module or ""
                for t in {
                    _resolve(f"{src}.{a.name}", modules) or _resolve(src, modules)
                    for a in child.names
                }:
                    if t:
                        yield t, in_func
            type_checking = (
                isinstance(child, ast.If)
                and isinstance(child.test, ast.Name)
                and child.test.id == "TYPE_CHECKING"
            )
            if not type_checking:
                yield from visit(child, f)

    yield from visit(tree, False)


def _cycles(edges: dict[str, set[str]]) -> list[list[str]]:
    """Strongly connected components of more than one module (Tarjan): circles of imports,
    at module level or inside functions.
    """
    index, low, stack, on, out = {}, {}, [], set(), []
    counter = [0]

    def strong(v):
        index[v] = low[v] = counter[0]
        counter[0] += 1
        stack.append(v)
        on.add(v)
        for w in edges.get(v, ()):
            if w not in index:
                strong(w)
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
    for v in edges:
        if v not in index:
            strong(v)
    return out


def measure(root: Path) -> dict:
    """The figures of the tree at ``root``."""
    modules = _modules(root)
    edges: dict[str, set[str]] = {m: set() for m in modules}
    in_function, upward = 0, []
    for mod, path in modules.items():
        for target, in_func in _imports(mod, path, modules):
            if target == mod or mod.startswith(target + "."):
                continue  # a module's own package
            in_function += in_func
            edges[mod].add(target)
            if LAYER[target.split(".")[0]] > LAYER[mod.split(".")[0]]:
                upward.append(f"{mod} -> {target}")
    functions = []
    loc = 0
    for path in modules.values():
        text = path.read_text()
        loc += sum(1 for line in text.splitlines() if line.strip())
        for node in ast.walk(ast.parse(text)):
            if isinstance(node, ast.FunctionDef | ast.AsyncFunctionDef):
                rel = path.relative_to(root)
                functions.append((node.end_lineno - node.lineno + 1, f"{rel}:{node.name}"))
    c_loc = sum(
        sum(1 for line in p.read_text().splitlines() if line.strip())
        for p in sorted(root.glob("suite/**/*.[ch]"))
    )
    functions.sort(reverse=True)
    return {
        "modules": len(modules),
        "import_circles": _cycles(edges),
        "upward_imports": sorted(set(upward)),
        "function_level_project_imports": in_function,
        "longest_functions": [f"{n} {name}" for n, name in functions[:5]],
        "python_loc_nonblank": loc,
        "c_loc_nonblank": c_loc,
    }


def main(argv: list[str]) -> int:
    result = measure(Path.cwd())
    text = json.dumps(result, indent=2)
    if "--json" in argv:
        Path(argv[argv.index("--json") + 1]).write_text(text + "\n")
    print(text)
    if "--check" in argv and (result["import_circles"] or result["upward_imports"]):
        print("architecture check failed: import circles or upward imports", file=sys.stderr)
        return 1
    return 0


if __name__ == "__main__":
    raise SystemExit(main(sys.argv[1:]))
