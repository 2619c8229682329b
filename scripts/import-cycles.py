#!/usr/bin/env python3
"""Finds import circles between the source files of each crate under crates/.

A file depends on another when it names an item through it: `use crate::a::b`, `crate::a::b::f()`
in code, or `use super::x`. A module's own `mod` and `pub use` lines are its table of contents
(a facade re-exporting its children), not dependencies; a path through such a re-export is
followed to the file that defines the item. Exits 1 and prints each circle when one is found.
"""

import re
import sys
from pathlib import Path

PATH = re.compile(r"\b(crate|super)((?:::[A-Za-z_][A-Za-z0-9_]*)+)")
USE_GROUP = re.compile(r"\buse\s+(crate|super)((?:::[A-Za-z_][A-Za-z0-9_]*)*)::\{([^;]*)\};", re.S)
REEXPORT = re.compile(r"^\s*pub(?:\([a-z]+\))?\s+use\s+([^;]+);", re.M)


def module_of(src: Path, file: Path) -> list[str]:
    parts = list(file.relative_to(src).with_suffix("").parts)
    if parts[-1] in ("lib", "main", "mod"):
        parts = parts[:-1]
    return parts


def file_of(src: Path, module: list[str]):
    if not module:
        for root in ("lib.rs", "main.rs"):
            if (src / root).exists():
                return src / root
        return None
    for candidate in (src.joinpath(*module).with_suffix(".rs"), src.joinpath(*module, "mod.rs")):
        if candidate.exists():
            return candidate
    return None


def strip_comments(text: str) -> str:
    text = re.sub(r"//[^\n]*", "", text)
    return re.sub(r"/\*.*?\*/", "", text, flags=re.S)


def reexports(src: Path, file: Path, text: str) -> dict:
    """Names a facade re-exports: name → module path of the file that defines it (or '*' globs)."""
    table = {}
    here = module_of(src, file)
    for spec in REEXPORT.findall(text):
        spec = spec.strip()
        base = spec.split("::{")[0] if "::{" in spec else spec.rsplit("::", 1)[0]
        names = (spec.split("::{", 1)[1].rstrip("}") if "::{" in spec else spec.rsplit("::", 1)[1]).split(",")
        parts = [p for p in base.split("::") if p]
        if parts and parts[0] == "crate":
            target = parts[1:]
        elif parts and parts[0] in ("self", "super"):
            target = here[:-1] + parts[1:] if parts[0] == "super" else here + parts[1:]
        else:
            target = here + parts
        for name in names:
            name = name.strip().split(" as ")[-1].strip()
            if name:
                table[name] = target
    return table


def crate_graph(src: Path) -> dict:
    files = sorted(src.rglob("*.rs"))
    texts = {f: strip_comments(f.read_text()) for f in files}
    facades = {tuple(module_of(src, f)): reexports(src, f, t) for f, t in texts.items()}

    def resolve(parts: list[str], depth=0):
        """The file that defines the item at module path `parts` (longest module prefix)."""
        for cut in range(len(parts), -1, -1):
            module, rest = parts[:cut], parts[cut:]
            found = file_of(src, module)
            if found is None:
                continue
            if rest and depth < 8:
                table = facades.get(tuple(module), {})
                if rest[0] in table:
                    return resolve(table[rest[0]] + rest, depth + 1)
                for name, target in table.items():
                    if name == "*":
                        inner = resolve(target + rest, depth + 1)
                        if inner is not None and inner != file_of(src, target):
                            return inner
            return found
        return None

    graph = {f: set() for f in files}
    for f, text in texts.items():
        here = module_of(src, f)
        body = REEXPORT.sub("", text)
        body = re.sub(r"^\s*(pub(\([a-z]+\))?\s+)?mod\s+\w+\s*;", "", body, flags=re.M)
        paths = []
        for root, prefix, group in USE_GROUP.findall(body):
            for name in re.split(r"[,\s]+", group):
                name = name.split("::")[0].strip("{} ")
                if name and name != "self":
                    paths.append((root, prefix + "::" + name))
            body = body.replace(group, "")
        paths += PATH.findall(body)
        for root, rest in paths:
            parts = [p for p in rest.split("::") if p]
            if root == "crate":
                base = []
            else:
                base = here[:-1] if f.name not in ("mod.rs", "lib.rs", "main.rs") or True else here
                base = here[:-1]
            while parts and parts[0] == "super":
                base, parts = base[:-1], parts[1:]
            target = resolve(base + parts)
            if target is not None and target != f:
                graph[f].add(target)
    return graph


def circles(graph: dict) -> list:
    """Strongly connected components with more than one file (Tarjan)."""
    index, low, stack, on, out, counter = {}, {}, [], set(), [], [0]

    def visit(v):
        index[v] = low[v] = counter[0]
        counter[0] += 1
        stack.append(v)
        on.add(v)
        for w in graph[v]:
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
                out.append(sorted(component))

    sys.setrecursionlimit(10000)
    for v in graph:
        if v not in index:
            visit(v)
    return out


def main() -> int:
    root = Path(sys.argv[1]) if len(sys.argv) > 1 else Path("crates")
    found = []
    for src in sorted(root.glob("*/src")):
        graph = crate_graph(src)
        for component in circles(graph):
            found.append(component)
            print("import circle:", " ↔ ".join(str(f) for f in component))
            for f in component:
                deps = sorted(str(d) for d in graph[f] if d in component)
                print(f"  {f} uses {', '.join(deps)}")
    if not found:
        print(f"no import circle between the files of {root}/*/src")
    return 1 if found else 0


if __name__ == "__main__":
    sys.exit(main())
