#!/usr/bin/env python3
"""Runs every shell and Python block of the user's guide, so that the guide cannot go stale.

    python3 scripts/check_docs.py [--list] [FILE ...]

Blocks: every fenced block whose info string is ``sh`` or ``bash`` (run with
``bash -euo pipefail``) or ``python`` (run with ``python3``) in README.md and docs/*.md (or the
FILEs given). Other languages (``text`` for output, ``toml``, ``csv``, ``json``, …) are not run;
a fence with no language is an error, so that output cannot be mistaken for a command.

Where a block as written is too long for the check or cannot run here, the line just before it
(blank lines aside) says so:

    <!-- check: COMMAND -->            run COMMAND (with bash -euo pipefail) instead of the block
    <!-- check: skip — REASON -->      do not run the block; REASON must be given

Working directory: every block runs from the repository root, as a reader would run it, with
``MPLBACKEND=Agg`` (figures are written, never shown) and ``OPENBLAS_NUM_THREADS=1`` unless
already set. Blocks write their outputs into the root (``run.mcap``, ``table.csv``, ``plots/``)
or under /tmp. The blocks of one file run in order and may use what earlier ones wrote (as a
reader following the page would); after a file's last block every top-level entry that did not
exist before its first is removed, and so is every new untracked file deeper in the tree
(``git status``), with a warning, since a guide's command should not write into the sources.
A file that existed before is left alone, so run the check in a checkout without files of the
same names at the root (CI's is).

Failure: the file and line of the block, what was run and its output (stdout and stderr);
every block is run, then the exit code is 1 if any failed. Each block has a time limit
(``DPCS_DOCS_TIMEOUT_S``, default 600 s). The summary counts the blocks run, shortened and
skipped, and the wall time. ``--list`` prints the blocks and what would run, without running;
``--verbose`` prints every block's output.
"""

from __future__ import annotations

import argparse
import os
import re
import shutil
import signal
import subprocess
import sys
import tempfile
import time
from pathlib import Path
from typing import List, NamedTuple, Optional, Set

ROOT = Path(__file__).resolve().parent.parent
RUN_LANGS = {"sh": "sh", "bash": "sh", "python": "python"}
MARKER = re.compile(r"^\s*<!--\s*check:\s*(.*?)\s*-->\s*$")
SKIP = re.compile(r"^skip\s*(?:[—–:-]+\s*)?(.*)$")
FENCE = re.compile(r"^(\s{0,3})(```+|~~~+)\s*([^\s`]*)")


class Block(NamedTuple):
    path: Path
    line: int  # 1-based line of the opening fence
    lang: str  # "sh" or "python"
    code: str
    action: str  # "run", "short" or "skip"
    command: str  # the shortened command, or the skip's reason


class DocError(Exception):
    pass


def rel(path: Path) -> str:
    try:
        return str(path.resolve().relative_to(ROOT))
    except ValueError:
        return str(path)


def parse(path: Path) -> List[Block]:
    """The runnable blocks of one Markdown file, with their markers."""
    lines = path.read_text(encoding="utf-8").splitlines()
    blocks: List[Block] = []
    i = 0
    pending: Optional[tuple] = None  # (line number, marker text)
    while i < len(lines):
        line = lines[i]
        m = MARKER.match(line)
        if m:
            if pending is not None:
                raise DocError(f"{rel(path)}:{pending[0]}: check marker not followed by a block")
            pending = (i + 1, m.group(1))
            i += 1
            continue
        f = FENCE.match(line)
        if not f:
            if line.strip() and pending is not None:
                raise DocError(f"{rel(path)}:{pending[0]}: check marker not followed by a block")
            i += 1
            continue
        indent, fence, lang = f.group(1), f.group(2), f.group(3).lower()
        start = i + 1
        body: List[str] = []
        i += 1
        while i < len(lines) and not lines[i].strip().startswith(fence[0] * len(fence)):
            body.append(lines[i][len(indent):] if lines[i].startswith(indent) else lines[i])
            i += 1
        if i == len(lines):
            raise DocError(f"{rel(path)}:{start}: fence not closed")
        i += 1
        if not lang:
            raise DocError(
                f"{rel(path)}:{start}: fence without a language (use ```text for output)"
            )
        kind = RUN_LANGS.get(lang)
        if kind is None:
            if pending is not None:
                raise DocError(f"{rel(path)}:{pending[0]}: check marker before a {lang} block")
            continue
        action, command = "run", ""
        if pending is not None:
            text = pending[1]
            s = SKIP.match(text)
            if s:
                action, command = "skip", s.group(1).strip()
                if not command:
                    raise DocError(f"{rel(path)}:{pending[0]}: a skip must say why")
            elif text:
                action, command = "short", text
            else:
                raise DocError(f"{rel(path)}:{pending[0]}: empty check marker")
            pending = None
        blocks.append(Block(path, start, kind, "\n".join(body) + "\n", action, command))
    if pending is not None:
        raise DocError(f"{rel(path)}:{pending[0]}: check marker not followed by a block")
    return blocks


def untracked() -> Set[str]:
    """Untracked, not ignored files below the root (empty outside a git checkout)."""
    try:
        out = subprocess.run(
            ["git", "status", "--porcelain", "--untracked-files=all", "-z"],
            cwd=ROOT,
            capture_output=True,
            check=True,
        ).stdout.decode("utf-8", "replace")
    except (OSError, subprocess.CalledProcessError):
        return set()
    return {e[3:] for e in out.split("\0") if e.startswith("?? ")}


def remove(path: Path) -> None:
    if path.is_dir() and not path.is_symlink():
        shutil.rmtree(path, ignore_errors=True)
    else:
        try:
            path.unlink()
        except FileNotFoundError:
            pass


class Snapshot:
    """What exists before a file's blocks run, so that what they create can be removed."""

    def __init__(self) -> None:
        self.top = set(os.listdir(ROOT))
        self.deep = untracked()

    def clean(self) -> tuple:
        """Removes what appeared since; returns (top-level entries, deeper files) removed."""
        top = sorted(set(os.listdir(ROOT)) - self.top)
        for name in top:
            remove(ROOT / name)
        deep = sorted(f for f in untracked() - self.deep if "/" in f)
        for name in deep:
            remove(ROOT / name)
        return top, deep


def run_block(block: Block, timeout: float) -> tuple:
    """Runs one block from the root; returns (ok, output, seconds)."""
    env = dict(os.environ)
    env.setdefault("OPENBLAS_NUM_THREADS", "1")
    env["MPLBACKEND"] = "Agg"
    env["PYTHONUNBUFFERED"] = "1"
    with tempfile.TemporaryDirectory(prefix="dpcs-docs-") as tmp:
        if block.action == "short" or block.lang == "sh":
            code = block.command + "\n" if block.action == "short" else block.code
            script = Path(tmp) / "block.sh"
            script.write_text(code, encoding="utf-8")
            argv = ["bash", "-euo", "pipefail", str(script)]
        else:
            script = Path(tmp) / "block.py"
            script.write_text(block.code, encoding="utf-8")
            argv = ["python3", str(script)]
        t0 = time.perf_counter()
        # A session of its own, so that a block that runs out of time is stopped with every
        # process it started (cargo run and the binary it runs, a study's workers).
        proc = subprocess.Popen(
            argv,
            cwd=ROOT,
            env=env,
            stdout=subprocess.PIPE,
            stderr=subprocess.STDOUT,
            stdin=subprocess.DEVNULL,
            start_new_session=True,
        )
        try:
            out, _ = proc.communicate(timeout=timeout)
            ok, output = proc.returncode == 0, out.decode("utf-8", "replace")
            if not ok:
                output += f"\n[exit code {proc.returncode}]"
        except subprocess.TimeoutExpired:
            os.killpg(proc.pid, signal.SIGKILL)
            out, _ = proc.communicate()
            ok = False
            output = out.decode("utf-8", "replace") + f"\n[timed out after {timeout:.0f} s]"
        seconds = time.perf_counter() - t0
    return ok, output, seconds


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("files", nargs="*", type=Path, help="Markdown files (default: the guide)")
    ap.add_argument("--list", action="store_true", help="list the blocks without running them")
    ap.add_argument("-v", "--verbose", action="store_true", help="print every block's output")
    args = ap.parse_args()
    files = args.files or [ROOT / "README.md", *sorted((ROOT / "docs").glob("*.md"))]
    try:
        blocks = [b for f in files for b in parse(f)]
    except DocError as e:
        print(f"docs check: {e}", file=sys.stderr)
        return 1
    timeout = float(os.environ.get("DPCS_DOCS_TIMEOUT_S", "600"))
    t_start = time.perf_counter()
    failed = []
    counts = {"run": 0, "short": 0, "skip": 0}
    for i, b in enumerate(blocks):
        where = f"{rel(b.path)}:{b.line}"
        counts[b.action] += 1
        first_of_file = i == 0 or blocks[i - 1].path != b.path
        last_of_file = i + 1 == len(blocks) or blocks[i + 1].path != b.path
        if first_of_file and not args.list:
            snapshot = Snapshot()
        if b.action == "skip":
            print(f"skip  {where} ({b.lang}): {b.command}")
        else:
            label = f"instead: {b.command}" if b.action == "short" else b.lang
            if args.list:
                print(f"{b.action:5} {where} ({label})")
                continue
            ok, output, seconds = run_block(b, timeout)
            tag = ("short" if b.action == "short" else "ok   ") if ok else "FAIL "
            print(f"{tag} {where} ({label}) {seconds:.1f} s", flush=True)
            if ok and args.verbose:
                print(output.rstrip())
            if not ok:
                failed.append(where)
                shown = b.command + "\n" if b.action == "short" else b.code
                print(f"----- {where}: ran\n{shown}----- output")
                print(output.rstrip()[-20000:])
                print("-----")
        if last_of_file and not args.list:
            _, deep = snapshot.clean()
            if deep:
                print(f"      warning: {rel(b.path)}'s blocks wrote into the tree: {', '.join(deep)} (removed)")
    wall = time.perf_counter() - t_start
    summary = (
        f"docs check: {len(blocks)} blocks in {len(files)} files: {counts['run']} run, "
        f"{counts['short']} shortened, {counts['skip']} skipped"
    )
    if args.list:
        print(summary)
        return 0
    print(f"{summary}; {wall:.0f} s")
    if failed:
        print(f"docs check: {len(failed)} failed: {', '.join(failed)}", file=sys.stderr)
        return 1
    return 0


if __name__ == "__main__":
    sys.exit(main())
