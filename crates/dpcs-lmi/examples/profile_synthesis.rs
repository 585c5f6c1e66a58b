//! Times the synthesis search on a plant exported by the root example
//! (`cargo run --release --example design_controllers -- --json > plant.json`), so the solver
//! side can be profiled with dpcs-lmi alone.
//!
//! ```text
//! cargo run --release -p dpcs-lmi --example profile_synthesis -- plant.json [I|II|III] [--direct] [--no-chordal] [--eps E] [--grid E1,E2,…] [--refine R] [--hint GAMMA] [--threads N]
//! ```
//!
//! The ε search defaults to design_controllers' grid (1, 3, 10, 30; 3 refinements); `--eps E`
//! fixes ε, `--grid`/`--refine` replace the grid or its refinement count. Controller III as
//! design_controllers designs it: `III --grid <ε of II> --refine 2 --hint <γ of II>`.
//! `--threads N` sets `SynthesisSettings::threads` (default 0 = the available cores).

use dpcs_lmi::synth::{
    synthesise, Controller, EpsSearch, ForceLimit, GammaMethod, PolytopicPlant, Scaling,
    SynthesisSettings,
};
use nalgebra::DMatrix;
use serde_json::Value;

fn matrix(v: &Value) -> Result<DMatrix<f64>, String> {
    let rows = v.as_array().ok_or("matrix: not a list of rows")?;
    let r = rows.len();
    let c = rows.first().and_then(|x| x.as_array()).map_or(0, Vec::len);
    let mut m = DMatrix::zeros(r, c);
    for (i, row) in rows.iter().enumerate() {
        for (j, x) in row.as_array().ok_or("row: not a list")?.iter().enumerate() {
            m[(i, j)] = x.as_f64().ok_or("entry: not a number")?;
        }
    }
    Ok(m)
}

fn list(v: &Value) -> Result<Vec<DMatrix<f64>>, String> {
    v.as_array()
        .ok_or("not a list")?
        .iter()
        .map(matrix)
        .collect()
}

fn main() -> Result<(), Box<dyn std::error::Error>> {
    let args: Vec<String> = std::env::args().collect();
    let path = args
        .get(1)
        .ok_or("usage: profile_synthesis plant.json [I|II|III]")?;
    let doc: Value = serde_json::from_str(&std::fs::read_to_string(path)?)?;
    let p = &doc["plant"];
    let plant = PolytopicPlant::new(
        list(&p["A"])?,
        list(&p["B1"])?,
        list(&p["C1"])?,
        matrix(&p["B2"])?,
        matrix(&p["D11"])?,
        matrix(&p["D12"])?,
    )?;
    let scaling: Scaling = serde_json::from_value(doc["design"]["scaling"].clone())?;
    let which = args.get(2).map_or("II", String::as_str);
    let controller = match which {
        "I" => Controller::NoDelay,
        "II" => Controller::ConstantDelay { h: 0.03 },
        _ => Controller::IntervalDelay { h1: 0.0, h2: 0.03 },
    };
    let value_of = |flag: &str| {
        args.iter()
            .position(|a| a == flag)
            .and_then(|i| args.get(i + 1))
            .cloned()
    };
    let refine: usize = value_of("--refine").map_or(Ok(3), |r| r.parse())?;
    let eps = match (value_of("--eps"), value_of("--grid")) {
        (Some(e), _) => EpsSearch::Fixed(e.parse()?),
        (None, Some(g)) => EpsSearch::Grid {
            values: g
                .split(',')
                .map(str::parse)
                .collect::<Result<Vec<f64>, _>>()?,
            refine,
        },
        (None, None) => EpsSearch::Grid {
            values: vec![1.0, 3.0, 10.0, 30.0],
            refine,
        },
    };
    let mut settings = SynthesisSettings {
        scaling,
        eps,
        method: if args.iter().any(|a| a == "--direct") {
            GammaMethod::Direct
        } else {
            GammaMethod::Bisection
        },
        gamma_hint: value_of("--hint").map(|h| h.parse()).transpose()?,
        threads: value_of("--threads").map_or(Ok(0), |t| t.parse())?,
        ..Default::default()
    };
    settings.solver.chordal_decomposition = !args.iter().any(|a| a == "--no-chordal");
    settings.solver.verbose = args.iter().any(|a| a == "--verbose");
    let force = ForceLimit {
        u_max: vec![100.0],
        rho: 1000.0,
    };
    let s = synthesise(&plant, controller, Some(&force), &settings)?;
    // A closed stdout (e.g. `| head`) ends the program with an error, not a panic.
    use std::io::Write;
    let mut out = std::io::stdout().lock();
    writeln!(
        out,
        "{which}: {:?} γ = {:?} ε = {:?} path {:?} stats {:?}",
        s.status, s.gamma, s.eps, s.path, s.stats
    )?;
    for e in &s.evaluations {
        writeln!(out, "  {e:?}")?;
    }
    Ok(())
}
