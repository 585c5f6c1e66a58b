"""Monte-Carlo robustness of the proposed controllers: the distribution of the SD reduction per
pantograph over speeds, delay realisations and collector draws in the seed's ±5 % box.

    python examples/python/study_monte_carlo.py [--n 100] [--spans 20] [--controllers III,II]
                                     [--out study.csv] [--plot FILE.png] [--quick]
                                     [--dask tcp://scheduler:8786 | --ray auto]

The actuator has the seed's time-varying delay ``u(t − τ(t))``, τ redrawn uniformly in 0–30 ms at
every control step. Controller III (designed for the interval [0, 30] ms, the seed's proposal)
and Controller II (designed for a known 30 ms) are each designed once on the nominal SSS400+
collector (the two designs run on two threads) and their gains are then fixed, so each point is
one simulation. Every point draws, independently (numpy PCG64, seed 2026):

- ``speed_kmh`` uniform on [300, 380] km/h;
- ``control.sensors.seed`` uniform among 1…9999 — the scenario's one random stream of the closed
  loop: pantograph ``p``'s delay sequence τ(t) is seeded by ``seed + 10 p + 2``, the noise and
  packet losses of its stage sensors by ``seed + 10 p``, of its force sensor by ``seed + 10 p + 1``;
  the scenario has no separate delay seed, so a new delay realisation always comes with a new
  noise and loss realisation;
- the collector (m1, c1, k1) of each pantograph, each uniform within ±5 % of SSS400+'s
  (``pantographs.{p}.params.stages.0.{mass,damping,stiffness}``), constant over the run; the
  controller and the estimator keep assuming the nominal collector (``control.nominal_preset``),
  so each point is a model mismatch, and its passive baseline has the same drawn collectors.

The sensor arrival probability stays at the default 0.9. Every controller runs the same draws;
each drawn point's passive version runs once as the shared baseline. Points run on local processes
(one per core) or, with ``--dask``, on a Dask cluster (``distributed.Client``), or with ``--ray
ADDRESS`` on a Ray cluster (``ray.init(address=...)``, ``auto`` for the one this machine belongs
to, ``local`` for a new local instance) through :class:`dpcs.study.RayExecutor`.

Prints, per controller and pantograph (LP = p0 leads, TP = p1), the median, 5th percentile
(numpy's linear interpolation), mean, minimum and maximum SD reduction, and names the worst run
(the smallest reduction: its CSV row and point values). Failed runs — a run fault, or a passive
baseline that failed so the row has no reduction — are counted and listed (exit status 1), never
dropped from the table. Writes the table as CSV (and Parquet next to it if pandas and pyarrow
are installed) and the empirical distribution (ECDF per pantograph, median and 5th percentile
marked) as a PNG. ``--quick`` is the smoke test: 4 draws on a 12-span catenary (4 analysed),
Controller III only (a design takes 5–65 s on this machine, by its load; the runs seconds).

Measured on the 2-core machine, 2026-12-25, nothing else running, with the wheel built from
commit c09730d, in /tmp/mc with ``time python examples/python/study_monte_carlo.py --out
/tmp/mc/study.csv --plot /tmp/mc/monte_carlo_sd_reduction.png`` (100 draws, 20 spans, III and II:
300 runs on 2 local processes): wall 4 min 12 s (designs 11.2 s, runs 237.9 s; user 7 min 54 s),
no failed run; SD reduction median / 5th percentile / min [%]:

- III: LP 15.89 / 11.57 / 9.27 (CSV row 58: 300.1 km/h, seed 3360, LP collector m1 +3.95 %,
  c1 −0.41 %, k1 −4.25 %), TP 14.30 / 8.03 / 4.04 (row 76: 312.8 km/h, seed 9156, TP collector
  m1 +4.45 %, c1 −2.11 %, k1 +4.61 %);
- II: LP 15.94 / 11.63 / 9.33 (row 158, the same draw as III's worst), TP 14.32 / 8.12 / 4.14
  (row 176, likewise).

docs/monte-carlo.md has the whole table and what it says.
"""

from __future__ import annotations

import argparse
import os
import sys
import tempfile
import time
from concurrent.futures import ThreadPoolExecutor
from typing import Any, Dict, List, Sequence, Tuple

import numpy as np

import dpcs
from dpcs.study import StudyTable, random_points, run_study, with_fields

PANTOGRAPH = "sss400plus"
SPACING_M = 150.0
DELAY = {"kind": "time_varying", "min_ms": 0.0, "max_ms": 30.0}
DESIGN_DELAY_MS = 30.0
SPEED_KMH = (300.0, 380.0)
COLLECTOR_BOX = 0.05
DRAW_SEED = 2026
NAMES = ("LP", "TP")
# The collector's stage-0 fields and the seed's names for them.
COLLECTOR_FIELDS = (("mass", "m1"), ("damping", "c1"), ("stiffness", "k1"))


def collector_key(p: int, field: str) -> str:
    """The dotted scenario key of pantograph ``p``'s collector ``field``."""
    return f"pantographs.{p}.params.stages.0.{field}"


def base_scenario(spans: int) -> dpcs.Scenario:
    """Two SSS400+ 150 m apart, given as explicit parameters (so the collector can be drawn),
    the time-varying 0–30 ms actuator delay, the controller assuming the nominal collector."""
    nominal = dpcs.Pantograph(PANTOGRAPH).params()
    # The middle 8 spans analysed (fewer on a short catenary: the lead-in needs 8 spans).
    analysed = max(2, min(8, spans - 8))
    return dpcs.Scenario(
        speed_kmh=sum(SPEED_KMH) / 2,
        catenary=dpcs.Catenary(n_spans=spans),
        pantographs=[
            dpcs.Pantograph(PANTOGRAPH, params=nominal),
            dpcs.Pantograph(PANTOGRAPH, offset_m=SPACING_M, params=nominal),
        ],
        passage=dpcs.Passage(analysed_spans=analysed),
        control=dpcs.Control(
            delay=DELAY, design_delay_ms=DESIGN_DELAY_MS, nominal_preset=PANTOGRAPH
        ),
    )


def design_gains(base: dpcs.Scenario, controllers: Sequence[str]) -> Dict[str, List[float]]:
    """Each controller's gain, designed once on the base scenario (nominal collector; a design
    does not depend on speed), two at a time (the LMI synthesis releases the GIL)."""

    def one(controller: str) -> Tuple[str, List[float], float]:
        t0 = time.perf_counter()
        report = dpcs.Simulation(with_fields(base, {"control.controller": controller})).result()
        assert report.control is not None
        designs = [p["design"] for p in report.control["pantographs"]]
        # Both pantographs assume the nominal SSS400+ on one catenary: one gain serves both.
        if any(d["gain"] != designs[0]["gain"] for d in designs):
            raise RuntimeError(f"controller {controller}: the pantographs got different gains")
        return controller, designs[0]["gain"], time.perf_counter() - t0

    gains: Dict[str, List[float]] = {}
    with ThreadPoolExecutor(max_workers=2) as pool:
        for controller, gain, secs in pool.map(one, controllers):
            gains[controller] = gain
            print(f"designed Controller {controller} in {secs:.1f} s", flush=True)
    return gains


def draw_points(base: dpcs.Scenario, n: int) -> List[Dict[str, Any]]:
    """``n`` draws of speed, closed-loop seed and both collectors (module doc)."""
    nominal = dpcs.Pantograph(PANTOGRAPH).params()["stages"][0]
    ranges: Dict[str, Any] = {
        "speed_kmh": SPEED_KMH,
        "control.sensors.seed": list(range(1, 10_000)),
    }
    for p in range(len(base.pantographs)):
        for field, _ in COLLECTOR_FIELDS:
            v = float(nominal[field])
            ranges[collector_key(p, field)] = (v * (1 - COLLECTOR_BOX), v * (1 + COLLECTOR_BOX))
    return random_points(ranges, n, seed=DRAW_SEED)


def reduction_key(p: int) -> str:
    """The table column of pantograph ``p``'s SD reduction [%]."""
    return f"p{p}_sd_reduction_pct"


def failure_reason(row: Dict[str, Any], n_pantographs: int) -> str:
    """Why a row has no SD reduction, or ``""`` if it has one for every pantograph."""
    if not row.get("ok"):
        return f"{row.get('error_type')} {row.get('error_field')}: {row.get('error')}"
    if row.get("baseline_error"):
        return f"passive baseline failed: {row['baseline_error']}"
    missing = [p for p in range(n_pantographs) if row.get(reduction_key(p)) is None]
    return f"no SD reduction for pantographs {missing}" if missing else ""


def describe_point(row: Dict[str, Any], n_pantographs: int) -> str:
    """A run's drawn values: speed, seed, and each collector's deviation from nominal."""
    nominal = dpcs.Pantograph(PANTOGRAPH).params()["stages"][0]
    parts = [
        f"speed_kmh={row['speed_kmh']:.3f}",
        f"control.sensors.seed={row['control.sensors.seed']}",
    ]
    for p in range(n_pantographs):
        draws = []
        for field, name in COLLECTOR_FIELDS:
            v = row[collector_key(p, field)]
            draws.append(f"{name} {v:.6g} ({100 * (v / nominal[field] - 1):+.2f} %)")
        parts.append(f"{NAMES[p]} collector {', '.join(draws)}")
    return "; ".join(parts)


def summarise(
    table: StudyTable, controllers: Sequence[str], n_pantographs: int
) -> Dict[Tuple[str, int], Dict[str, Any]]:
    """Per (controller, pantograph): the SD reductions of the runs that have one, their median,
    5th percentile, mean, min, max, and the CSV row of the worst (smallest; the first on ties)."""
    out: Dict[Tuple[str, int], Dict[str, Any]] = {}
    for c in controllers:
        for p in range(n_pantographs):
            rows = [
                i
                for i, r in enumerate(table.rows)
                if r.get("control.controller") == c and not failure_reason(r, n_pantographs)
            ]
            values = np.array([table.rows[i][reduction_key(p)] for i in rows], dtype=float)
            if values.size == 0:
                out[(c, p)] = {"values": values}
                continue
            out[(c, p)] = {
                "values": values,
                "median": float(np.percentile(values, 50)),
                "p5": float(np.percentile(values, 5)),
                "mean": float(values.mean()),
                "min": float(values.min()),
                "max": float(values.max()),
                "worst_row": rows[int(np.argmin(values))],
            }
    return out


def plot_distribution(
    summary: Dict[Tuple[str, int], Dict[str, Any]],
    controllers: Sequence[str],
    n_pantographs: int,
    title: str,
    path: str,
) -> str:
    """The ECDF of the SD reduction per pantograph, one curve per controller, the median and the
    5th percentile marked; written beside ``path`` and renamed (finished or absent)."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    fig, axes = plt.subplots(1, n_pantographs, figsize=(6.0 * n_pantographs, 4.8), sharey=True)
    axes = np.atleast_1d(axes)
    colours = plt.rcParams["axes.prop_cycle"].by_key()["color"]
    for p, ax in enumerate(axes):
        for k, c in enumerate(controllers):
            s = summary[(c, p)]
            v = np.sort(s["values"])
            if v.size == 0:
                continue
            colour = colours[k % len(colours)]
            # The ECDF rises from 0 at the smallest value by 1/n at each value.
            x = np.concatenate([v[:1], v])
            y = np.concatenate([[0.0], np.arange(1, v.size + 1) / v.size])
            ax.step(x, y, where="post", color=colour, lw=1.6,
                    label=f"{c}: median {s['median']:.1f} %, P5 {s['p5']:.1f} % (n={v.size})")
            ax.plot([s["p5"], s["median"]], [0.05, 0.5], "o", color=colour, ms=6)
            for q in ("p5", "median"):
                ax.axvline(s[q], color=colour, ls=":" if q == "p5" else "--", lw=1.0)
        ax.set_ylim(0.0, 1.02)
        for level, label in ((0.05, "5th percentile"), (0.5, "median")):
            ax.axhline(level, color="0.5", lw=0.8, ls="-")
            # At the right end: the curves reach it only near the top.
            ax.text(ax.get_xlim()[1], level, f"{label} ", va="bottom", ha="right",
                    fontsize=8, color="0.3")
        ax.set_title(f"{NAMES[p]} (p{p})")
        ax.set_xlabel("SD reduction against passive [%]")
        ax.grid(alpha=0.3)
        ax.legend(loc="upper left", fontsize=9)
    axes[0].set_ylabel("fraction of runs ≤ x (ECDF)")
    fig.suptitle(title, fontsize=10)
    fig.tight_layout()
    directory = os.path.dirname(os.path.abspath(path))
    fd, tmp = tempfile.mkstemp(prefix=f".{os.path.basename(path)}.", suffix=".tmp", dir=directory)
    try:
        with os.fdopen(fd, "wb") as f:
            fig.savefig(f, format="png", dpi=120)
        # mkstemp makes the file private; give it the mode a plain open() would.
        umask = os.umask(0)
        os.umask(umask)
        os.chmod(tmp, 0o666 & ~umask)
        os.replace(tmp, path)
    except BaseException:
        if os.path.exists(tmp):
            os.unlink(tmp)
        raise
    finally:
        plt.close(fig)
    return path


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--n", type=int, default=None, help="draws (default 100; 4 with --quick)")
    ap.add_argument("--spans", type=int, default=None,
                    help="catenary spans (default 20; 12 with --quick)")
    ap.add_argument("--controllers", default=None,
                    help="comma-separated controllers, each designed once "
                    "(default III,II; III with --quick)")
    ap.add_argument("--out", default="study.csv", help="CSV table (default study.csv)")
    ap.add_argument("--plot", default="monte_carlo_sd_reduction.png",
                    help="distribution PNG (default monte_carlo_sd_reduction.png)")
    ap.add_argument("--quick", action="store_true",
                    help="smoke test: 4 draws on a 12-span catenary, Controller III only")
    group = ap.add_mutually_exclusive_group()
    group.add_argument("--dask", default=None, help="address of a Dask scheduler")
    group.add_argument("--ray", default=None, help="Ray cluster address, 'auto' or 'local'")
    args = ap.parse_args()
    n = args.n if args.n is not None else (4 if args.quick else 100)
    spans = args.spans if args.spans is not None else (12 if args.quick else 20)
    listed = args.controllers
    if listed is None:
        listed = "III" if args.quick else "III,II"
    controllers = [c.strip() for c in listed.split(",") if c.strip()]
    if not controllers or len(set(controllers)) != len(controllers):
        ap.error(f"--controllers {listed!r}: give distinct controllers, e.g. III,II")

    base = base_scenario(spans)
    t0 = time.perf_counter()
    gains = design_gains(base, controllers)
    draws = draw_points(base, n)
    # Every controller runs the same draws (its block of rows in the table, in draw order).
    points = [
        {**d, "control.controller": c, "control.gain": gains[c]} for c in controllers for d in draws
    ]

    executor = None
    if args.dask:
        from distributed import Client  # type: ignore[import-not-found]

        executor = Client(args.dask)
    elif args.ray:
        import ray  # type: ignore[import-not-found]

        from dpcs.study import RayExecutor

        ray.init(address=None if args.ray == "local" else args.ray)
        executor = RayExecutor(num_cpus=1)

    t1 = time.perf_counter()
    with dpcs.ProgressBar("study", unit="runs") as progress:  # a bar on a terminal only
        table = run_study(base, points, executor=executor, retries=1, progress=progress)
    t2 = time.perf_counter()
    print(f"{len(draws)} draws × {len(controllers)} controllers ({len(points)} controlled runs "
          f"and their passive baselines) in {t2 - t1:.1f} s; designs {t1 - t0:.1f} s")

    n_pant = len(base.pantographs)
    failed = [(i, failure_reason(r, n_pant)) for i, r in enumerate(table.rows)]
    failed = [(i, why) for i, why in failed if why]
    for i, why in failed:
        row = table.rows[i]
        print(f"failed: CSV row {i} (Controller {row.get('control.controller')}, "
              f"{describe_point(row, n_pant)}): {why}", file=sys.stderr)

    summary = summarise(table, controllers, n_pant)
    for c in controllers:
        for p in range(n_pant):
            s = summary[(c, p)]
            head = f"Controller {c} {NAMES[p]} (p{p})"
            if s["values"].size == 0:
                print(f"{head}: no successful runs")
                continue
            print(
                f"{head}: SD reduction median {s['median']:.3f} %, 5th percentile {s['p5']:.3f} %, "
                f"mean {s['mean']:.3f} %, min {s['min']:.3f} %, max {s['max']:.3f} % "
                f"over {s['values'].size} runs"
            )
            w = s["worst_row"]
            print(f"  worst: CSV row {w}: SD reduction {s['min']:.3f} % at "
                  f"{describe_point(table.rows[w], n_pant)}")
    print(f"failed runs: {len(failed)} of {len(table.rows)}")
    print(f"table: {table.to_csv(args.out)} ({len(table.rows)} rows, {len(failed)} failed)")
    try:
        parquet = table.to_parquet(args.out.rsplit(".", 1)[0] + ".parquet")
        print(f"parquet: {parquet}")
    except ImportError:
        pass
    title = (f"SD reduction over {n} draws: {SPEED_KMH[0]:.0f}–{SPEED_KMH[1]:.0f} km/h, "
             f"time-varying 0–30 ms delay, collectors ±{100 * COLLECTOR_BOX:.0f} % "
             f"(m1, c1, k1), {spans} spans\n● median and 5th percentile "
             f"(numpy linear interpolation); dashed/dotted lines at their values")
    print(f"plot: {plot_distribution(summary, controllers, n_pant, title, args.plot)}")
    return 1 if failed else 0


if __name__ == "__main__":
    sys.exit(main())
