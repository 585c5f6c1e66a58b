"""The seed paper's figures from one script: contact-force traces, boxplots per strategy,
control force against its bound, and an SD-reduction-versus-delay sweep.

    python examples/python/paper_figures.py [--out /tmp/dpcs-figures] [--quick]

Two SSS400+ pantographs 150 m apart on the Wuhan–Guangzhou catenary, statistics and plots over
each pantograph's passage of the middle 8 spans. Strategies as in the seed: "No" passive, "C1"
Controller I (designed without delay), "C2" Controller II (designed for the fixed delay), "C3"
Controller III (designed for the delay range), each with the robust estimator on noisy sensors
with 10 % packet loss and |u| ≤ 100 N.

Figures (PNG, in ``--out``):

- ``fixed_delay_traces_360kmh.png`` — contact force of the LP and TP at 360 km/h with a fixed
  30 ms actuator delay: No, C1, C2 (the seed's Figure 7);
- ``fixed_delay_boxplots.png`` — boxplots No/C1/C2 per pantograph at 360 and 340 km/h (Figure 8);
- ``fixed_delay_control_force.png`` — C2's applied control force with the ±100 N bound (Figure 9);
- ``varying_delay_traces_340kmh.png``, ``varying_delay_boxplots.png``,
  ``varying_delay_control_force.png`` — the same for a delay redrawn in 0–30 ms at every control
  step (``time_varying``, the seed's transport delay) with C1 and C3 (Figures 10–12);
- ``delay_sweep.png`` — SD reduction of each pantograph at 360 km/h against a fixed actuator
  delay: Controller II designed for each delay (I at 0 ms) against Controller I's gain.

Contact forces are plotted and boxed after the EN 50318 20 Hz zero-phase low-pass (as the seed
plots them); the control force is the applied actuator force, unfiltered. Each gain is designed
once per controller and delay (a design does not depend on speed) and then given to the runs as
``control.gain``; designs run on two threads, the runs through :func:`dpcs.run_many`.

``--quick`` (the smoke test): a 12-span catenary with 4 analysed spans, 360 km/h only, no C3
case, sweep at 0 and 30 ms — every fixed-delay figure and the sweep in about half a minute.
The full run designs six controllers and takes a few minutes on two cores.
"""

from __future__ import annotations

import argparse
import json
import sys
import time
from concurrent.futures import ThreadPoolExecutor
from pathlib import Path
from typing import Any, Dict, List, Optional, Sequence, Tuple

import numpy as np

import dpcs

PANTOGRAPHS = ("LP", "TP")
LONG_NAMES = ("leading pantograph (LP)", "trailing pantograph (TP)")
COLOURS = {"No": "0.45", "C1": "tab:blue", "C2": "tab:red", "C3": "tab:red"}
STRATEGY = {"No": "passive", "C1": "Controller I", "C2": "Controller II", "C3": "Controller III"}
U_MAX_N = 100.0

# A design key: (controller, delay dict of the actuator the design is for).
DesignKey = Tuple[str, str]


def _delay_key(delay: Dict[str, Any]) -> str:
    return json.dumps(delay, sort_keys=True)


class Figures:
    """Designs, runs and caches what the figures need."""

    def __init__(self, base: dpcs.Scenario) -> None:
        self.base = base
        self.gains: Dict[DesignKey, List[float]] = {}
        self.results: Dict[Tuple[str, str, float], dpcs.SimulationResult] = {}

    def scenario(
        self, controller: Optional[str], delay: Dict[str, Any], speed_kmh: float,
        design_delay: Optional[Dict[str, Any]] = None,
    ) -> dpcs.Scenario:
        """The base at ``speed_kmh``, passive (``controller=None``) or with ``controller``
        against an actuator with ``delay``; the gain designed for ``design_delay`` (default
        ``delay``) is filled in if already designed."""
        s = self.base.replace(speed_kmh=speed_kmh)
        if controller is None:
            return s
        dd = delay if design_delay is None else design_delay
        gain = self.gains.get((controller, _delay_key(dd)))
        kw: Dict[str, Any] = {}
        if dd is not delay:
            # The design range is the design delay's, not the actuator's.
            if dd["kind"] == "fixed":
                kw["design_delay_ms"] = dd["ms"]
            elif dd["kind"] != "none":
                kw["design_delay_min_ms"], kw["design_delay_ms"] = dd["min_ms"], dd["max_ms"]
        control = dpcs.Control(controller=controller, delay=delay, u_max_n=U_MAX_N, gain=gain, **kw)
        return s.controlled(control)

    def design(self, wanted: Sequence[DesignKey]) -> None:
        """Designs every (controller, delay) not designed yet, two at a time (the LMI
        synthesis releases the GIL)."""
        todo = [k for k in dict.fromkeys(wanted) if k not in self.gains]

        def one(key: DesignKey) -> Tuple[DesignKey, List[float], float]:
            controller, delay = key[0], json.loads(key[1])
            t0 = time.perf_counter()
            sim = dpcs.Simulation(self.scenario(controller, delay, self.base.speed_kmh))
            report = sim.result().control
            assert report is not None
            designs = [p["design"] for p in report["pantographs"]]
            # Both pantographs are SSS400+ on one catenary: one gain serves both.
            if designs[0]["gain"] != designs[1]["gain"]:
                raise RuntimeError(f"{key}: the two pantographs got different gains")
            return key, designs[0]["gain"], time.perf_counter() - t0

        with ThreadPoolExecutor(max_workers=2) as pool:
            for key, gain, secs in pool.map(one, todo):
                self.gains[key] = gain
                print(f"  designed {key[0]} for delay {key[1]} in {secs:.1f} s", flush=True)

    def run(self, wanted: Sequence[Tuple[Optional[str], Dict[str, Any], float, Optional[Dict[str, Any]]]]) -> None:
        """Runs every (controller, delay, speed, design delay) not run yet, on Rust threads."""
        keyed = {}
        for controller, delay, speed, dd in wanted:
            key = (str(controller), _delay_key(delay) + "|" + _delay_key(dd or delay), speed)
            if key not in self.results:
                keyed[key] = self.scenario(controller, delay, speed, dd)
        if not keyed:
            return
        t0 = time.perf_counter()
        for key, res in zip(keyed, dpcs.run_many(list(keyed.values()))):
            self.results[key] = res
        print(f"  ran {len(keyed)} passages in {time.perf_counter() - t0:.1f} s", flush=True)

    def get(
        self, controller: Optional[str], delay: Dict[str, Any], speed: float,
        design_delay: Optional[Dict[str, Any]] = None,
    ) -> dpcs.SimulationResult:
        key = (str(controller), _delay_key(delay) + "|" + _delay_key(design_delay or delay), speed)
        return self.results[key]


def filtered(result: dpcs.SimulationResult, p: int) -> Tuple[np.ndarray, np.ndarray]:
    """Position [m] and the 20 Hz low-passed contact force [N] of pantograph ``p`` over its
    passage of the analysed section (filtered over the whole record, then cut, as EN 50318)."""
    f = dpcs.low_pass(result.contact_force[p], result.sample_rate_hz)
    w = result.window(p)
    return result.x[p, w], f[w]


def traces_figure(
    runs: Dict[str, dpcs.SimulationResult], title: str, path: Path
) -> Path:
    import matplotlib.pyplot as plt

    fig, axes = plt.subplots(2, 1, figsize=(9, 6), sharex=False)
    for p, ax in enumerate(axes):
        for name, res in runs.items():
            x, f = filtered(res, p)
            ax.plot(x, f, color=COLOURS[name], lw=1.0 if name == "No" else 1.2,
                    label=f"{name}: {STRATEGY[name]}, σ = {res.metrics[p].std:.1f} N")
        ax.set_title(f"({'ab'[p]}) {LONG_NAMES[p]}", loc="left", fontsize=10)
        ax.set_xlabel("position of the pantograph [m]")
        ax.set_ylabel("contact force [N]")
        ax.grid(True, alpha=0.3)
        ax.legend(fontsize=8, ncol=len(runs), loc="lower right", bbox_to_anchor=(1.0, 1.0),
                  frameon=False)
    fig.suptitle(title, fontsize=11)
    fig.tight_layout()
    fig.savefig(path, dpi=120)
    plt.close(fig)
    return path


def boxplot_figure(
    by_speed: Dict[float, Dict[str, dpcs.SimulationResult]], title: str, path: Path
) -> Path:
    import matplotlib.pyplot as plt
    from dpcs import plot

    fig, axes = plt.subplots(1, len(by_speed), figsize=(5.5 * len(by_speed), 4.2), squeeze=False)
    for k, (ax, (speed, runs)) in enumerate(zip(axes[0], by_speed.items())):
        data = {}
        for p, tag in enumerate(PANTOGRAPHS):
            for name, res in runs.items():
                data[f"{name}_{tag}"] = filtered(res, p)[1]
        plot.boxplot(data, ax=ax)
        ax.set_title(f"({'ab'[k]}) {speed:.0f} km/h", loc="left", fontsize=10)
        ax.tick_params(axis="x", labelsize=8)
    fig.suptitle(title, fontsize=11)
    fig.tight_layout()
    fig.savefig(path, dpi=120)
    plt.close(fig)
    return path


def control_force_figure(
    by_speed: Dict[float, dpcs.SimulationResult], name: str, title: str, path: Path
) -> Path:
    import matplotlib.pyplot as plt

    fig, axes = plt.subplots(len(by_speed), 1, figsize=(9, 3.0 * len(by_speed)), squeeze=False)
    for k, (ax, (speed, res)) in enumerate(zip(axes[:, 0], by_speed.items())):
        for p, tag in enumerate(PANTOGRAPHS):
            w = res.window(p)
            u = res.control_force[p, w]
            ax.plot(res.x[p, w], u, lw=0.8, label=f"{tag} (|u|max = {np.max(np.abs(u)):.0f} N)")
        for bound in (U_MAX_N, -U_MAX_N):
            ax.axhline(bound, color="k", ls="--", lw=1.0)
        ax.text(1.0, U_MAX_N, " +100 N", transform=ax.get_yaxis_transform(), va="center", fontsize=8)
        ax.text(1.0, -U_MAX_N, " −100 N", transform=ax.get_yaxis_transform(), va="center", fontsize=8)
        ax.set_ylim(-1.25 * U_MAX_N, 1.25 * U_MAX_N)
        ax.set_title(f"({'ab'[k]}) {name} at {speed:.0f} km/h", loc="left", fontsize=10)
        ax.set_xlabel("position of the pantograph [m]")
        ax.set_ylabel("control force [N]")
        ax.grid(True, alpha=0.3)
        ax.legend(fontsize=8, ncol=2, loc="lower right", bbox_to_anchor=(1.0, 1.0), frameon=False)
    fig.suptitle(title, fontsize=11)
    fig.tight_layout()
    fig.savefig(path, dpi=120)
    plt.close(fig)
    return path


def sweep_figure(
    delays_ms: Sequence[float], curves: Dict[str, np.ndarray], title: str, path: Path
) -> Path:
    """``curves[label]`` has shape (pantographs, delays): SD reduction [%]. One panel per curve,
    each on its own scale (a gain that destabilises under delay would flatten the others)."""
    import matplotlib.pyplot as plt

    fig, axes = plt.subplots(1, len(curves), figsize=(5.5 * len(curves), 4.2), squeeze=False)
    styles = {"LP": "-o", "TP": "--s"}
    for k, (ax, (label, red), colour) in enumerate(
        zip(axes[0], curves.items(), ("tab:red", "tab:blue"))
    ):
        for p, tag in enumerate(PANTOGRAPHS):
            ax.plot(delays_ms, red[p], styles[tag], color=colour, label=tag)
        ax.axhline(0.0, color="k", lw=0.8)
        ax.set_xlabel("actuator delay [ms]")
        ax.set_ylabel("SD reduction of the contact force [%]")
        ax.set_xticks(list(delays_ms))
        ax.grid(True, alpha=0.3)
        ax.legend(fontsize=8)
        ax.set_title(f"({'ab'[k]}) {label}", loc="left", fontsize=10)
    fig.suptitle(title, fontsize=11)
    fig.tight_layout()
    fig.savefig(path, dpi=120)
    plt.close(fig)
    return path


def sd_reductions(passive: dpcs.SimulationResult, active: dpcs.SimulationResult) -> List[float]:
    """SD reduction of each pantograph [%] (EN 50318 σ of the filtered force)."""
    return [
        dpcs.sd_reduction_pct(p.std, a.std) for p, a in zip(passive.metrics, active.metrics)
    ]


def u_max_abs(result: dpcs.SimulationResult) -> List[float]:
    """Largest applied |u| of each pantograph over the whole run [N]."""
    return [float(np.max(np.abs(u))) for u in result.control_force]


def _rounded(value: Any) -> Any:
    if isinstance(value, dict):
        return {k: _rounded(v) for k, v in value.items()}
    if isinstance(value, list):
        return [_rounded(v) for v in value]
    return round(value, 1)


def make_figures(out: Path, quick: bool) -> Tuple[List[Path], Dict[str, Any]]:
    """Designs, runs and writes every figure into ``out``; returns the PNGs written and the
    summary (SD reductions per pantograph [%] and |u|max [N] per case)."""
    import matplotlib

    matplotlib.use("Agg")
    out.mkdir(parents=True, exist_ok=True)

    if quick:
        base = dpcs.Scenario(catenary=dpcs.Catenary(n_spans=12), passage=dpcs.Passage(analysed_spans=4))
        speeds = [360.0]
        sweep_ms = [0.0, 30.0]
    else:
        base = dpcs.Scenario(passage=dpcs.Passage(analysed_spans=8))
        speeds = [360.0, 340.0]
        sweep_ms = [0.0, 10.0, 20.0, 30.0, 40.0]
    figs = Figures(base)
    none = {"kind": "none"}
    fixed30 = {"kind": "fixed", "ms": 30.0}
    varying = {"kind": "time_varying", "min_ms": 0.0, "max_ms": 30.0}

    def fixed(ms: float) -> Dict[str, Any]:
        return none if ms == 0.0 else {"kind": "fixed", "ms": ms}

    # The sweep: II designed for each delay (I at 0 ms, where II is I) against I's gain.
    sweep_designs = [("I", _delay_key(none))] + [
        ("II", _delay_key(fixed(ms))) for ms in sweep_ms if ms > 0
    ]
    designs = [("I", _delay_key(none)), ("II", _delay_key(fixed30))] + sweep_designs
    if not quick:
        designs.append(("III", _delay_key(varying)))
    print(f"designing {len(dict.fromkeys(designs))} controllers …", flush=True)
    figs.design(designs)

    runs: List[Tuple[Optional[str], Dict[str, Any], float, Optional[Dict[str, Any]]]] = []
    for v in speeds:
        runs += [(None, none, v, None), ("I", fixed30, v, none), ("II", fixed30, v, None)]
        if not quick:
            runs += [("I", varying, v, none), ("III", varying, v, None)]
    for ms in sweep_ms:
        d = fixed(ms)
        runs += [("I", d, 360.0, none), ("I" if ms == 0 else "II", d, 360.0, None)]
    print(f"running {len(runs)} passages …", flush=True)
    figs.run(runs)

    written: List[Path] = []
    v0 = speeds[0]
    fixed_runs = {
        v: {
            "No": figs.get(None, none, v),
            "C1": figs.get("I", fixed30, v, none),
            "C2": figs.get("II", fixed30, v),
        }
        for v in speeds
    }
    written.append(traces_figure(
        fixed_runs[v0],
        f"Contact force at {v0:.0f} km/h, fixed actuator delay 30 ms (20 Hz low-pass)",
        out / f"fixed_delay_traces_{v0:.0f}kmh.png",
    ))
    written.append(boxplot_figure(
        fixed_runs, "Contact force, fixed actuator delay 30 ms (20 Hz low-pass)",
        out / "fixed_delay_boxplots.png",
    ))
    written.append(control_force_figure(
        {v: r["C2"] for v, r in fixed_runs.items()}, "C2",
        "Control force of Controller II, fixed actuator delay 30 ms",
        out / "fixed_delay_control_force.png",
    ))
    summary: Dict[str, Any] = {
        "fixed_30ms": {}, "time_varying_0_30ms": {}, "delay_sweep_360kmh": {}, "u_max_abs_n": {}
    }
    for v, r in fixed_runs.items():
        summary["fixed_30ms"][f"{v:.0f}"] = {
            name: sd_reductions(r["No"], r[name]) for name in ("C1", "C2")
        }
        summary["u_max_abs_n"][f"C2 {v:.0f}"] = u_max_abs(r["C2"])

    if not quick:
        vv = speeds[1]
        varying_runs = {
            v: {
                "No": figs.get(None, none, v),
                "C1": figs.get("I", varying, v, none),
                "C3": figs.get("III", varying, v),
            }
            for v in speeds
        }
        written.append(traces_figure(
            varying_runs[vv],
            f"Contact force at {vv:.0f} km/h, actuator delay redrawn in 0–30 ms per step "
            "(20 Hz low-pass)",
            out / f"varying_delay_traces_{vv:.0f}kmh.png",
        ))
        written.append(boxplot_figure(
            varying_runs, "Contact force, actuator delay redrawn in 0–30 ms per step "
            "(20 Hz low-pass)", out / "varying_delay_boxplots.png",
        ))
        written.append(control_force_figure(
            {v: r["C3"] for v, r in varying_runs.items()}, "C3",
            "Control force of Controller III, actuator delay redrawn in 0–30 ms per step",
            out / "varying_delay_control_force.png",
        ))
        for v, r in varying_runs.items():
            summary["time_varying_0_30ms"][f"{v:.0f}"] = {
                name: sd_reductions(r["No"], r[name]) for name in ("C1", "C3")
            }
            summary["u_max_abs_n"][f"C3 {v:.0f}"] = u_max_abs(r["C3"])

    passive360 = figs.get(None, none, 360.0)
    curves = {
        "II designed for the delay (I at 0 ms)": np.array([
            sd_reductions(passive360, figs.get("I" if ms == 0 else "II", fixed(ms), 360.0))
            for ms in sweep_ms
        ]).T,
        "I (designed without delay)": np.array([
            sd_reductions(passive360, figs.get("I", fixed(ms), 360.0, none)) for ms in sweep_ms
        ]).T,
    }
    for label, red in curves.items():
        summary["delay_sweep_360kmh"][label] = {
            f"{ms:.0f}": [float(x) for x in red[:, k]] for k, ms in enumerate(sweep_ms)
        }
    written.append(sweep_figure(
        sweep_ms, curves, "SD reduction against a fixed actuator delay at 360 km/h",
        out / "delay_sweep.png",
    ))

    return written, summary


def main(argv: Optional[Sequence[str]] = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--out", default="/tmp/dpcs-figures", help="directory for the PNGs")
    ap.add_argument("--quick", action="store_true", help="short passages, one speed, no C3 case")
    args = ap.parse_args(argv)
    start = time.perf_counter()
    written, summary = make_figures(Path(args.out), args.quick)
    print("SD reduction [%] per pantograph (LP, TP), |u|max [N] per pantograph:")
    print(json.dumps(_rounded(summary), indent=1))
    for path in written:
        print(f"wrote {path}")
    print(f"{len(written)} figures in {time.perf_counter() - start:.1f} s")
    return 0


if __name__ == "__main__":
    sys.exit(main())
