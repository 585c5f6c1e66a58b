"""Overhead of `Simulation.run` from Python against the Rust `double_pantograph` example on
the same run (default set-up, 360 km/h), alternating the two `--repeats` times.

    cargo build --release --example double_pantograph
    python examples/python/overhead.py [--spans 20] [--repeats 3]

Python's time is `perf_counter` around `run()` (chunks, GIL hand-over, progress checks and
the copy of the record into numpy arrays excluded: `result()` is timed separately); the
example's is its own `wall_s` (the stepping loop). Both exclude building the model.
"""

from __future__ import annotations

import argparse
import json
import statistics
import subprocess
import time
from pathlib import Path

import dpcs

REPO = Path(__file__).resolve().parents[2]


def main() -> None:
    ap = argparse.ArgumentParser()
    ap.add_argument("--spans", type=int, default=20)
    ap.add_argument("--repeats", type=int, default=3)
    ap.add_argument("--exe", default=str(REPO / "target/release/examples/double_pantograph"))
    args = ap.parse_args()
    scenario = dpcs.Scenario(catenary=dpcs.Catenary(n_spans=args.spans), speed_kmh=360.0)
    py_s, rs_s, copy_s = [], [], []
    for _ in range(args.repeats):
        sim = dpcs.Simulation(scenario)
        t0 = time.perf_counter()
        sim._sim.run(None)
        py_s.append(time.perf_counter() - t0)
        t0 = time.perf_counter()
        res = sim.result()
        copy_s.append(time.perf_counter() - t0)
        out = subprocess.run(
            [args.exe, "--json", "--speeds", "360", "--spans", str(args.spans)],
            check=True, capture_output=True, text=True,
        )
        run = json.loads(out.stdout)["runs"][0]
        rs_s.append(run["wall_s"])
        assert run["lp"]["std"] == res.metrics[0].std  # the same run
    # The machine may be shared: the minimum over the alternating repeats is the least disturbed.
    py, rs = min(py_s), min(rs_s)
    print(f"steps {res.steps}, DOFs {sim.n_dof}")
    print(f"Python Simulation.run: min {py:.3f} s (runs {', '.join(f'{t:.3f}' for t in py_s)})")
    print(f"Rust example wall_s:   min {rs:.3f} s (runs {', '.join(f'{t:.3f}' for t in rs_s)})")
    print(f"ratio {py / rs:.4f}; result() copy to numpy {statistics.median(copy_s) * 1e3:.1f} ms")


if __name__ == "__main__":
    main()
