//! How the learning feedforward's default modulus margin (`FeedforwardSettings::min_modulus_margin`)
//! was chosen.
//!
//! ```text
//! cargo run --release --example ff_rate_study -- [--json]
//! ```
//!
//! The learner runs at the largest rate `μ = learning_rate·2^(−k/2)` whose learning loop keeps a
//! modulus margin on its model path (`docs/learning-feedforward.md` §5.1). A fast learner clears
//! the span harmonics within the passage; a slow one amplifies less of the non-periodic force
//! between them (the sensitivity peak `1/margin`). The margin sets that trade.
//!
//! **Calibration condition** (deliberately none of the seed's evaluated cases): the
//! Wuhan–Guangzhou preset, 20 spans with the middle 8 analysed (as the cases), nominal SSS400+,
//! 330 km/h; Controller II on the identified spring+dashpot model for and with a fixed 35 ms
//! delay, and Controller III for and with a time-varying 0–35 ms delay; the learner's largest rate
//! `learning_rate = 4/s` (so that the margin, not the cap, picks μ).
//!
//! **Procedure:** margin ∈ {0.3, 0.4, 0.5, 0.6, 0.7, 0.8}; a point is admissible when no run
//! saturates (|u| < 100 N), no harmonic diverges and the mean force moves < 2 %; its score is the
//! smallest SD reduction of the four (two delays × LP/TP). The best admissible score is the
//! default.

use dpcs::core::catenary::CatenaryParams;
use dpcs::core::control::actuator::DelayModel;
use dpcs::core::control::closed_loop::{FeedforwardLoop, LoopSettings};
use dpcs::core::control::feedforward::{FeedforwardSettings, PathModel};
use dpcs::core::control::oriented_model::ControlOrientedModel;
use dpcs::core::pantograph::PantographParams;
use dpcs::design::identify::{identify_contact, ProbeSettings, ProbeTrain};
use dpcs::design::{gain_design, DesignSettings, Designer};
use dpcs::lmi::synth::Controller;
use dpcs::run::cases::{run_passage, Passage, PassageControl, PassageOutcome, SEED_OFFSETS_M};
use serde_json::json;

const SPEED_KMH: f64 = 330.0;
const DELAY_S: f64 = 0.035;
const MARGINS: [f64; 6] = [0.3, 0.4, 0.5, 0.6, 0.7, 0.8];

fn main() {
    if let Err(e) = run() {
        eprintln!("ff_rate_study: {e}");
        std::process::exit(1);
    }
}

fn run() -> Result<(), Box<dyn std::error::Error>> {
    let json_out = std::env::args().any(|a| a == "--json");
    let cat = CatenaryParams::wuhan_guangzhou().build()?;
    let nominal = PantographParams::sss400plus();
    let com = ControlOrientedModel::from_catenary(&cat, 2, 0.05)?;
    let probe = ProbeSettings {
        k_spring: com.k_mean,
        ..Default::default()
    };
    let id = identify_contact(&cat, &ProbeTrain::nominal(&nominal), SPEED_KMH, 8, &probe)?;
    let n = id.fits.len() as f64;
    let k_id = id.fits.iter().map(|f| f.k).sum::<f64>() / n;
    let c_w = (id.fits.iter().map(|f| f.c_w).sum::<f64>() / n).max(0.0);
    eprintln!("identified at {SPEED_KMH} km/h: k = {k_id:.0} N/m, c_w = {c_w:.0} N·s/m");
    let mut designer = Designer::new(
        nominal.clone(),
        com.clone().with_contact_damping(c_w)?,
        DesignSettings::default(),
    )?;
    let loops = [
        (
            "II fixed 35 ms",
            designer.design(Controller::ConstantDelay { h: DELAY_S }, None)?,
            DelayModel::Constant { tau: DELAY_S },
        ),
        (
            "III 0–35 ms",
            designer.design(
                Controller::IntervalDelay {
                    h1: 0.0,
                    h2: DELAY_S,
                },
                None,
            )?,
            DelayModel::TimeVarying {
                min: 0.0,
                max: DELAY_S,
            },
        ),
    ];
    let passage = |control: Option<PassageControl>| Passage {
        speed_kmh: SPEED_KMH,
        plant: nominal.clone(),
        nominal: nominal.clone(),
        analysed_spans: 8,
        offsets_m: SEED_OFFSETS_M.to_vec(),
        control,
        collector_redraw: None,
    };
    let passive = run_passage(&cat, &passage(None))?;
    let mut jobs = Vec::new();
    for &margin in &MARGINS {
        for (name, design, delay) in &loops {
            let settings = LoopSettings {
                model_stiffness: com.k_mean,
                delay: *delay,
                feedforward: Some(FeedforwardLoop {
                    settings: FeedforwardSettings {
                        learning_rate: 4.0,
                        min_modulus_margin: margin,
                        ..Default::default()
                    },
                    span_length: cat.params.span_length,
                    model: PathModel::spring_dashpot(k_id, c_w),
                    reference: id
                        .fits
                        .iter()
                        .map(|f| PathModel::Measured(f.impedance.clone()))
                        .collect(),
                    nominal_delay: None,
                    warm_start: Vec::new(),
                }),
                ..Default::default()
            };
            let control = PassageControl {
                gain: design.gain,
                design: gain_design(design.controller),
                settings,
            };
            jobs.push((margin, *name, passage(Some(control))));
        }
    }
    let outcomes = run_two_at_a_time(&cat, &jobs)?;
    let mut rows = Vec::new();
    let mut best: Option<(f64, f64)> = None;
    for &margin in &MARGINS {
        let mut score = f64::INFINITY;
        let mut admissible = true;
        let mut parts = Vec::new();
        for ((m, name, _), o) in jobs.iter().zip(&outcomes) {
            if *m != margin {
                continue;
            }
            let red: Vec<f64> = (0..2)
                .map(|p| 100.0 * (1.0 - o.force[p].std / passive.force[p].std))
                .collect();
            let shift = (0..2)
                .map(|p| (o.force[p].mean / passive.force[p].mean - 1.0).abs())
                .fold(0.0, f64::max);
            let saturated = o.u_max_abs.iter().any(|u| *u >= 100.0 - 1e-9);
            let diverged = o.feedforward.iter().flatten().any(|f| f.diverged);
            let mus: Vec<f64> = o.feedforward.iter().flatten().map(|f| f.rate.mu).collect();
            admissible &= !saturated && !diverged && shift < 0.02;
            score = red.iter().copied().fold(score, f64::min);
            println!(
                "margin {margin:.1} {name:>14}: μ {mus:.3?}/s, SD reduction LP {:5.1} % TP {:5.1} %, |u|max {:.0}/{:.0} N, mean shift {:.2} %{}{}",
                red[0], red[1], o.u_max_abs[0], o.u_max_abs[1], 100.0 * shift,
                if saturated { ", SATURATED" } else { "" },
                if diverged { ", DIVERGED" } else { "" },
            );
            parts.push(json!({"loop": name, "mu": mus, "sd_reduction_pct": red,
                "u_max_abs": o.u_max_abs, "mean_shift": shift, "saturated": saturated, "diverged": diverged}));
        }
        println!(
            "margin {margin:.1}: score (smallest reduction) {score:.1} %, admissible {admissible}"
        );
        if admissible && best.is_none_or(|(_, s)| score > s) {
            best = Some((margin, score));
        }
        rows.push(
            json!({"margin": margin, "score": score, "admissible": admissible, "runs": parts}),
        );
    }
    match best {
        Some((m, s)) => println!(
            "best admissible margin {m:.1} (score {s:.1} %); the library default is {:.1}",
            FeedforwardSettings::default().min_modulus_margin
        ),
        None => println!("no admissible margin"),
    }
    if json_out {
        println!(
            "{}",
            json!({"speed_kmh": SPEED_KMH, "delay_s": DELAY_S, "rows": rows, "best": best.map(|b| b.0)})
        );
    }
    Ok(())
}

fn run_two_at_a_time(
    cat: &dpcs::core::catenary::Catenary,
    jobs: &[(f64, &str, Passage)],
) -> Result<Vec<PassageOutcome>, Box<dyn std::error::Error>> {
    let mut out = Vec::new();
    for pair in jobs.chunks(2) {
        let results: Vec<_> = std::thread::scope(|s| {
            let hs: Vec<_> = pair
                .iter()
                .map(|(_, _, p)| s.spawn(move || run_passage(cat, p)))
                .collect();
            hs.into_iter().map(|h| h.join()).collect()
        });
        for r in results {
            out.push(r.map_err(|_| "a passage thread panicked")??);
        }
    }
    Ok(out)
}
