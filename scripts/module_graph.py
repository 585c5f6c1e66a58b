#!/usr/bin/env python3
"""Dependency graphs of each crate and of the Python package, and their circles.

- Modules: each crate's top-level modules (a file or folder under src/), with an edge for every
  `crate::<module>` path in the code.
- Files: every source file, with an edge to each file a `crate::…`, `super::…` or `self::…` path
  in it names (the path resolved to the deepest module file it reaches: `crate::step::error::X`
  is src/step/error.rs, `super::Foo` from src/catenary/geometry.rs is src/catenary/mod.rs); in
  python/dpcs, every relative import (`from .series import frames`, `from . import study`),
  wherever it stands (a function-local or TYPE_CHECKING import still ties the two files).

Comments and `#[cfg(test)]` modules are left out: a unit test may build its fixture from any
module without that module becoming a dependency of the library. A circle is a strongly
connected component of more than one node (Tarjan), so a file importing a file that imports it
back is one, and so is a longer loop.

Usage: python3 scripts/module_graph.py [--print]; exits 1 if any module or file circle exists.
"""
import re
import sys
from pathlib import Path

ROOT = Path(__file__).resolve().parent.parent
CRATES = [ROOT / "src", *sorted((ROOT / "crates").glob("*/src"))]
PYTHON = ROOT / "python" / "dpcs"
PATH = re.compile(r"\bcrate::([a-z_][a-z0-9_]*)")
GROUP = re.compile(r"\bcrate::\{([^}]*)\}")
# The start of a path relative to the crate or the module: `crate::`, `super::super::`, `self::`.
ANCHOR = re.compile(r"(?<![\w:])(crate|self|super)((?:::super)*)::")
IDENT = re.compile(r"[A-Za-z_][A-Za-z0-9_]*")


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


def library_files(src: Path) -> list:
    """The crate's library files (src/bin/ is the binaries'; see `binary_roots`)."""
    return sorted(f for f in src.rglob("*.rs") if "bin" not in f.relative_to(src).parts)


def code_of(file: Path) -> str:
    return "\n".join(
        line
        for line in without_test_modules(file.read_text().splitlines())
        if not line.lstrip().startswith("//")
    )


def graph(src: Path) -> dict:
    edges: dict = {}
    for file in library_files(src):
        m = module_of(src, file)
        if m in ("lib", "main"):
            continue
        code = code_of(file)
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


def module_path(root: Path, file: Path) -> tuple:
    """The module path of `file` below the crate root `root` (lib.rs and main.rs: ())."""
    parts = list(file.relative_to(root).with_suffix("").parts)
    if parts[-1] in ("mod", "lib", "main"):
        parts.pop()
    return tuple(parts)


def module_file(root: Path, path: tuple):
    """The file of module `path` below `root`, or None."""
    if not path:
        for name in ("lib.rs", "main.rs"):
            if (root / name).exists():
                return root / name
        return None
    flat = root.joinpath(*path[:-1], path[-1] + ".rs")
    if flat.exists():
        return flat
    nested = root.joinpath(*path, "mod.rs")
    return nested if nested.exists() else None


def use_paths(code: str, start: int) -> list:
    """The paths (lists of segments) of the use tree at `code[start:]`: `a::b::{c, d::e}`."""
    out = []

    def tree(i: int, prefix: list) -> int:
        segs = list(prefix)
        while True:
            while i < len(code) and code[i].isspace():
                i += 1
            if i < len(code) and code[i] == "{":
                i += 1
                while True:
                    i = tree(i, segs)
                    while i < len(code) and code[i].isspace():
                        i += 1
                    if i < len(code) and code[i] == ",":
                        i += 1
                        continue
                    if i < len(code) and code[i] == "}":
                        i += 1
                    return i
            m = IDENT.match(code, i)
            if not m:
                if segs != prefix or code[i : i + 1] == "*":
                    out.append(segs)
                return i
            segs.append(m.group(0))
            i = m.end()
            if code.startswith("::", i):
                i += 2
                continue
            out.append(segs)
            return i

    tree(start, [])
    return out


def file_graph(root: Path, files: list) -> dict:
    """Edges between the files in `files` (a crate below `root`) from their relative paths."""
    edges = {f: set() for f in files}
    for file in files:
        here = module_path(root, file)
        # A module's `super` is its parent; mod.rs and its folder are one module.
        code = code_of(file)
        for m in ANCHOR.finditer(code):
            kind, supers = m.group(1), m.group(2).count("super")
            if kind == "crate":
                base = ()
            elif kind == "self":
                base = here
            else:
                ups = 1 + supers
                base = here[: len(here) - ups] if ups <= len(here) else None
            if base is None:
                continue
            for segs in use_paths(code, m.end()):
                target = None
                for k in range(len(segs), -1, -1):
                    target = module_file(root, base + tuple(segs[:k]))
                    if target is not None:
                        break
                if target is not None and target != file and target in edges:
                    edges[file].add(target)
    return edges


def python_graph(pkg: Path) -> dict:
    """Edges between the package's modules from their relative imports."""
    files = sorted(pkg.glob("*.py"))
    edges = {f: set() for f in files}
    rel = re.compile(r"^\s*from\s+\.([A-Za-z_][A-Za-z0-9_]*)?\s+import\s+(.+)$")
    for file in files:
        text = file.read_text()
        # Parenthesised import lists run over several lines: join them first.
        text = re.sub(r"\(([^()]*)\)", lambda m: m.group(1).replace("\n", " "), text)
        for line in text.splitlines():
            m = rel.match(line)
            if not m:
                continue
            if m.group(1):
                names = [m.group(1)]
            else:
                names = [n.strip().split(" as ")[0] for n in m.group(2).split(",")]
            for n in names:
                target = pkg / f"{n}.py"
                if target.exists() and target != file:
                    edges[file].add(target)
    return edges


def cycles(edges: dict) -> list:
    """Strongly connected components with more than one node (Tarjan)."""
    index, low, stack, on, out = {}, {}, [], set(), []
    counter = [0]
    sys.setrecursionlimit(10_000)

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


def binary_roots(src: Path) -> list:
    """Each binary under src/bin as (its root folder, its files)."""
    out = []
    bins = src / "bin"
    if bins.is_dir():
        for entry in sorted(bins.iterdir()):
            # A one-file binary has no other file to import.
            if entry.is_dir() and (entry / "main.rs").exists():
                out.append((entry, sorted(entry.rglob("*.rs"))))
    return out


def rel(p: Path) -> str:
    return str(p.relative_to(ROOT))


def report(name: str, kind: str, edges: dict, show: bool, label=str) -> list:
    """Prints the graph of `kind` ("module" or "file") with --print, and its circles; returns
    the circles."""
    found = cycles(edges)
    if show:
        for v in sorted(edges):
            deps = ", ".join(label(d) for d in sorted(edges[v]) if d in edges)
            print(f"{name}: {kind} {label(v)} -> {deps}")
    for c in found:
        print(f"{name}: {kind} cycle: {' <-> '.join(label(v) for v in c)}")
    return found


def main() -> int:
    show = "--print" in sys.argv
    bad = 0
    for src in CRATES:
        edges = graph(src)
        name = src.parent.name if src.parent != ROOT else "dpcs"
        found = report(name, "module", edges, show)
        bad += len(found)
        # The library, then each binary folder as a crate of its own.
        files = file_graph(src, library_files(src))
        file_cycles = report(name, "file", files, show, rel)
        for root, bin_files in binary_roots(src):
            bin_edges = file_graph(root, bin_files)
            file_cycles += report(name, "file", bin_edges, show, rel)
            files.update(bin_edges)
        bad += len(file_cycles)
        print(
            f"{name}: {len(edges)} modules, {len(found)} cycles; "
            f"{len(files)} files, {len(file_cycles)} file cycles"
        )
    if PYTHON.is_dir():
        found = report("python", "file", python_graph(PYTHON), show, rel)
        bad += len(found)
        print(f"python: {len(list(PYTHON.glob('*.py')))} files, {len(found)} file cycles")
    return 1 if bad else 0


if __name__ == "__main__":
    sys.exit(main())
