"""dpcs quickstart: passive and controlled double pantograph at 360 km/h.

    pip install ".[plot]"            # from the repository root (builds the Rust extension)
    python examples/python/quickstart.py [--spans 20] [--controller III] [--no-feedforward]
                                         [--out quickstart_boxplot.png]

Two SSS400+ pantographs 150 m apart on the Wuhan–Guangzhou catenary (statistics over the middle
8 spans, each pantograph over its own passage). The passive run, then the same scenario with a
``control`` section: an LMI-designed H∞ controller per pantograph (III: robust to an unknown
actuator delay in 0–30 ms, the seed's time-varying delay u(t − τ(t)) redrawn every control step),
|u| ≤ 100 N, a robust estimator fed by noisy sensors with 10 % packet loss, and on top of it the
position-indexed learning feedforward (``--no-feedforward`` leaves it out). Prints the EN 50318
statistics and the SD reduction of each pantograph and saves a boxplot of the contact forces.
The design takes seconds to a minute; ``--controller I`` (no delay in design or actuator) is the
fastest.
"""

from __future__ import annotations

import argparse
import time

import dpcs

NAMES = ("leading ", "trailing")


def report(label: str, result: dpcs.SimulationResult) -> None:
    print(f"{label}: {result.steps} steps, {result.wall_s:.1f} s stepping")
    for name, m in zip(NAMES, result.metrics):
        print(
            f"  {name}: mean {m.mean:6.1f} N, σ {m.std:5.2f} N, max {m.max:6.1f} N, "
            f"min {m.min:6.1f} N, uplift {m.uplift_max_mm:.1f} mm"
        )


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--spans", type=int, default=20, help="spans in the catenary model")
    ap.add_argument("--controller", choices=("I", "II", "III"), default="III")
    ap.add_argument(
        "--no-feedforward", action="store_true", help="the feedback controller alone"
    )
    ap.add_argument("--out", default="quickstart_boxplot.png", help="boxplot PNG to write")
    args = ap.parse_args()

    passive_scenario = dpcs.Scenario(catenary=dpcs.Catenary(n_spans=args.spans), speed_kmh=360)
    delay = {
        "III": {"kind": "time_varying", "min_ms": 0, "max_ms": 30},
        "II": {"kind": "fixed", "ms": 30},
        "I": {"kind": "none"},
    }[args.controller]
    feedforward = None if args.no_feedforward else {}  # {}: the feedforward at its defaults
    control = dpcs.Control(controller=args.controller, delay=delay, feedforward=feedforward)
    label = args.controller + ("" if args.no_feedforward else "+FF")
    active_scenario = passive_scenario.controlled(control)
    print(active_scenario)

    sim = dpcs.Simulation(passive_scenario)
    print(f"built {sim.n_dof} DOFs in {sim.build_s:.2f} s")
    passive = sim.run(progress=True)  # a bar on a terminal (tqdm's if installed)
    report("passive", passive)

    t0 = time.perf_counter()
    sim = dpcs.Simulation(active_scenario)  # designs the controller (GIL released)
    print(f"controller {label} designed and loop built in {time.perf_counter() - t0:.1f} s")
    active = sim.run(progress=True)
    report(f"controlled ({label})", active)
    for p, (name, loop) in enumerate(zip(NAMES, active.control["pantographs"])):
        eta = dpcs.sd_reduction_pct(passive.metrics[p].std, active.metrics[p].std)
        gamma = loop["design"]["gamma"]
        print(
            f"  {name}: SD reduction {eta:5.1f} %  (γ = {gamma if gamma is None else f'{gamma:.3g}'}, |u|max "
            f"{loop['u_max_abs_n']:5.1f} N, {loop['saturated_commands']} of "
            f"{loop['commands']} commands saturated)"
        )
    for w in active.control["warnings"]:
        print(f"  warning: {w}")

    try:
        import matplotlib

        matplotlib.use("Agg")
        from dpcs import plot
    except ImportError:
        print('matplotlib not installed (pip install "dpcs[plot]"): no boxplot written')
        return
    ax = plot.contact_force_boxplot({"passive": passive, f"controller {label}": active})
    ax.set_title("Contact force at 360 km/h (each pantograph over the analysed spans)")
    ax.figure.tight_layout()
    ax.figure.savefig(args.out, dpi=120)
    print(f"wrote {args.out}")


if __name__ == "__main__":
    main()
