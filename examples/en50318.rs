//! The EN 50318:2002 reference case: the `en50318_2002` catenary (10 spans of 60 m) with the
//! two-mass reference pantograph at 250 and 300 km/h, statistics over spans 5–6 (240–360 m) after
//! the 20 Hz low-pass, checked against the published acceptance ranges.
//!
//! The catenary and pantograph inputs are recalled, not confirmed (see their doc comments): a
//! match is plausibility, not proof.
//!
//! ```text
//! cargo run --release --example en50318 -- [--json]
//! ```

use dpcs_core::catenary::CatenaryParams;
use dpcs_core::metrics::{AcceptancePass, AcceptanceRanges, En50318Metrics};
use dpcs_core::pantograph::PantographParams;
use dpcs_core::passage::{passage_metrics, PassagePlan};
use dpcs_core::{simulate, Model, PantographSetup, SimConfig};
use serde::Serialize;

/// One speed's result, serialised in this field order.
#[derive(Serialize)]
struct Case {
    speed_kmh: f64,
    metrics: En50318Metrics,
    ranges: AcceptanceRanges,
    pass: AcceptancePass,
}

#[derive(Serialize)]
struct Report {
    cases: Vec<Case>,
}

fn main() {
    if let Err(e) = run() {
        eprintln!("en50318: {e}");
        std::process::exit(1);
    }
}

fn run() -> Result<(), Box<dyn std::error::Error>> {
    let json_out = match std::env::args().nth(1).as_deref() {
        None => false,
        Some("--json") => true,
        Some(o) => return Err(format!("unknown argument {o}").into()),
    };
    let catenary = CatenaryParams::en50318_2002().build()?;
    let span = catenary.params.span_length;
    let section = (4.0 * span, 6.0 * span);
    let mut cases = Vec::new();
    for speed_kmh in [250.0, 300.0] {
        let plan = PassagePlan::new(
            catenary.mesh.contact_range(),
            &[0.0],
            section,
            speed_kmh / 3.6,
            span / 2.0,
            5.0,
        )?;
        let panto = PantographSetup {
            params: PantographParams::en50318(),
            x0: plan.x0[0],
        };
        let cfg = SimConfig::for_catenary(&catenary, vec![panto], speed_kmh, plan.duration);
        let model = Model::build(&cfg)?;
        let res = simulate(&model)?;
        let m = passage_metrics(&model, &plan, &res)?[0];
        let ranges = AcceptanceRanges::en50318_2002(speed_kmh)?;
        let pass = ranges.check(&m);
        if !json_out {
            println!(
                "EN 50318:2002 reference case, {speed_kmh} km/h ({} DOFs, {} steps, {:.2} s wall)",
                model.n_dof(),
                res.steps,
                res.wall_s
            );
            println!("  statistic              value      range        pass");
            let rows = [
                ("mean [N]", m.mean, ranges.mean, pass.mean),
                ("σ [N]", m.std, ranges.std, pass.std),
                ("mean + 3σ [N]", m.stat_max, ranges.stat_max, pass.stat_max),
                ("mean − 3σ [N]", m.stat_min, ranges.stat_min, pass.stat_min),
                ("actual max [N]", m.max, ranges.max, pass.max),
                ("actual min [N]", m.min, ranges.min, pass.min),
                (
                    "max uplift [mm]",
                    m.uplift_max_mm.unwrap_or(f64::NAN),
                    ranges.uplift_max_mm,
                    pass.uplift_max_mm.unwrap_or(false),
                ),
                (
                    "loss of contact [%]",
                    m.loss_pct,
                    ranges.loss_pct,
                    pass.loss_pct,
                ),
            ];
            for (name, v, r, ok) in rows {
                println!(
                    "  {name:<20} {v:8.2}   [{:6.1}, {:6.1}]   {}",
                    r[0],
                    r[1],
                    if ok { "yes" } else { "NO" }
                );
            }
        }
        cases.push(Case {
            speed_kmh,
            metrics: m,
            ranges,
            pass,
        });
    }
    if json_out {
        println!("{}", serde_json::to_string(&Report { cases })?);
    }
    Ok(())
}
