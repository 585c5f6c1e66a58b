//! Design-weight study: why Controller I fails in the FEM loop, and how the weights
//! (qF, qξ, qu, ρ) of `DesignSettings::default()` were chosen.
//!
//! ```text
//! cargo run --release --example weight_study -- [--json] [--delay-ms 20]
//! ```
//!
//! **Calibration condition** (deliberately none of the seed's evaluated cases): a short catenary
//! (Wuhan–Guangzhou preset, 10 spans, 2 analysed), 330 km/h, nominal SSS400+; Controller I run
//! with no actuator delay, Controller II designed for and run with a fixed 20 ms delay.
//!
//! **Procedure** (coordinate search, qF = 1 fixed as the normalisation of z):
//! 1. ρ ∈ {1e3, 1e4, 3e4, 1e5, 3e5, 1e6} at qξ = 30, qu = 0.1 (the old defaults);
//! 2. qξ ∈ {3, 10, 20, 30, 50, 100} at the best ρ;
//! 3. qu ∈ {0.01, 0.1, 1} at the best (ρ, qξ).
//!
//! A point is admissible when neither run saturates (|u| < u_max = 100 N) and the mean contact
//! force moves < 2 % on both pantographs; its score is II's SD reduction on the worse of the two
//! pantographs (the point is the delay-aware controllers; I only has to stay
//! admissible at the condition it is designed for). The best admissible score wins each stage.
//! (A first run scored the smallest of all four reductions, I included; that picked ρ = 1e6,
//! where II is no better than I.) II is designed with one
//! fixed ε (5.196, the value the default ε search found at the old weights), so each point is one
//! γ bisection per controller.
//!
//! Cross-check: `--delay-ms 30` repeats the search with II designed for and run at 30 ms. There
//! qξ = 30 is again the best of the grid and ρ ∈ [1e3, 3e5] moves II's score by < 0.5 points: the
//! 30 ms design is limited by the delay, not by the force bound (measured: score 16.7–17.2 %).
//!
//! **Diagnosis** (printed last, for the old and the chosen weights): γ, ‖K‖, the guaranteed
//! disturbance energy ρ/γ² of the force bound in physical units, the spectral radius of the
//! sampled (1 kHz, ZOH) COM loop with an input delay of d samples at both polytope vertices (the
//! delayed loop is exact in discrete time: `x⁺ = Ad x + Bd u_{k−d}`), the largest stable delay,
//! and the force scale `Σ |K_i| · RMSE_i` the estimation error alone feeds into u.

use dpcs::core::catenary::{Catenary, CatenaryParams};
use dpcs::core::control::actuator::DelayModel;
use dpcs::core::control::closed_loop::LoopSettings;
use dpcs::core::control::oriented_model::ControlOrientedModel;
use dpcs::core::control::plant::{augmented_plant, OutputWeights};
use dpcs::core::pantograph::PantographParams;
use dpcs::design::{gain_design, Design, DesignSettings, Designer};
use dpcs::lmi::synth::Controller;
use dpcs::run::cases::{run_passage, Passage, PassageControl, PassageOutcome, SEED_OFFSETS_M};
use nalgebra::DMatrix;
use serde_json::{json, Value};

/// Control period of the loop [s].
const TC: f64 = 1e-3;
/// Calibration speed [km/h].
const SPEED: f64 = 330.0;
/// Default calibration delay of Controller II [s] (`--delay-ms` overrides it).
const H_CAL: f64 = 0.02;
/// Fixed descriptor ε of the study's II designs.
const EPS: f64 = 5.196152422706632;
/// Actuator force bound [N].
const U_MAX: f64 = 100.0;

/// ZOH discretisation of (A, B) at `ts`.
fn zoh(a: &DMatrix<f64>, b: &DMatrix<f64>, ts: f64) -> (DMatrix<f64>, DMatrix<f64>) {
    let n = a.nrows();
    let mut m = DMatrix::zeros(n + 1, n + 1);
    m.view_mut((0, 0), (n, n)).copy_from(&(a * ts));
    m.view_mut((0, n), (n, 1)).copy_from(&(b * ts));
    let e = m.exp();
    (
        e.view((0, 0), (n, n)).into_owned(),
        e.view((0, n), (n, 1)).into_owned(),
    )
}

/// Spectral radius of the sampled COM loop `x⁺ = Ad x + Bd u_{k−d}`, `u_k = K x_k`, at frozen `k`.
fn loop_radius(p: &PantographParams, k: f64, gain: &[f64; 7], d: usize) -> f64 {
    let plant = augmented_plant(p, k, &OutputWeights::default()).expect("valid plant");
    let (ad, bd) = zoh(&plant.a, &plant.b2, TC);
    let kk = DMatrix::from_row_slice(1, 7, gain);
    let m = if d == 0 {
        &ad + &bd * &kk
    } else {
        // State [x_k; u_{k−1}; …; u_{k−d}].
        let n = 7 + d;
        let mut m = DMatrix::zeros(n, n);
        m.view_mut((0, 0), (7, 7)).copy_from(&ad);
        m.view_mut((0, n - 1), (7, 1)).copy_from(&bd);
        m.view_mut((7, 0), (1, 7)).copy_from(&kk);
        for i in 1..d {
            m[(7 + i, 7 + i - 1)] = 1.0;
        }
        m
    };
    m.complex_eigenvalues()
        .iter()
        .map(|z| z.norm())
        .fold(0.0, f64::max)
}

/// Largest delay [ms] (1 ms steps, ≤ 80) for which the sampled loop is stable at both vertices,
/// and the radii at 0, 10, 20, 30, 40 ms.
fn delay_analysis(
    p: &PantographParams,
    k_range: [f64; 2],
    gain: &[f64; 7],
) -> (Option<usize>, Vec<[f64; 2]>) {
    let radius = |d: usize| k_range.map(|k| loop_radius(p, k, gain, d));
    let mut stable_up_to = None;
    for d in 0..=80 {
        if radius(d).iter().all(|&r| r < 1.0) {
            stable_up_to = Some(d);
        } else {
            break;
        }
    }
    (stable_up_to, [0, 10, 20, 30, 40].map(radius).to_vec())
}

fn short_catenary() -> Catenary {
    let mut p = CatenaryParams::wuhan_guangzhou();
    p.n_spans = 10;
    p.build().expect("preset builds")
}

fn passage(control: Option<PassageControl>) -> Passage {
    Passage {
        speed_kmh: SPEED,
        plant: PantographParams::sss400plus(),
        nominal: PantographParams::sss400plus(),
        analysed_spans: 2,
        offsets_m: SEED_OFFSETS_M.to_vec(),
        control,
        collector_redraw: None,
    }
}

fn norm(g: &[f64; 7]) -> f64 {
    g.iter().map(|x| x * x).sum::<f64>().sqrt()
}

/// One weight point.
#[derive(Clone, Copy, Debug, PartialEq)]
struct Point {
    rho: f64,
    q_integral: f64,
    q_input: f64,
}

impl Point {
    fn settings(&self) -> DesignSettings {
        DesignSettings {
            weights: OutputWeights {
                q_force: 1.0,
                q_integral: self.q_integral,
                q_input: self.q_input,
            },
            rho: self.rho,
            eps_grid: vec![EPS],
            eps_refine: 0,
            ..DesignSettings::default()
        }
    }
}

/// FEM result of one controller at one point.
struct Run {
    sd_red: [f64; 2],
    u_max: [f64; 2],
    mean_shift: [f64; 2],
    noise_force: [f64; 2],
}

fn evaluate(
    cat: &Catenary,
    k_mean: f64,
    passive: &PassageOutcome,
    d: &Design,
    delay: DelayModel,
) -> Result<Run, String> {
    let ctl = PassageControl {
        gain: d.gain,
        design: gain_design(d.controller),
        settings: LoopSettings {
            delay,
            model_stiffness: k_mean,
            ..Default::default()
        },
    };
    let o = run_passage(cat, &passage(Some(ctl))).map_err(|e| e.to_string())?;
    let pf = &passive.force;
    Ok(Run {
        sd_red: [0, 1].map(|p| 100.0 * (pf[p].std - o.force[p].std) / pf[p].std),
        u_max: [o.u_max_abs[0], o.u_max_abs[1]],
        mean_shift: [0, 1].map(|p| 100.0 * (o.force[p].mean - pf[p].mean) / pf[p].mean),
        noise_force: [0, 1].map(|p| {
            let r = o.estimation[p].rmse();
            (0..6).map(|i| d.gain[i].abs() * r[i]).sum()
        }),
    })
}

struct Outcome {
    point: Point,
    designs: [Design; 2],
    runs: [Run; 2],
}

impl Outcome {
    fn admissible(&self) -> bool {
        self.runs.iter().all(|r| {
            r.u_max.iter().all(|&u| u < U_MAX - 1e-9) && r.mean_shift.iter().all(|s| s.abs() < 2.0)
        })
    }
    /// The proposed (delay-aware) controller's worse pantograph.
    fn score(&self) -> f64 {
        self.runs[1]
            .sd_red
            .iter()
            .copied()
            .fold(f64::INFINITY, f64::min)
    }
    fn json(&self, p: &PantographParams, k_range: [f64; 2]) -> Value {
        let ctrl = |d: &Design, r: &Run| {
            let (stable, radii) = delay_analysis(p, k_range, &d.gain);
            json!({"controller": d.controller, "gamma": d.gamma, "gain": d.gain, "gain_norm": norm(&d.gain),
                "stable_delay_ms": stable, "loop_radius_0_10_20_30_40ms": radii,
                "sd_reduction_pct": {"lp": r.sd_red[0], "tp": r.sd_red[1]},
                "u_max_abs": {"lp": r.u_max[0], "tp": r.u_max[1]},
                "mean_shift_pct": {"lp": r.mean_shift[0], "tp": r.mean_shift[1]},
                "estimation_error_force": {"lp": r.noise_force[0], "tp": r.noise_force[1]}})
        };
        json!({"rho": self.point.rho, "q_force": 1.0, "q_integral": self.point.q_integral, "q_input": self.point.q_input,
            "admissible": self.admissible(), "score": self.score(),
            "I": ctrl(&self.designs[0], &self.runs[0]), "II": ctrl(&self.designs[1], &self.runs[1])})
    }
}

fn study_point(
    h_cal: f64,
    cat: &Catenary,
    com: &ControlOrientedModel,
    passive: &PassageOutcome,
    pt: Point,
) -> Result<Outcome, String> {
    let p = PantographParams::sss400plus();
    let mut designer = Designer::new(p, com.clone(), pt.settings()).map_err(|e| e.to_string())?;
    let d1 = designer
        .design(Controller::NoDelay, None)
        .map_err(|e| e.to_string())?;
    let d2 = designer
        .design(Controller::ConstantDelay { h: h_cal }, None)
        .map_err(|e| e.to_string())?;
    let (r1, r2) = std::thread::scope(|s| {
        let a = s.spawn(|| evaluate(cat, com.k_mean, passive, &d1, DelayModel::None));
        let b = evaluate(
            cat,
            com.k_mean,
            passive,
            &d2,
            DelayModel::Constant { tau: h_cal },
        );
        (
            a.join().unwrap_or_else(|_| Err("worker panicked".into())),
            b,
        )
    });
    let o = Outcome {
        point: pt,
        designs: [d1, d2],
        runs: [r1?, r2?],
    };
    let pr = |name: &str, d: &Design, r: &Run| {
        println!(
            "    {name:>2}: γ {:7.3} ‖K‖ {:9.3e}  SD red LP {:7.1} % TP {:7.1} %  |u| {:5.1} {:5.1} N  mean {:+.2} {:+.2} %  K·err {:6.1} {:6.1} N",
            d.gamma, norm(&d.gain), r.sd_red[0], r.sd_red[1], r.u_max[0], r.u_max[1],
            r.mean_shift[0], r.mean_shift[1], r.noise_force[0], r.noise_force[1]
        )
    };
    println!(
        "  ρ {:8.0e} qξ {:5} qu {:5}: score {:6.1} {}",
        pt.rho,
        pt.q_integral,
        pt.q_input,
        o.score(),
        if o.admissible() {
            ""
        } else {
            "(not admissible)"
        }
    );
    pr("I", &o.designs[0], &o.runs[0]);
    pr("II", &o.designs[1], &o.runs[1]);
    Ok(o)
}

fn best(outcomes: &[Outcome]) -> Option<&Outcome> {
    outcomes
        .iter()
        .filter(|o| o.admissible())
        .max_by(|a, b| a.score().total_cmp(&b.score()))
}

fn main() {
    if let Err(e) = run() {
        eprintln!("weight_study: {e}");
        std::process::exit(1);
    }
}

fn run() -> Result<(), String> {
    let t0 = std::time::Instant::now();
    let args: Vec<String> = std::env::args().skip(1).collect();
    let json_out = args.iter().any(|a| a == "--json");
    let h_cal = match args.iter().position(|a| a == "--delay-ms") {
        Some(i) => {
            let v: f64 = args
                .get(i + 1)
                .and_then(|s| s.parse().ok())
                .ok_or("--delay-ms needs a number")?;
            if !(v > 0.0 && v <= 60.0) {
                return Err(format!("--delay-ms {v}: expected in (0, 60]"));
            }
            v * 1e-3
        }
        None => H_CAL,
    };
    let cat = short_catenary();
    let com = ControlOrientedModel::from_catenary(&cat, 2, 0.05).map_err(|e| e.to_string())?;
    let p = PantographParams::sss400plus();
    println!(
        "Calibration: {} spans, {SPEED} km/h, COM polytope [{:.0}, {:.0}] N/m, I at no delay, II designed for and run at {} ms",
        cat.params.n_spans, com.k_range[0], com.k_range[1], h_cal * 1e3
    );
    let passive = run_passage(&cat, &passage(None)).map_err(|e| e.to_string())?;
    println!(
        "passive σ LP {:.2} TP {:.2} N, mean {:.1} {:.1} N",
        passive.force[0].std, passive.force[1].std, passive.force[0].mean, passive.force[1].mean
    );

    // Stage 1: ρ.
    let old = Point {
        rho: 1e3,
        q_integral: 30.0,
        q_input: 0.1,
    };
    let mut all: Vec<Outcome> = Vec::new();
    let stage = |name: &str, points: Vec<Point>, all: &mut Vec<Outcome>| -> Result<Point, String> {
        println!("Stage {name}:");
        let mut here = Vec::new();
        for pt in points {
            if let Some(i) = all.iter().position(|o| o.point == pt) {
                here.push(all.remove(i));
                continue;
            }
            // A design that does not exist (e.g. ρ too tight for a certified gain) is no candidate.
            match study_point(h_cal, &cat, &com, &passive, pt) {
                Ok(o) => here.push(o),
                Err(e) => println!("  {pt:?}: {e}"),
            }
        }
        let chosen = best(&here).map(|o| o.point);
        all.extend(here);
        chosen.ok_or_else(|| format!("stage {name}: no admissible point"))
    };
    let s1 = stage(
        "1 (ρ)",
        [1e3, 1e4, 3e4, 1e5, 3e5, 1e6]
            .map(|rho| Point { rho, ..old })
            .to_vec(),
        &mut all,
    )?;
    let s2 = stage(
        "2 (qξ)",
        [3.0, 10.0, 20.0, 30.0, 50.0, 100.0]
            .map(|q_integral| Point { q_integral, ..s1 })
            .to_vec(),
        &mut all,
    )?;
    let s3 = stage(
        "3 (qu)",
        [0.01, 0.1, 1.0]
            .map(|q_input| Point { q_input, ..s2 })
            .to_vec(),
        &mut all,
    )?;
    println!(
        "Chosen: ρ {:.0e}, qF 1, qξ {}, qu {}",
        s3.rho, s3.q_integral, s3.q_input
    );
    for (label, pt) in [("old defaults", old), ("chosen", s3)] {
        if let Some(o) = all.iter().find(|o| {
            o.point.rho == pt.rho
                && o.point.q_integral == pt.q_integral
                && o.point.q_input == pt.q_input
        }) {
            for d in &o.designs {
                let (stable, radii) = delay_analysis(&p, com.k_range, &d.gain);
                let wmax = 0.01 * 100.0 * pt.rho / (d.gamma * 10.0).powi(2);
                println!(
                    "{label} {:>2}: stable sampled COM loop up to {} ms; radius at 0/10/20/30/40 ms (k_min) {}; force bound holds for ‖d‖² ≤ {:.3e} N²s",
                    d.controller.label(),
                    stable.map_or("—".into(), |s| s.to_string()),
                    radii.iter().map(|r| format!("{:.4}", r[0])).collect::<Vec<_>>().join(" "),
                    wmax
                );
            }
        }
    }
    println!(
        "weight_study: wall time {:.1} s",
        t0.elapsed().as_secs_f64()
    );
    if json_out {
        let doc = json!({"calibration": {"n_spans": cat.params.n_spans, "analysed_spans": 2, "speed_kmh": SPEED,
                "delay_ii_ms": h_cal * 1e3, "eps": EPS, "k_range": com.k_range,
                "passive_std": [passive.force[0].std, passive.force[1].std]},
            "points": all.iter().map(|o| o.json(&p, com.k_range)).collect::<Vec<_>>(),
            "chosen": {"rho": s3.rho, "q_force": 1.0, "q_integral": s3.q_integral, "q_input": s3.q_input}});
        println!("{doc}");
    }
    Ok(())
}
