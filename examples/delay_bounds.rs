//! Jensen vs Wirtinger delay LMIs (dpcs-lmi `DelayBound`) for Controllers II and III on the
//! SSS400+ control-oriented plant: feasibility, γ, the frequency check and the synthesis wall time,
//! for the nominal collector and two collector boxes (errata 7).
//!
//! ```text
//! cargo run --release --example delay_bounds                       # the whole table
//! cargo run --release --example delay_bounds -- --bound wirtinger --box seed --delays 40 --json
//! ```
//!
//! Options: `--bound jensen|wirtinger|both` (default both), `--box nominal|5pct|seed|all`
//! (default all), `--delays 30,40` (ms, default 30,40), `--controllers II,III` (default both),
//! `--eps 10,30,3,1,0.3` and `--refine 2` (II's ε grid in T0 units, tried in that order, and its
//! refinements),
//! `--json`.
//!
//! Plant: §A.4 (dpcs-core `control::plant`), `PantographParams::sss400plus()` (m1 = 6 kg,
//! c1 = 10 N·s/m, k1 = 1e4 N/m), weights qF = 1, qξ = 30, qu = 0.1, stiffness polytope
//! k ∈ [2728, 3800] N/m (the FEM catenary's static stiffness ± 5 %, as measured on the default line),
//! |u| ≤ 100 N with ρ = 1000. Boxes (`box_vertices`, 16 vertices with k):
//! * `5pct`: ±5 % on 1/m1, c1, k1;
//! * `seed`: the smallest symmetric box holding the seed's examples II and III
//!   (m1 5.80/6.25 kg, c1 9.81/10.27 N·s/m, k1 10368.02/9898.33 N/m around 6, 10, 10000):
//!   r_m1 = 0.25/6, r_c1 = 0.027, r_k1 = 0.036802.
//!
//! Design settings as `dpcs::design` (§A.6 scaling, rel_tol 1e-3, γ ≤ 300) with the ε grid
//! {10, 30, 3, 1, 0.3} (T0 = 10 ms units; the likely-best ε first, so that each later one costs one
//! solve when it is not better: 15 solves for II at 40 ms on the seed box instead of 28 in
//! increasing order) + 2 refinements for II; III on [0, h] takes II's ε and starts
//! its γ bracket at II's γ (errata 8). The frequency check (`verify`) sweeps constant delays over the
//! design range at every vertex; `peak/γ` ≤ 1 is necessary for the certificate.

use dpcs::design::{design_scaling, polytopic_plant};
use dpcs_core::control::plant::{box_vertices, stiffness_vertices, OutputWeights, UncertaintyBox};
use dpcs_core::pantograph::PantographParams;
use dpcs_lmi::synth::{
    synthesise, verify, Controller, DelayBound, EpsSearch, ForceLimit, PolytopicPlant, Synthesis,
    SynthesisSettings, VerifySettings,
};
use serde_json::{json, Value};

const K_RANGE: [f64; 2] = [2728.0, 3800.0];
const U_MAX: f64 = 100.0;
const RHO: f64 = 1000.0;

fn arg(name: &str) -> Option<String> {
    let args: Vec<String> = std::env::args().collect();
    args.iter()
        .position(|a| a == name)
        .and_then(|i| args.get(i + 1).cloned())
}

fn plant_for(
    params: &PantographParams,
    uncertainty: Option<&UncertaintyBox>,
) -> Result<PolytopicPlant, Box<dyn std::error::Error>> {
    let w = OutputWeights::default();
    let vertices = match uncertainty {
        None => stiffness_vertices(params, K_RANGE[0], K_RANGE[1], &w)?,
        Some(b) => box_vertices(params, K_RANGE[0], K_RANGE[1], b, &w)?,
    };
    Ok(polytopic_plant(&vertices)?)
}

fn main() -> Result<(), Box<dyn std::error::Error>> {
    let as_json = std::env::args().any(|a| a == "--json");
    let bounds: Vec<DelayBound> = match arg("--bound").as_deref().unwrap_or("both") {
        "jensen" => vec![DelayBound::Jensen],
        "wirtinger" => vec![DelayBound::Wirtinger],
        "both" => vec![DelayBound::Jensen, DelayBound::Wirtinger],
        other => return Err(format!("--bound: unknown value {other:?}").into()),
    };
    let boxes_all = [
        ("nominal", None),
        ("5pct", Some(UncertaintyBox::default())),
        (
            "seed",
            Some(UncertaintyBox {
                m1: 0.25 / 6.0,
                c1: 0.027,
                k1: 0.036802,
            }),
        ),
    ];
    let box_sel = arg("--box").unwrap_or_else(|| "all".into());
    let boxes: Vec<_> = boxes_all
        .iter()
        .filter(|(name, _)| box_sel == "all" || box_sel == *name)
        .collect();
    if boxes.is_empty() {
        return Err(format!("--box: unknown value {box_sel:?}").into());
    }
    let delays: Vec<f64> = arg("--delays")
        .unwrap_or_else(|| "30,40".into())
        .split(',')
        .map(|s| s.trim().parse::<f64>().map(|ms| ms * 1e-3))
        .collect::<Result<_, _>>()
        .map_err(|e| format!("--delays: {e}"))?;
    if let Some(d) = delays.iter().find(|d| !(**d > 0.0 && d.is_finite())) {
        return Err(format!("--delays: {} ms is not a positive delay", d * 1e3).into());
    }
    let ctrl_sel = arg("--controllers").unwrap_or_else(|| "II,III".into());
    let want = |label: &str| ctrl_sel.split(',').any(|c| c.trim() == label);

    let eps_grid: Vec<f64> = arg("--eps")
        .unwrap_or_else(|| "10,30,3,1,0.3".into())
        .split(',')
        .map(|s| s.trim().parse::<f64>())
        .collect::<Result<_, _>>()
        .map_err(|e| format!("--eps: {e}"))?;
    let refine: usize = arg("--refine")
        .unwrap_or_else(|| "2".into())
        .parse()
        .map_err(|e| format!("--refine: {e}"))?;

    let params = PantographParams::sss400plus();
    let base = SynthesisSettings {
        scaling: design_scaling(U_MAX),
        eps: EpsSearch::Grid {
            values: eps_grid,
            refine,
        },
        rel_tol: 1e-3,
        gamma_max: 300.0,
        ..Default::default()
    };
    let force = ForceLimit {
        u_max: vec![U_MAX],
        rho: RHO,
    };
    let mut rows = Vec::new();
    for (box_name, uncertainty) in &boxes {
        let plant = plant_for(&params, uncertainty.as_ref())?;
        for &h in &delays {
            for &bound in &bounds {
                let mut ii: Option<Synthesis> = None;
                for controller in [
                    Controller::ConstantDelay { h },
                    Controller::IntervalDelay { h1: 0.0, h2: h },
                ] {
                    if !want(controller.label()) {
                        continue;
                    }
                    let mut settings = SynthesisSettings {
                        delay_bound: bound,
                        ..base.clone()
                    };
                    // III on [0, h] takes II's ε (as `dpcs::design` does) and γ as its first
                    // bracket (errata 8: the constant delay τ = h is its binding case).
                    if let (Controller::IntervalDelay { .. }, Some(ii)) = (controller, &ii) {
                        settings = settings.seeded_by_constant_delay(ii);
                    }
                    let s = synthesise(&plant, controller, Some(&force), &settings)?;
                    let check = match (&s.gain, s.gamma) {
                        (Some(k), Some(g)) => {
                            let v = verify(
                                &plant,
                                k,
                                g,
                                controller.delay_range(),
                                s.energy_bound,
                                Some(&[U_MAX]),
                                &VerifySettings::default(),
                            );
                            let abscissa = v
                                .spectral_abscissa
                                .iter()
                                .copied()
                                .fold(f64::NEG_INFINITY, f64::max);
                            Some((v.peak_max, v.peak_below_gamma, abscissa))
                        }
                        _ => None,
                    };
                    let row = json!({
                        "box": box_name,
                        "vertices": plant.n_vertices(),
                        "controller": controller.label(),
                        "delay_ms": controller.delay_range().map(|d| d * 1e3),
                        "bound": format!("{bound:?}"),
                        "status": format!("{:?}", s.status),
                        "gamma": s.gamma,
                        "eps": s.eps,
                        "K": s.gain.as_ref().map(|k| k.iter().copied().collect::<Vec<_>>()),
                        "peak": check.map(|c| c.0),
                        "peak_over_gamma": check.and_then(|c| s.gamma.map(|g| c.0 / g)),
                        "peak_below_gamma": check.map(|c| c.1),
                        "max_spectral_abscissa": check.map(|c| c.2),
                        "wall_s": s.stats.wall_time_s,
                        "solves": s.stats.solves,
                        "unknown_solves": s.stats.unknown,
                    });
                    if !as_json {
                        print_row(&row);
                    }
                    rows.push(row);
                    if matches!(controller, Controller::ConstantDelay { .. }) {
                        ii = Some(s);
                    }
                }
            }
        }
    }
    if as_json {
        println!(
            "{}",
            json!({
                "k_range_N_per_m": K_RANGE,
                "u_max_N": U_MAX,
                "rho": RHO,
                "rows": rows,
            })
        );
    }
    Ok(())
}

fn print_row(r: &Value) {
    let f = |v: &Value, p: usize| v.as_f64().map_or("-".into(), |x| format!("{x:.p$}"));
    println!(
        "{:<8} {:>2} v  {:<3} {:>4} ms  {:<9} {:<10} γ {:>8}  ε {:>7}  peak/γ {:>6}  abscissa {:>8}  {:>7} s  ({} solves, {} unknown)",
        r["box"].as_str().unwrap_or("?"),
        r["vertices"],
        r["controller"].as_str().unwrap_or("?"),
        f(&r["delay_ms"][1], 0),
        r["bound"].as_str().unwrap_or("?"),
        r["status"].as_str().unwrap_or("?"),
        f(&r["gamma"], 4),
        f(&r["eps"], 3),
        f(&r["peak_over_gamma"], 3),
        f(&r["max_spectral_abscissa"], 2),
        f(&r["wall_s"], 1),
        r["solves"],
        r["unknown_solves"],
    );
}
