"""Monte-Carlo robustness of a controller: the distribution of the SD reduction over speeds,
sensor-loss rates and noise seeds, as one tidy table (dpcs.study).

    python examples/python/study_monte_carlo.py [--n 32] [--spans 20] [--out study.csv]
                                               [--dask tcp://scheduler:8786 | --ray auto]

Controller III for a time-varying 0–30 ms actuator delay is designed once (the base scenario's
first run) and its gain is then fixed for every point, so each point is one simulation: speed
uniform on [320, 360] km/h, arrival probability of the sensor packets uniform on [0.7, 1.0], a
random sensor seed. Each distinct passive version of the points runs once as its baseline.
Points run on local processes (one per core) or, with ``--dask``, on a Dask cluster
(``distributed.Client``), or with ``--ray ADDRESS`` on a Ray cluster (``ray.init(address=...)``,
``auto`` for the one this machine belongs to, ``local`` for a new local instance) through
:class:`dpcs.study.RayExecutor`. Prints the mean, minimum and maximum SD reduction per pantograph and
writes the table as CSV (and Parquet next to it if pandas and pyarrow are installed).
"""

from __future__ import annotations

import argparse
import statistics
import sys

import dpcs
from dpcs.study import random_points, run_study


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--n", type=int, default=32, help="points (default 32)")
    ap.add_argument("--spans", type=int, default=20, help="catenary spans (default 20)")
    ap.add_argument("--out", default="study.csv", help="CSV table (default study.csv)")
    group = ap.add_mutually_exclusive_group()
    group.add_argument("--dask", default=None, help="address of a Dask scheduler")
    group.add_argument("--ray", default=None, help="Ray cluster address, 'auto' or 'local'")
    args = ap.parse_args()

    control = dpcs.Control(
        controller="III", delay={"kind": "time_varying", "min_ms": 0.0, "max_ms": 30.0}
    )
    # The middle 8 spans analysed (fewer on a short catenary: the lead-in needs 8 spans).
    analysed = max(2, min(8, args.spans - 8))
    base = dpcs.Scenario(
        speed_kmh=340.0,
        catenary=dpcs.Catenary(n_spans=args.spans),
        passage=dpcs.Passage(analysed_spans=analysed),
        control=control,
    )
    print("designing Controller III once (the base run) …", flush=True)
    first = dpcs.Simulation(base).run()
    assert first.control is not None
    gain = first.control["pantographs"][0]["design"]["gain"]
    data = base.to_dict()
    data["control"]["gain"] = gain
    fixed = dpcs.Scenario.from_dict(data)

    points = random_points(
        {
            "speed_kmh": (320.0, 360.0),
            "control.sensors.arrival_probability": (0.7, 1.0),
            "control.sensors.seed": list(range(1, 10_000)),
        },
        args.n,
        seed=2026,
    )
    executor = None
    if args.dask:
        from distributed import Client  # type: ignore[import-not-found]

        executor = Client(args.dask)
    elif args.ray:
        import ray  # type: ignore[import-not-found]

        from dpcs.study import RayExecutor

        ray.init(address=None if args.ray == "local" else args.ray)
        executor = RayExecutor(num_cpus=1)

    def progress(done: int, total: int) -> None:
        print(f"\r{done}/{total} runs", end="", flush=True)

    table = run_study(fixed, points, executor=executor, retries=1, progress=progress)
    print()
    failed = table.failures()
    for r in failed:
        print(f"failed: {r['error_type']} {r['error_field']}: {r['error']}", file=sys.stderr)
    ok = [r for r in table.rows if r["ok"]]
    for i, name in enumerate(["leading ", "trailing"]):
        red = [r[f"p{i}_sd_reduction_pct"] for r in ok if f"p{i}_sd_reduction_pct" in r]
        if red:
            print(
                f"{name}: SD reduction mean {statistics.fmean(red):5.1f} %, "
                f"min {min(red):5.1f} %, max {max(red):5.1f} % over {len(red)} runs"
            )
    print(f"table: {table.to_csv(args.out)} ({len(table.rows)} rows, {len(failed)} failed)")
    try:
        parquet = table.to_parquet(args.out.rsplit(".", 1)[0] + ".parquet")
        print(f"parquet: {parquet}")
    except ImportError:
        pass
    return 1 if failed else 0


if __name__ == "__main__":
    sys.exit(main())
