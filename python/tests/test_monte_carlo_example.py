"""examples/python/study_monte_carlo.py: the --quick run writes a table whose every row succeeded
with draws inside the stated box, prints statistics that are the table's own (numpy
percentiles), names the run with the smallest reduction, and draws a readable PNG; the summary
keeps failed rows out of the statistics but in the table and counts them."""

from __future__ import annotations

import csv
import importlib.util
import re
import struct
import subprocess
import sys
from pathlib import Path
from types import ModuleType

import numpy as np
import pytest

import dpcs
from dpcs.study import StudyTable

SCRIPT = Path(__file__).resolve().parents[2] / "examples" / "python" / "study_monte_carlo.py"

STATS = re.compile(
    r"^Controller (?P<c>\S+) (?P<name>LP|TP) \(p(?P<p>\d)\): "
    r"SD reduction median (?P<median>\S+) %, "
    r"5th percentile (?P<p5>\S+) %, mean (?P<mean>\S+) %, min (?P<min>\S+) %, max (?P<max>\S+) % "
    r"over (?P<n>\d+) runs\n"
    r"  worst: CSV row (?P<row>\d+): SD reduction (?P<worst>\S+) % at "
    r"speed_kmh=(?P<speed>\S+); control\.sensors\.seed=(?P<seed>\d+);",
    re.M,
)
# Statistics are printed with three decimals.
PRINTED = 5e-4 + 1e-9


def _load_script() -> ModuleType:
    spec = importlib.util.spec_from_file_location("study_monte_carlo", SCRIPT)
    assert spec is not None and spec.loader is not None
    module = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(module)
    return module


def _png_size(path: Path) -> tuple:
    head = path.read_bytes()[:24]
    assert head[:8] == b"\x89PNG\r\n\x1a\n", f"{path} is not a PNG"
    assert head[12:16] == b"IHDR", f"{path}: no IHDR chunk first"
    return struct.unpack(">II", head[16:24])


def test_quick_run_reports_the_tables_own_statistics(tmp_path: Path) -> None:
    pytest.importorskip("matplotlib", reason="matplotlib not installed (requirements-dev.txt)")
    import matplotlib.image

    table, png = tmp_path / "mc.csv", tmp_path / "mc.png"
    proc = subprocess.run(
        [sys.executable, str(SCRIPT), "--quick", "--out", str(table), "--plot", str(png)],
        capture_output=True,
        text=True,
        timeout=900,
        cwd=tmp_path,
    )
    assert proc.returncode == 0, proc.stdout + proc.stderr
    out = proc.stdout

    with open(table, newline="") as f:
        rows = list(csv.DictReader(f))
    assert len(rows) == 4, "--quick draws 4 points for Controller III"
    assert all(r["ok"] == "True" for r in rows), [r["error"] for r in rows]
    assert all(not r.get("baseline_error") for r in rows)
    assert {r["control.controller"] for r in rows} == {"III"}
    assert "failed runs: 0 of 4" in out

    # The draws lie in the stated ranges: speed in [300, 380) km/h, each collector within ±5 %.
    nominal = dpcs.Pantograph("sss400plus").params()["stages"][0]
    for r in rows:
        assert 300.0 <= float(r["speed_kmh"]) < 380.0
        for p in range(2):
            for field in ("mass", "damping", "stiffness"):
                v = float(r[f"pantographs.{p}.params.stages.0.{field}"])
                assert abs(v / nominal[field] - 1.0) <= 0.05 + 1e-12, (p, field, v)
    assert len({r["speed_kmh"] for r in rows}) == 4, "independent draws"

    found = [m.groupdict() for m in STATS.finditer(out)]
    assert [(m["c"], m["p"]) for m in found] == [("III", "0"), ("III", "1")], out
    for m in found:
        p = int(m["p"])
        red = np.array([float(r[f"p{p}_sd_reduction_pct"]) for r in rows])
        assert int(m["n"]) == red.size
        assert abs(float(m["median"]) - np.percentile(red, 50)) <= PRINTED
        assert abs(float(m["p5"]) - np.percentile(red, 5)) <= PRINTED
        assert abs(float(m["mean"]) - red.mean()) <= PRINTED
        assert abs(float(m["min"]) - red.min()) <= PRINTED
        assert abs(float(m["max"]) - red.max()) <= PRINTED
        worst = int(m["row"])
        assert worst == int(np.argmin(red)), (worst, red)
        assert abs(float(m["worst"]) - red.min()) <= PRINTED
        assert abs(float(m["speed"]) - float(rows[worst]["speed_kmh"])) <= PRINTED
        assert m["seed"] == rows[worst]["control.sensors.seed"]
        # The seed's claim for Controller III under the 0–30 ms time-varying delay — the contact
        # force SD of both pantographs falls at every draw of speed, delay and collector — at
        # the measured size of the four quick draws (±0.5 points for other machines' round-off).
        expected = {0: (14.60, 13.49), 1: (16.06, 4.95)}[p]  # median, minimum
        assert (np.percentile(red, 50), red.min()) == pytest.approx(expected, abs=0.5), red

    width, height = _png_size(png)
    assert (width, height) == (1440, 576), (width, height)
    pixels = matplotlib.image.imread(png)  # decodes the whole file: a torn PNG raises
    assert pixels.shape[:2] == (height, width)
    assert float(pixels[..., :3].std()) > 0.05, "the figure is not blank"
    assert sorted(p.name for p in tmp_path.iterdir() if not p.name.endswith(".parquet")) == [
        "mc.csv",
        "mc.png",
    ], "nothing else left behind"


def test_summary_keeps_failures_out_of_the_statistics_and_names_the_worst() -> None:
    module = _load_script()

    def row(c: str, ok: bool = True, **red: float) -> dict:
        r = {"control.controller": c, "ok": ok, "error": None if ok else "diverged"}
        r.update({f"p{p}_sd_reduction_pct": v for p, v in ((0, red.get("lp")), (1, red.get("tp")))})
        return r

    rows = [
        row("III", lp=10.0, tp=20.0),
        row("II", lp=1.0, tp=1.0),
        row("III", ok=False),  # a run fault: no statistics, but a row
        row("III", lp=4.0, tp=30.0),
        row("III", lp=7.0, tp=20.0),
        {**row("III", lp=-50.0, tp=-50.0), "baseline_error": "passive run diverged"},
        row("II", lp=3.0, tp=0.5),
    ]
    summary = module.summarise(StudyTable(rows), ["III", "II"], 2)
    assert module.failure_reason(rows[2], 2).endswith("diverged")
    assert "passive baseline failed" in module.failure_reason(rows[5], 2)
    assert module.failure_reason(rows[0], 2) == ""

    lp = summary[("III", 0)]
    assert list(lp["values"]) == [10.0, 4.0, 7.0]
    assert lp["median"] == 7.0 and lp["min"] == 4.0 and lp["max"] == 10.0
    # numpy's linear interpolation: 5 % of the way from the smallest (4) to the next (7).
    assert lp["p5"] == pytest.approx(4.0 + 0.1 * 3.0, abs=1e-12)
    assert lp["worst_row"] == 3, "the table's row index, not the index among successes"
    # Ties go to the first row.
    assert summary[("III", 1)]["worst_row"] == 0
    assert summary[("II", 0)]["worst_row"] == 1 and summary[("II", 1)]["worst_row"] == 6
    assert summary[("II", 1)]["mean"] == pytest.approx(0.75, abs=1e-12)
