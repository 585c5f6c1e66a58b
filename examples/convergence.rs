//! Mesh and time-step convergence of the contact-force σ on the default double-pantograph run
//! (Wuhan–Guangzhou, 20 spans, SSS400+ pair 150 m apart, middle 8 spans): element length and
//! time step are halved together, and the change of each pantograph's σ is printed.
//!
//! ```text
//! cargo run --release --example convergence -- [--json] [--speed 360] [--levels 3]
//! ```

use dpcs_core::analysis::passage::{passage_metrics, train_on_catenary};
use dpcs_core::catenary::CatenaryParams;
use dpcs_core::pantograph::PantographParams;
use dpcs_core::{simulate, Model};
use serde_json::json;

fn main() {
    if let Err(e) = run() {
        eprintln!("convergence: {e}");
        std::process::exit(1);
    }
}

fn run() -> Result<(), Box<dyn std::error::Error>> {
    let mut json_out = false;
    let mut speed = 360.0;
    let mut levels = 3usize;
    let mut it = std::env::args().skip(1);
    while let Some(a) = it.next() {
        match a.as_str() {
            "--json" => json_out = true,
            "--speed" => speed = it.next().ok_or("--speed needs a value")?.parse()?,
            "--levels" => levels = it.next().ok_or("--levels needs a value")?.parse()?,
            o => return Err(format!("unknown argument {o}").into()),
        }
    }
    // Coarsest level first: 1.0 m / 2 ms, then 0.5 m / 1 ms (the default), 0.25 m / 0.5 ms.
    let mut rows = Vec::new();
    let mut prev: Option<(f64, f64)> = None;
    if !json_out {
        println!("speed {speed} km/h");
        println!(
            "element_m   dt_ms    dofs  steps  LP σ [N]  TP σ [N]  ΔLP [%]  ΔTP [%]  wall [s]"
        );
    }
    for k in 0..levels {
        let h = 1.0 / 2f64.powi(k as i32);
        let dt = 2e-3 / 2f64.powi(k as i32);
        let mut params = CatenaryParams::wuhan_guangzhou();
        params.mesh.element_length = h;
        let cat = params.build()?;
        let (mut cfg, plan) = train_on_catenary(
            &cat,
            &PantographParams::sss400plus(),
            &[0.0, 150.0],
            8,
            speed,
        )?;
        cfg.dt = dt;
        let model = Model::build(&cfg)?;
        let res = simulate(&model)?;
        let m = passage_metrics(&model, &plan, &res)?;
        let (lp, tp) = (m[0].std, m[1].std);
        let (dl, dtp) = match prev {
            Some((a, b)) => (100.0 * (lp - a) / a, 100.0 * (tp - b) / b),
            None => (f64::NAN, f64::NAN),
        };
        if !json_out {
            println!(
                "{h:9.3} {:7.2} {:7} {:6} {lp:9.3} {tp:9.3} {dl:8.2} {dtp:8.2} {:9.1}",
                dt * 1e3,
                model.n_dof(),
                res.steps,
                res.wall_s
            );
        }
        rows.push(json!({
            "element_length": h, "dt": dt, "dofs": model.n_dof(), "steps": res.steps,
            "lp_std": lp, "tp_std": tp,
            "lp_change_pct": if dl.is_finite() { Some(dl) } else { None },
            "tp_change_pct": if dtp.is_finite() { Some(dtp) } else { None },
            "wall_s": res.wall_s,
        }));
        prev = Some((lp, tp));
    }
    if json_out {
        println!("{}", json!({ "speed_kmh": speed, "levels": rows }));
    }
    Ok(())
}
