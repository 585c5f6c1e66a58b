"""Overhead of `Simulation.run` from Python against the Rust `double_pantograph` example on
the same run (default set-up, 360 km/h), alternating the two `--repeats` times.

    cargo build --release --example double_pantograph
    python examples/python/overhead.py [--spans 20] [--repeats 3]

Two measures:

- wall time of the stepping loop (the overhead budget is 5 % of it): Python's `perf_counter`
  around `run()` (chunks, GIL hand-over and Ctrl-C checks included; the copy of the record into
  numpy arrays excluded: `result()` is timed separately) against the example's own `wall_s`;
  both exclude building the model. The minimum over the alternating repeats is reported (the
  least disturbed run on a shared machine);
- the binding's own share: `run()` against the Rust stepping time measured inside it (the
  same process and run, so machine load cancels);
- CPU time of the whole job (catenary and model build, run, metrics), which waiting for a
  loaded CPU does not inflate: Python's `process_time` around `Simulation()`, `run()` and the
  metrics against the example process's user + system time (`RUSAGE_CHILDREN`, its start-up
  included).
"""

from __future__ import annotations

import argparse
import json
import resource
import statistics
import subprocess
import time
from pathlib import Path

import dpcs

REPO = Path(__file__).resolve().parents[2]


def _children_cpu_s() -> float:
    r = resource.getrusage(resource.RUSAGE_CHILDREN)
    return r.ru_utime + r.ru_stime


def main() -> None:
    ap = argparse.ArgumentParser()
    ap.add_argument("--spans", type=int, default=20)
    ap.add_argument("--repeats", type=int, default=3)
    ap.add_argument("--exe", default=str(REPO / "target/release/examples/double_pantograph"))
    args = ap.parse_args()
    scenario = dpcs.Scenario(catenary=dpcs.Catenary(n_spans=args.spans), speed_kmh=360.0)
    py_s, rs_s, copy_s, py_cpu, rs_cpu, share = [], [], [], [], [], []
    for _ in range(args.repeats):
        c0 = time.process_time()
        sim = dpcs.Simulation(scenario)
        t0 = time.perf_counter()
        sim._sim.run(None, None)
        py_s.append(time.perf_counter() - t0)
        sim._sim.metrics_json()
        py_cpu.append(time.process_time() - c0)
        t0 = time.perf_counter()
        res = sim.result()
        copy_s.append(time.perf_counter() - t0)
        # What the binding adds to the same process's Rust stepping loop (res.wall_s is timed
        # inside the chunks): chunking, GIL hand-over, Ctrl-C checks.
        share.append((py_s[-1] - res.wall_s) / res.wall_s)
        c0 = _children_cpu_s()
        out = subprocess.run(
            [args.exe, "--json", "--speeds", "360", "--spans", str(args.spans)],
            check=True, capture_output=True, text=True,
        )
        rs_cpu.append(_children_cpu_s() - c0)
        run = json.loads(out.stdout)["runs"][0]
        rs_s.append(run["wall_s"])
        assert run["lp"]["std"] == res.metrics[0].std  # the same run
    py, rs = min(py_s), min(rs_s)
    pc, rc = min(py_cpu), min(rs_cpu)
    print(f"steps {res.steps}, DOFs {sim.n_dof}")
    print(f"Python Simulation.run: min {py:.3f} s (runs {', '.join(f'{t:.3f}' for t in py_s)})")
    print(f"Rust example wall_s:   min {rs:.3f} s (runs {', '.join(f'{t:.3f}' for t in rs_s)})")
    print(f"wall ratio {py / rs:.4f}; result() copy to numpy {statistics.median(copy_s) * 1e3:.1f} ms")
    print(f"CPU: Python job min {pc:.3f} s (runs {', '.join(f'{t:.3f}' for t in py_cpu)})")
    print(f"CPU: Rust example min {rc:.3f} s (runs {', '.join(f'{t:.3f}' for t in rs_cpu)})")
    print(f"CPU ratio {pc / rc:.4f}")
    print(
        "binding share of run() over its own Rust stepping loop: "
        + ", ".join(f"{100 * x:.3f} %" for x in share)
    )


if __name__ == "__main__":
    main()
