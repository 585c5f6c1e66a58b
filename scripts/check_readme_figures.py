#!/usr/bin/env python3
"""Checks the README's results against a run of the paper example, so that the front page
cannot state figures the code does not reproduce.

    python3 scripts/check_readme_figures.py [PAPER_JSON]

Without PAPER_JSON it runs ``cargo run --release --example paper -- --json`` (the README's main
command, in full) and reads the JSON document it prints last. It then checks, in the table
under "## What it found", every dpcs cell — ``NAME a / b`` or ``NAME a–b / c–d`` (leading /
trailing pantograph SD reduction [%], a range over the perturbed collectors) — against the
run's rows of that case, speed, delay kind and collector, and the ranges the text around the
table states over every row of the run under the seed's delays (fixed and time-varying, not the
networked ones): "II and III reduce the SD by A–B %", with the feedforward "by C–D %", and
Controller I's factor "multiplies the SD by E–F". A figure passes within MARGIN of the run
(0.5 points; a range bound of the prose within 1 point or 0.1 for the factor): the runs are
deterministic, and the margin is for another machine's round-off, not for drift.
"""

from __future__ import annotations

import json
import re
import subprocess
import sys
from pathlib import Path
from typing import Dict, List, Optional, Tuple

ROOT = Path(__file__).resolve().parent.parent
MARGIN = 0.5
EXAMPLES = ("example I", "example II", "example III")


def paper_document(path: Optional[str]) -> dict:
    if path is not None:
        text = Path(path).read_text()
    else:
        done = subprocess.run(
            ["cargo", "run", "--release", "--example", "paper", "--", "--json"],
            cwd=ROOT,
            capture_output=True,
            text=True,
            check=True,
        )
        text = done.stdout
    last = [line for line in text.splitlines() if line.startswith("{")][-1]
    return json.loads(last)


def table_rows(readme: str) -> Tuple[str, List[List[str]]]:
    """The section's text and its results table's body rows (cells)."""
    section = readme.split("## What it found", 1)[1].split("\n## ", 1)[0]
    lines = section.splitlines()
    start = next(i for i, l in enumerate(lines) if l.startswith("| case"))
    prose = section
    rows = []
    for line in lines[start + 2 :]:
        if not line.startswith("|"):
            break
        rows.append([c.strip() for c in line.strip().strip("|").split("|")])
    return prose, rows


def reductions(doc: dict, case: int, speed: float, kind: str, collectors) -> Dict[str, list]:
    """Strategy name → [(lp, tp)] over the selected collectors."""
    out: Dict[str, list] = {}
    for c in doc["cases"]:
        if (c["case"], c["speed_kmh"], c["delay"]["kind"]) != (case, speed, kind):
            continue
        if (c["uncertainty"] or "nominal") not in collectors:
            continue
        for s in c["strategies"]:
            r = s["sd_reduction_pct"]
            out.setdefault(s["name"], []).append((r["lp"], r["tp"]))
    return out


def parse_cell(cell: str) -> Tuple[str, List[Tuple[float, float]]]:
    """``II 23.2 / 13.8`` or ``II+FF 35.4–38.4 / 36.5–37.3`` → name, [(lo, hi) LP, (lo, hi) TP]."""
    name, rest = cell.split(" ", 1)
    parts = []
    for side in rest.split("/"):
        nums = [float(x) for x in re.split(r"[–-]", side.strip())]
        parts.append((nums[0], nums[-1]))
    return name, parts


def main() -> int:
    doc = paper_document(sys.argv[1] if len(sys.argv) > 1 else None)
    readme = (ROOT / "README.md").read_text()
    prose, rows = table_rows(readme)
    failures: List[str] = []
    checked = 0
    for cells in rows:
        case = int(cells[0])
        condition = cells[1]
        speed = float(re.search(r"(\d+) km/h", condition).group(1))
        kind = "fixed" if "fixed" in condition else "time_varying"
        if "perturbed" in condition:
            collectors = EXAMPLES
        elif "redrawn" in condition:
            collectors = ("example I",)
        else:
            collectors = ("nominal",)
        runs = reductions(doc, case, speed, kind, collectors)
        for cell in cells[3:]:
            name, stated = parse_cell(cell)
            got = runs.get(name)
            if not got or len(got) != len(collectors):
                failures.append(f"case {case} {condition}: no run of {name} for {collectors}")
                continue
            for p, side in enumerate(("LP", "TP")):
                values = [g[p] for g in got]
                lo, hi = min(values), max(values)
                (flo, fhi) = stated[p]
                checked += 1
                if abs(flo - lo) > MARGIN or abs(fhi - hi) > MARGIN:
                    failures.append(
                        f"case {case} {name} {side}: README {flo}–{fhi}, run {lo:.2f}–{hi:.2f}"
                    )
    # The ranges the text states, over every row under the seed's delays.
    seeds_delays = [c for c in doc["cases"] if c["delay"]["kind"] != "networked"]

    def over(names) -> List[float]:
        return [
            s["sd_reduction_pct"][p]
            for c in seeds_delays
            for s in c["strategies"]
            if s["name"] in names
            for p in ("lp", "tp")
        ]

    feedback, learned = over(("II", "III")), over(("II+FF", "III+FF"))
    def prose_range(pattern: str) -> Optional[Tuple[float, float]]:
        m = re.search(pattern, prose.replace("\n", " "))
        return (float(m.group(1)), float(m.group(2))) if m else None

    for label, pattern, values in [
        ("II and III", r"II and III reduce the SD by (\d+)–(\d+) %", feedback),
        ("with the feedforward", r"on top they reduce it by (\d+)–(\d+) %", learned),
    ]:
        stated = prose_range(pattern)
        checked += 1
        if stated is None:
            failures.append(f"the paragraph states no range for {label} ({pattern})")
        elif abs(stated[0] - min(values)) > 1.0 or abs(stated[1] - max(values)) > 1.0:
            failures.append(
                f"{label}: README {stated[0]:.0f}–{stated[1]:.0f} %, table rows "
                f"{min(values):.1f}–{max(values):.1f} %"
            )
    factor = prose_range(r"multiplies the SD by ([\d.]+)–([\d.]+)")
    checked += 1
    ratios = [1.0 - r / 100.0 for r in over(("I",))]
    if factor is None or not ratios:
        failures.append("no factor for Controller I in the paragraph, or no Controller I rows")
    elif abs(factor[0] - min(ratios)) > 0.1 or abs(factor[1] - max(ratios)) > 0.1:
        failures.append(
            f"Controller I: README ×{factor[0]}–{factor[1]}, run ×{min(ratios):.2f}–{max(ratios):.2f}"
        )
    for f in failures:
        print(f"README figure off: {f}", file=sys.stderr)
    print(f"README figures: {checked - len(failures)} of {checked} within margin of the paper run")
    return 1 if failures else 0


if __name__ == "__main__":
    sys.exit(main())
