"""dpcs quickstart: a double pantograph at 360 km/h on the Wuhan–Guangzhou catenary.

    pip install ".[plot]"            # from the repository root (builds the Rust extension)
    python examples/python/quickstart.py [--spans 20] [--out quickstart_boxplot.png]

Runs the passive pantographs (SSS400+, 150 m apart, statistics over the middle 8 spans), prints
the EN 50318 statistics of each and, when the closed loop is available in this build, the
controlled run and the SD reduction; saves a boxplot of the contact forces.
"""

from __future__ import annotations

import argparse
import time

import dpcs


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--spans", type=int, default=20, help="spans in the catenary model")
    ap.add_argument("--out", default="quickstart_boxplot.png", help="boxplot PNG to write")
    args = ap.parse_args()

    scenario = dpcs.Scenario(catenary=dpcs.Catenary(n_spans=args.spans), speed_kmh=360.0)
    print(scenario)
    t0 = time.perf_counter()
    sim = dpcs.Simulation(scenario)
    print(f"built {sim.n_dof} DOFs in {sim.build_s:.2f} s; running {sim.n_steps} steps …")
    passive = sim.run(progress=lambda done, total: print(f"\r  {100 * done / total:5.1f} %", end=""))
    print(f"\rpassive run: {passive.wall_s:.2f} s stepping, {time.perf_counter() - t0:.2f} s total")
    for name, m in zip(("leading ", "trailing"), passive.metrics):
        print(
            f"  {name}: mean {m.mean:6.1f} N, σ {m.std:5.2f} N, max {m.max:6.1f} N, "
            f"min {m.min:6.1f} N, uplift {m.uplift_max_mm:.1f} mm"
        )

    runs = {"passive": passive}
    closed_loop = getattr(dpcs, "ClosedLoop", None)
    if closed_loop is None:
        print(
            "controlled run: not available in this build (the closed loop is not merged into "
            "the Python bindings yet); only the passive boxplot is drawn."
        )
    else:  # pragma: no cover - exercised once the closed loop lands
        active = dpcs.Simulation(scenario, control=closed_loop.default()).run()
        runs["active"] = active
        for p, name in enumerate(("leading ", "trailing")):
            eta = dpcs.sd_reduction_pct(passive.metrics[p].std, active.metrics[p].std)
            print(f"  {name}: σ {active.metrics[p].std:5.2f} N, SD reduction {eta:5.1f} %")

    try:
        import matplotlib

        matplotlib.use("Agg")
        from dpcs import plot
    except ImportError:
        print('matplotlib not installed (pip install "dpcs[plot]"): no boxplot written')
        return
    ax = plot.contact_force_boxplot(runs)
    ax.set_title("Contact force at 360 km/h (each pantograph over the analysed spans)")
    ax.figure.tight_layout()
    ax.figure.savefig(args.out, dpi=120)
    print(f"wrote {args.out}")


if __name__ == "__main__":
    main()
