#!/usr/bin/env python3
"""Module dependency graph of each crate (top-level modules under src/, from every
`crate::<module>` path in the code, doc comments excluded) and its cycles.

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


def graph(src: Path) -> dict:
    edges: dict = {}
    for file in src.rglob("*.rs"):
        if "bin" in file.relative_to(src).parts:
            continue
        m = module_of(src, file)
        if m in ("lib", "main"):
            continue
        code = "\n".join(
            line for line in file.read_text().splitlines() if not line.lstrip().startswith("//")
        )
        deps = set(PATH.findall(code))
        for group in GROUP.findall(code):
            deps.update(re.findall(r"^\s*([a-z_][a-z0-9_]*)", part)[0]
                        for part in group.split(",") if part.strip())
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
