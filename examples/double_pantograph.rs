//! Passive double-pantograph run on the default Wuhan–Guangzhou catenary: an SSS400+ pair 150 m
//! apart, statistics over the middle 8 of 20 spans (each pantograph's own passage over them),
//! at 300, 340, 360 and 380 km/h. Each step runs on two threads by default (`step_threads`, the
//! same results to the bit as on one; `--step-threads 1` for one).
//!
//! ```text
//! cargo run --release --example double_pantograph -- [--json] [--speeds 300,340,360,380]
//!     [--element-length 0.5] [--dt 0.001] [--spans 20] [--step-threads 2]
//! ```

use dpcs_core::analysis::passage::{passage_metrics, train_on_catenary};
use dpcs_core::catenary::CatenaryParams;
use dpcs_core::metrics::En50318Metrics;
use dpcs_core::pantograph::PantographParams;
use dpcs_core::{simulate, Model};
use serde::Serialize;

/// One speed's result, serialised in this field order.
#[derive(Serialize)]
struct Run {
    speed_kmh: f64,
    lp: En50318Metrics,
    tp: En50318Metrics,
    sim_s: f64,
    wall_s: f64,
    build_s: f64,
    steps: u64,
    dofs: usize,
    step_threads: usize,
    real_time_factor: f64,
}

#[derive(Serialize)]
struct Report {
    runs: Vec<Run>,
}

struct Args {
    json: bool,
    speeds: Vec<f64>,
    element_length: Option<f64>,
    dt: Option<f64>,
    spans: Option<usize>,
    step_threads: usize,
}

fn parse_args() -> Result<Args, String> {
    let mut a = Args {
        json: false,
        speeds: vec![300.0, 340.0, 360.0, 380.0],
        element_length: None,
        dt: None,
        spans: None,
        step_threads: 2,
    };
    let mut it = std::env::args().skip(1);
    while let Some(arg) = it.next() {
        let mut value = |name: &str| it.next().ok_or(format!("{name} needs a value"));
        match arg.as_str() {
            "--json" => a.json = true,
            "--speeds" => {
                a.speeds = value("--speeds")?
                    .split(',')
                    .map(|s| {
                        s.trim()
                            .parse::<f64>()
                            .map_err(|e| format!("--speeds: {e}"))
                    })
                    .collect::<Result<_, _>>()?
            }
            "--element-length" => {
                a.element_length = Some(
                    value("--element-length")?
                        .parse()
                        .map_err(|e| format!("--element-length: {e}"))?,
                )
            }
            "--dt" => a.dt = Some(value("--dt")?.parse().map_err(|e| format!("--dt: {e}"))?),
            "--spans" => {
                a.spans = Some(
                    value("--spans")?
                        .parse()
                        .map_err(|e| format!("--spans: {e}"))?,
                )
            }
            "--step-threads" => {
                a.step_threads = value("--step-threads")?
                    .parse()
                    .map_err(|e| format!("--step-threads: {e}"))?
            }
            other => return Err(format!("unknown argument {other}")),
        }
    }
    Ok(a)
}

fn main() {
    if let Err(e) = run() {
        eprintln!("double_pantograph: {e}");
        std::process::exit(1);
    }
}

fn run() -> Result<(), Box<dyn std::error::Error>> {
    let args = parse_args()?;
    let mut params = CatenaryParams::wuhan_guangzhou();
    if let Some(h) = args.element_length {
        params.mesh.element_length = h;
    }
    if let Some(n) = args.spans {
        params.n_spans = n;
    }
    let catenary = params.build()?;
    let mut runs = Vec::new();
    for &v_kmh in &args.speeds {
        let (mut cfg, plan) = train_on_catenary(
            &catenary,
            &PantographParams::sss400plus(),
            &[0.0, 150.0],
            8,
            v_kmh,
        )?;
        if let Some(dt) = args.dt {
            cfg.dt = dt;
        }
        cfg.step_threads = args.step_threads;
        let t0 = std::time::Instant::now();
        let model = Model::build(&cfg)?;
        let build_s = t0.elapsed().as_secs_f64();
        let threads = dpcs_core::Workspace::new(&model).step_threads();
        let res = simulate(&model)?;
        let m = passage_metrics(&model, &plan, &res)?;
        if !args.json {
            println!(
                "{v_kmh:5.0} km/h: LP mean {:6.1} σ {:5.2} max {:6.1} min {:6.1} | TP mean {:6.1} σ {:5.2} max {:6.1} min {:6.1} | uplift LP {:.1} TP {:.1} mm | {} steps, {} DOFs, sim {:.2} s, wall {:.2} s (build {:.2} s), {} step thread(s), RTF {:.2}, unsettled {}",
                m[0].mean, m[0].std, m[0].max, m[0].min, m[1].mean, m[1].std, m[1].max, m[1].min,
                m[0].uplift_max_mm.unwrap_or(f64::NAN), m[1].uplift_max_mm.unwrap_or(f64::NAN),
                res.steps, model.n_dof(), plan.duration, res.wall_s, build_s, threads,
                plan.duration / res.wall_s, res.unsettled_steps
            );
        }
        let uplift = m[0]
            .uplift_max_mm
            .unwrap_or(0.0)
            .max(m[1].uplift_max_mm.unwrap_or(0.0));
        if !args.json && uplift > 120.0 {
            println!(
                "        note: support uplift {uplift:.1} mm exceeds the usual 120 mm design limit"
            );
        }
        runs.push(Run {
            speed_kmh: v_kmh,
            lp: m[0],
            tp: m[1],
            sim_s: plan.duration,
            wall_s: res.wall_s,
            build_s,
            steps: res.steps,
            dofs: model.n_dof(),
            step_threads: threads,
            real_time_factor: plan.duration / res.wall_s,
        });
    }
    if args.json {
        println!("{}", serde_json::to_string(&Report { runs })?);
    }
    Ok(())
}
