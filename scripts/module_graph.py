#!/usr/bin/env python3
"""Module dependency graph of each crate (top-level modules under src/, from every
`crate::<module>` path in the code, comments and `#[cfg(test)]` modules excluded: a unit test
may build its fixture from any module without that module becoming a dependency of the
library) and its cycles.

Usage: python3 scripts/module_graph.py [--print]; exits 1 if any crate has a cycle.
"""
import re
import sys
from pathlib import Path

ROOT = Path(__file__).resolve().parent.parent
CRATES = [ROOT / "src", *sorted((ROOT / "crates").glob("*/src"))]
PATH = re.compile(r"\bcrate::([a-z_][a-z0-9_]*)")
GROUP = re.compile(r"\bcrate::\{([^}]*)\}")


def module_of(src: Path, file: Path) -> str:
    rel = file.relative_to(src)
    head = rel.parts[0]
    return head[:-3] if head.endswith(".rs") else head


def without_test_modules(lines: list) -> list:
    """`lines` with every `#[cfg(test)] mod name { ... }` block removed (braces counted)."""
    out, i = [], 0
    while i < len(lines):
        if lines[i].strip() == "#[cfg(test)]":
            j = i + 1
            while j < len(lines) and lines[j].strip().startswith("#["):
                j += 1
            if j < len(lines) and re.match(r"\s*(pub(\([a-z]+\))? )?mod \w+ \{", lines[j]):
                depth = 0
                while j < len(lines):
                    depth += lines[j].count("{") - lines[j].count("}")
                    j += 1
                    if depth == 0:
                        break
                i = j
                continue
        out.append(lines[i])
        i += 1
    return out


def graph(src: Path) -> dict:
    edges: dict = {}
    for file in src.rglob("*.rs"):
        if "bin" in file.relative_to(src).parts:
            continue
        m = module_of(src, file)
        if m in ("lib", "main"):
            continue
        code = "\n".join(
            line
            for line in without_test_modules(file.read_text().splitlines())
            if not line.lstrip().startswith("//")
        )
        deps = set(PATH.findall(code))
        for group in GROUP.findall(code):
            # Lower-case heads are modules; an item re-exported at the crate root (`Model`) is
            # skipped here (write its module path to have the edge counted).
            for part in group.split(","):
                head = re.findall(r"^\s*([a-z_][a-z0-9_]*)", part)
                deps.update(head[:1])
        deps.discard(m)
        edges.setdefault(m, set()).update(deps)
    return edges


def cycles(edges: dict) -> list:
    """Strongly connected components with more than one module (Tarjan)."""
    index, low, stack, on, out = {}, {}, [], set(), []
    counter = [0]

    def visit(v):
        index[v] = low[v] = counter[0]
        counter[0] += 1
        stack.append(v)
        on.add(v)
        for w in sorted(edges.get(v, ())):
            if w not in edges:
                continue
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

    for v in sorted(edges):
        if v not in index:
            visit(v)
    return out


def main() -> int:
    bad = 0
    for src in CRATES:
        edges = graph(src)
        name = src.parent.name if src.parent != ROOT else "dpcs"
        found = cycles(edges)
        if "--print" in sys.argv:
            for m in sorted(edges):
                print(f"{name}: {m} -> {', '.join(sorted(d for d in edges[m] if d in edges))}")
        for c in found:
            print(f"{name}: module cycle: {' <-> '.join(c)}")
        bad += len(found)
        print(f"{name}: {len(edges)} modules, {len(found)} cycles")
    return 1 if bad else 0


if __name__ == "__main__":
    sys.exit(main())
