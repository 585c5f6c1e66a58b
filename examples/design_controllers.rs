//! Designs Controllers I, II and III for the SSS400+ control-oriented plant and prints them.
//!
//! ```text
//! cargo run --release --example design_controllers            # human-readable summary
//! cargo run --release --example design_controllers -- --json  # machine-readable (schema below)
//! # options: --method auto|bisection|direct (γ search, default auto), --threads N (threads of
//! # the ε trials on either path, default 1, 0 = all cores; the result does not depend on it),
//! # --no-chordal (Clarabel without chordal decomposition: b updated in place)
//! ```
//!
//! Plant: §A.4 of `control-estimation.md` (dpcs-core `control::plant`), collector of
//! `PantographParams::sss400plus()` (m1 = 6 kg, c1 = 10 N·s/m, k1 = 1e4 N/m), weights
//! qF = 1, qξ = 30, qu = 0.1, polytope over the catenary stiffness k ∈ [3000, 5000] N/m.
//! **That k range is a placeholder** (errata 6: ≈ the static stiffness range of a 50 m stitched
//! span at 30 kN) until the FEM catenary's static stiffness provides k_min/k_max.
//! Force bound |u| ≤ 100 N with ρ = 1000 (scaled units, §A.6 scaling: T = diag(1e-3, 0.1, 1e-3,
//! 0.1, 1e-3, 0.1, 1), su = 100 N, sw = 10 N, T0 = 10 ms).
//!
//! JSON: `{"plant":{"A":[…],"B1":[…],"C1":[…],"B2":…,"D11":…,"D12":…},"controllers":[{"kind","gamma",
//! "K","delay_s","eps","lmi_max_eig","verify","solve_s",…}]}`, matrices as row-major nested lists in
//! SI units; `A`, `B1`, `C1` list one matrix per vertex (k_min first).

use dpcs::design::{design_scaling, polytopic_plant};
use dpcs_core::control::plant::{stiffness_vertices, OutputWeights};
use dpcs_core::pantograph::PantographParams;
use dpcs_lmi::synth::{
    synthesise, verify, Controller, EpsSearch, ForceLimit, GammaMethod, PolytopicPlant, Synthesis,
    SynthesisSettings, VerifySettings,
};
use dpcs_lmi::SolveSettings;
use nalgebra::DMatrix;
use serde_json::{json, Value};

/// Catenary stiffness range [N/m] (placeholder, see the module docs).
const K_RANGE: [f64; 2] = [3000.0, 5000.0];
/// Actuator force bound [N].
const U_MAX: f64 = 100.0;
/// The ε grid (units of T0), in the order tried.
const EPS_GRID: [f64; 4] = [10.0, 30.0, 3.0, 1.0];
/// ρ of the energy-to-peak constraint (scaled units).
const RHO: f64 = 1000.0;

fn rows(m: &DMatrix<f64>) -> Value {
    Value::Array(
        (0..m.nrows())
            .map(|i| Value::Array((0..m.ncols()).map(|j| json!(m[(i, j)])).collect()))
            .collect(),
    )
}

fn controller_json(s: &Synthesis, plant: &PolytopicPlant) -> Value {
    let delay = s.controller.delay_range();
    let lmi: serde_json::Map<String, Value> = s
        .lmi_checks
        .iter()
        .map(|c| (c.name.clone(), json!(c.max_eig)))
        .collect();
    let verification = match (&s.gain, s.gamma) {
        (Some(k), Some(gamma)) => {
            let v = verify(
                plant,
                k,
                gamma,
                delay,
                s.energy_bound,
                Some(&[U_MAX]),
                &VerifySettings::default(),
            );
            serde_json::to_value(&v).unwrap_or(Value::Null)
        }
        _ => Value::Null,
    };
    json!({
        "kind": s.controller.label(),
        "status": format!("{:?}", s.status),
        "gamma": s.gamma,
        "gamma_scaled": s.gamma_scaled,
        "K": s.gain.as_ref().map(rows),
        "delay_s": delay,
        "eps": s.eps,
        "margin": s.margin,
        "lmi_max_eig": lmi,
        "energy_bound_N2s": s.energy_bound,
        "verify": verification,
        "solve_s": s.stats.wall_time_s,
        "conic_solves": s.stats.solves,
        "path": s.path,
        "stats": s.stats,
    })
}

fn main() -> Result<(), Box<dyn std::error::Error>> {
    let args: Vec<String> = std::env::args().collect();
    let as_json = args.iter().any(|a| a == "--json");
    let value_of = |flag: &str| {
        args.iter()
            .position(|a| a == flag)
            .and_then(|i| args.get(i + 1))
            .cloned()
    };
    let method = match value_of("--method").as_deref() {
        None | Some("auto") => GammaMethod::Auto,
        Some("bisection") => GammaMethod::Bisection,
        Some("direct") => GammaMethod::Direct,
        Some(other) => {
            return Err(format!("--method {other}: expected auto, direct or bisection").into())
        }
    };
    let threads: usize = match value_of("--threads") {
        None => 1,
        Some(t) => t
            .parse()
            .map_err(|_| format!("--threads {t}: expected a count"))?,
    };
    let params = PantographParams::sss400plus();
    let vertices = stiffness_vertices(&params, K_RANGE[0], K_RANGE[1], &OutputWeights::default())?;
    let plant = polytopic_plant(&vertices)?;
    let settings = SynthesisSettings {
        scaling: design_scaling(100.0),
        // ε in units of T0 = 10 ms; the optimum for h = 30 ms lies near 15. The likely-best ε
        // first: each later one then costs one solve when it is not better (16 solves for II
        // instead of 23 in the order 1, 3, 10, 30).
        eps: EpsSearch::Grid {
            values: EPS_GRID.to_vec(),
            refine: 3,
        },
        method,
        threads,
        solver: SolveSettings {
            chordal_decomposition: !args.iter().any(|a| a == "--no-chordal"),
            ..Default::default()
        },
        ..Default::default()
    };
    let force = ForceLimit {
        u_max: vec![U_MAX],
        rho: RHO,
    };
    let designs = [
        Controller::NoDelay,
        Controller::ConstantDelay { h: 0.03 },
        Controller::IntervalDelay { h1: 0.0, h2: 0.03 },
    ];
    let verbose = std::env::args().any(|a| a == "--verbose");
    let mut out = Vec::new();
    let mut ii: Option<Synthesis> = None;
    for c in designs {
        // III takes II's ε and γ as its first bracket (errata 8), as the project's design path
        // takes its ε; a local ε refinement costs four more solves of the larger LMI and moved γ
        // by 1e-5 relative when measured.
        let s_c = match (c, &ii) {
            (Controller::IntervalDelay { .. }, Some(ii)) => settings.seeded_by_constant_delay(ii),
            _ => settings.clone(),
        };
        let s = synthesise(&plant, c, Some(&force), &s_c)?;
        if verbose {
            for e in &s.evaluations {
                eprintln!("{} {e:?}", c.label());
            }
        }
        out.push(controller_json(&s, &plant));
        if matches!(c, Controller::ConstantDelay { .. }) {
            ii = Some(s);
        }
    }
    if as_json {
        let doc = json!({
            "plant": {
                "A": plant.a().iter().map(rows).collect::<Vec<_>>(),
                "B1": plant.b1().iter().map(rows).collect::<Vec<_>>(),
                "C1": plant.c1().iter().map(rows).collect::<Vec<_>>(),
                "B2": rows(plant.b2()),
                "D11": rows(plant.d11()),
                "D12": rows(plant.d12()),
                "k_range_N_per_m": K_RANGE,
                "k_range_note": "placeholder [3000, 5000] N/m until the FEM catenary's static stiffness range is wired in",
                "u_max_N": U_MAX,
                "rho": RHO,
            },
            "design": {
                "scaling": settings.scaling,
                "rel_tol": settings.rel_tol,
                "search_tol": settings.search_tol,
                "margin_cap": settings.margin_cap,
                "delta_pos": settings.delta_pos,
                "nonstrict_tol": settings.nonstrict_tol,
                "gamma_min": settings.gamma_min,
                "gamma_max": settings.gamma_max,
                "eps_grid": EPS_GRID,
                "eps_refine": 3,
                "note": "III uses the eps of II (fixed) and gamma_hint = gamma of II",
            },
            "controllers": out,
        });
        println!("{doc}");
    } else {
        println!(
            "SSS400+ COM, k ∈ [{}, {}] N/m (placeholder), |u| ≤ {U_MAX} N, ρ = {RHO}",
            K_RANGE[0], K_RANGE[1]
        );
        for c in &out {
            println!(
                "Controller {:>3}: status {} γ = {} ε = {} delay {} s, K = {}, solve {:.2} s, verify peak {} ≤ γ: {}, u-peak {}",
                c["kind"].as_str().unwrap_or("?"),
                c["status"],
                c["gamma"],
                c["eps"],
                c["delay_s"],
                c["K"],
                c["solve_s"].as_f64().unwrap_or(f64::NAN),
                c["verify"]["peak_max"],
                c["verify"]["peak_below_gamma"],
                c["verify"]["u_peak"],
            );
        }
    }
    Ok(())
}
