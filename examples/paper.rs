//! The seed paper's five cases on the FEM double-pantograph–catenary plant, plus a delay sweep.
//!
//! ```text
//! cargo run --release --example paper -- [--json] [--case N] [--spans 20] [--no-sweep] [--no-robust]
//! ```
//!
//! * COM: static stiffness of two central spans of the Wuhan–Guangzhou preset, cosine fit (span
//!   harmonics 1–3 + dropper harmonic), polytope `[k_min, k_max]` ± 5 %.
//! * Designs (SSS400+ nominal collector, cached): I; II at 30 and 40 ms; III on [0, 30] and
//!   [0, 40] ms, all with `DesignSettings::default()` (weights chosen by
//!   `examples/weight_study.rs` on a calibration condition outside these cases). By default
//!   cases 4–5 run the nominal-collector designs (robustness checked a posteriori on the
//!   perturbed plants; errata 7: the ±5 % box makes II infeasible at 30 ms) and, beside them,
//!   II and III at 40 ms designed robust (16 vertices) to the smallest symmetric box holding
//!   both fixed examples, m1 ±4.2 %, c1 ±2.7 %, k1 ±3.7 % (rows `II/rob`, `III/rob`; example
//!   I's ±5 % box is checked a posteriori); `--no-robust` leaves them out. III on [0, h] takes
//!   II's ε and γ as its start (see `dpcs::design`). The spring+dashpot rows (`/sd`, `+FF`)
//!   use nominal designs.
//! * Case 1: estimator RMSE (robust vs Kalman) at 380 km/h, Controller II (30 ms) in the loop.
//! * Cases 3 and 5 use the seed's random delay: a time-varying transport delay `u(t − τ(t))`, τ
//!   redrawn uniformly at every control step (`DelayModel::TimeVarying`, kind `time_varying`, as in scenario files).
//!   Each is repeated with the networked newest-arrived delay of the same bounds
//!   (`DelayModel::Networked`, kind `networked`, milder: see `dpcs_core::control::actuator`).
//! * Cases 2–5 as the seed describes them. Uncertainty example I: both plant collectors' (m1, c1, k1) redrawn
//!   uniformly at every plant step in the ±5 % box around SSS400+ (the box
//!   holding both fixed examples; the seed's own formula is not in its text), seeded,
//!   passive and controlled runs with the same draws; examples II and III are the seed's fixed
//!   perturbed collectors, built into the plant exactly.
//! * Delay sweep at 360 km/h: the 30 ms designs (I, II, III[0,30]) against a fixed actual delay
//!   0–60 ms.
//! * `--case N` runs one case only (1–5; 6 = the sweep).
//! * Feedforward rows (`--no-ff` leaves them out): the contact point of every case's train — its
//!   speed and the collector actually fitted — is identified as a train can (`dpcs::design::identify`:
//!   eight probe passages through the noisy, lossy force sensor, the passive part removed by
//!   position-synchronised averaging, Welch, spring+dashpot fit on the nominal pantograph),
//!   whichever cases run (`--case N` gives the rows of the full run; `--ff-base spring` puts the
//!   feedforward on the spring-only designs);
//!   II and III are designed again on the spring+dashpot model (k range as before, c_w the mean
//!   identified damping): rows `II/sd`, `III/sd`; and with the position-indexed learning
//!   feedforward on top (`dpcs::core::control::feedforward`, loop-path model on the identified mean k and c_w,
//!   phase check against each pantograph's identified impedance, defaults of
//!   `FeedforwardSettings`, overridable with `--ff-max-hz`, `--ff-mu` (the largest rate), `--ff-margin` (the learning
//!   loop's modulus margin), `--ff-cap`): rows `II+FF`
//!   (cases 2, 4) and `III+FF` (cases 3, 5), and `II+FF` in the delay sweep (its loop-path model
//!   keeps the 30 ms design delay). Each FF row prints per harmonic its phase margin against the
//!   identified response, |cₙ| and status. Case 1 gains `+d` rows: the estimators with the
//!   white-equivalent wire-force σ of 160 N (`docs/learning-feedforward.md` §6).
//!
//! Passages run on two threads.

use std::sync::Mutex;

use dpcs::core::catenary::{Catenary, CatenaryParams};
use dpcs::core::control::actuator::DelayModel;
use dpcs::core::control::closed_loop::{EstimatorKind, FeedforwardLoop, LoopSettings};
use dpcs::core::control::feedforward::{FeedforwardSettings, HarmonicStatus, PathModel};
use dpcs::core::control::oriented_model::ControlOrientedModel;
use dpcs::core::control::plant::UncertaintyBox;
use dpcs::core::pantograph::PantographParams;
use dpcs::design::identify::{identify_contact, ContactIdentification, ProbeSettings, ProbeTrain};
use dpcs::design::{gain_design, Design, DesignSettings, Designer};
use dpcs::lmi::synth::Controller;
use dpcs::run::cases::{
    run_passage, CollectorRedraw, ForceStats, Passage, PassageControl, PassageOutcome,
    SEED_OFFSETS_M,
};
use serde_json::{json, Value};

/// Case 1 "after": the estimator's white-equivalent wire-force σ [N] (`+d` rows; the plain rows
/// keep the library's 20 N).
const CASE1_DISTURBANCE_STD: f64 = 160.0;

const SEED: [(u32, f64, [f64; 2], [f64; 2]); 3] = [
    (2, 360.0, [6.5, 10.2], [15.5, 19.2]),
    (3, 340.0, [10.2, 3.1], [17.5, 19.9]),
    (5, 300.0, [6.9, 7.1], [14.8, 18.8]),
];

fn example_params(name: &str) -> PantographParams {
    let mut p = PantographParams::sss400plus();
    match name {
        "example II" => {
            p.stages[0].mass = 5.80;
            p.stages[0].damping = 9.81;
            p.stages[0].stiffness = 10368.02;
        }
        "example III" => {
            p.stages[0].mass = 6.25;
            p.stages[0].damping = 10.27;
            p.stages[0].stiffness = 9898.33;
        }
        _ => {}
    }
    p
}

struct Job {
    key: String,
    passage: Passage,
}

fn run_all(cat: &Catenary, jobs: Vec<Job>) -> Result<Vec<(String, PassageOutcome)>, String> {
    let queue = Mutex::new(jobs.into_iter().enumerate().collect::<Vec<_>>());
    let out = Mutex::new(Vec::new());
    let err = Mutex::new(None::<String>);
    std::thread::scope(|s| {
        for _ in 0..2 {
            s.spawn(|| loop {
                let job = queue.lock().ok().and_then(|mut q| q.pop());
                let Some((i, job)) = job else { break };
                match run_passage(cat, &job.passage) {
                    Ok(o) => {
                        eprintln!("  done {} (wall {:.1} s)", job.key, o.wall_s);
                        if let Ok(mut v) = out.lock() {
                            v.push((i, job.key, o));
                        }
                    }
                    Err(e) => {
                        if let Ok(mut g) = err.lock() {
                            *g = Some(format!("{}: {e}", job.key));
                        }
                    }
                }
            });
        }
    });
    if let Some(e) = err.into_inner().map_err(|e| e.to_string())? {
        return Err(e);
    }
    let mut v = out.into_inner().map_err(|e| e.to_string())?;
    v.sort_by_key(|(i, _, _)| *i);
    Ok(v.into_iter().map(|(_, k, o)| (k, o)).collect())
}

fn stats_json(f: &ForceStats) -> Value {
    json!({"mean": f.mean, "std": f.std, "max": f.max, "min": f.min, "loss_pct": f.loss_pct, "q1": f.q1, "median": f.median, "q3": f.q3})
}

fn sd_red(passive: &PassageOutcome, active: &PassageOutcome) -> [f64; 2] {
    [0, 1].map(|p| 100.0 * (passive.force[p].std - active.force[p].std) / passive.force[p].std)
}

fn main() {
    if let Err(e) = run() {
        eprintln!("paper: {e}");
        std::process::exit(1);
    }
}

struct CaseDef {
    case: u32,
    speed: f64,
    delay: DelayModel,
    uncertainty: Option<&'static str>,
    /// (name, design, with the learning feedforward).
    strategies: Vec<(&'static str, Design, bool)>,
}

/// Identifies the contact point of each (speed, collector) train as a train can (probe
/// passages, force sensor, position-synchronised averaging; `dpcs::design::identify`), two at a time;
/// in the order given.
fn identify_all(
    cat: &Catenary,
    trains: &[(f64, &'static str, ProbeTrain)],
    k_spring: f64,
) -> Result<Vec<(&'static str, ContactIdentification)>, String> {
    let settings = ProbeSettings {
        k_spring,
        ..Default::default()
    };
    let out = Mutex::new(Vec::new());
    let err = Mutex::new(None::<String>);
    for (chunk, pair) in trains.chunks(2).enumerate() {
        std::thread::scope(|s| {
            for (i, (v, ex, train)) in pair.iter().enumerate() {
                let (out, err, settings) = (&out, &err, &settings);
                let at = 2 * chunk + i;
                s.spawn(
                    move || match identify_contact(cat, train, *v, 8, settings) {
                        Ok(id) => {
                            if let Ok(mut o) = out.lock() {
                                o.push((at, *ex, id));
                            }
                        }
                        Err(e) => {
                            if let Ok(mut g) = err.lock() {
                                *g = Some(format!("identification at {v} km/h ({ex}): {e}"));
                            }
                        }
                    },
                );
            }
        });
    }
    if let Some(e) = err.into_inner().map_err(|e| e.to_string())? {
        return Err(e);
    }
    let mut v = out.into_inner().map_err(|e| e.to_string())?;
    v.sort_by_key(|(at, _, _)| *at);
    Ok(v.into_iter().map(|(_, ex, id)| (ex, id)).collect())
}

fn run() -> Result<(), Box<dyn std::error::Error>> {
    let t_start = std::time::Instant::now();
    let args: Vec<String> = std::env::args().skip(1).collect();
    let json_out = args.iter().any(|a| a == "--json");
    let no_sweep = args.iter().any(|a| a == "--no-sweep");
    let value = |name: &str| {
        args.iter()
            .position(|a| a == name)
            .and_then(|i| args.get(i + 1))
            .cloned()
    };
    let only: Option<u32> = value("--case").map(|s| s.parse()).transpose()?;
    let mut params = CatenaryParams::wuhan_guangzhou();
    if let Some(n) = value("--spans") {
        params.n_spans = n.parse()?;
    }
    let cat = params.build()?;
    let nominal = PantographParams::sss400plus();
    let com = ControlOrientedModel::from_catenary(&cat, 2, 0.05)?;
    eprintln!(
        "COM: k ∈ [{:.0}, {:.0}] N/m sampled, polytope [{:.0}, {:.0}], mean {:.0}, fit harmonics {:?}, residual rms {:.2} % max {:.2} %",
        com.k_sampled[0], com.k_sampled[1], com.k_range[0], com.k_range[1], com.k_mean,
        com.fit.harmonics, 100.0 * com.fit.rms_rel_residual, 100.0 * com.fit.max_rel_residual
    );
    let k_mean = com.k_mean;
    let want = |c: u32| only.is_none() || only == Some(c);
    // Cases 4–5 also run II and III designed robust (16 vertices) to the smallest symmetric box
    // holding both fixed examples (m1 ±4.2 %, c1 ±2.7 %, k1 ±3.7 %), rows `II/rob`, `III/rob`
    // beside the nominal designs; `--no-robust` leaves them out. They take minutes, so their
    // own designer runs on a thread while everything else designs and runs, and their passages
    // go last.
    let robust_box = (!args.iter().any(|a| a == "--no-robust")).then_some(UncertaintyBox {
        m1: 0.042,
        c1: 0.027,
        k1: 0.037,
    });
    let robust_designer = robust_box
        .filter(|_| want(4) || want(5))
        .map(|b| {
            Designer::new(nominal.clone(), com.clone(), DesignSettings::default()).map(|d| (b, d))
        })
        .transpose()?;
    let robust_designs = robust_designer.map(|(b, mut rd)| {
        let with_iii = want(5);
        std::thread::spawn(move || -> Result<Vec<Design>, String> {
            let ii = rd
                .design(Controller::ConstantDelay { h: 0.04 }, Some(b))
                .map_err(|e| e.to_string())?;
            eprintln!(
                "robust design II@40 ms: γ = {:.4}, {:.1} s",
                ii.gamma, ii.solve_s
            );
            let mut out = vec![ii];
            if with_iii {
                let iii = rd
                    .design(Controller::IntervalDelay { h1: 0.0, h2: 0.04 }, Some(b))
                    .map_err(|e| e.to_string())?;
                eprintln!(
                    "robust design III[0,40] ms: γ = {:.4}, {:.1} s",
                    iii.gamma, iii.solve_s
                );
                out.push(iii);
            }
            Ok(out)
        })
    });
    let mut designer = Designer::new(nominal.clone(), com.clone(), DesignSettings::default())?;
    let d1 = designer.design(Controller::NoDelay, None)?;
    let d2_30 = designer.design(Controller::ConstantDelay { h: 0.03 }, None)?;
    let d3_30 = designer.design(Controller::IntervalDelay { h1: 0.0, h2: 0.03 }, None)?;
    let (d2_40, d3_40) = if want(4) || want(5) {
        (
            Some(designer.design(Controller::ConstantDelay { h: 0.04 }, None)?),
            Some(designer.design(Controller::IntervalDelay { h1: 0.0, h2: 0.04 }, None)?),
        )
    } else {
        (None, None)
    };
    // Identification of the contact point of every case's train — its speed and the collector
    // actually fitted (the perturbed examples of cases 4–5; example I redrawn as in its runs) —
    // as a train can (probe passages through the force sensor, the passive part removed by
    // position-synchronised averaging), whichever cases run, so that one case's rows are those
    // of the full run; then the II/III designs on the spring+dashpot model (k range as before,
    // c_w the identified mean).
    let redraw = CollectorRedraw::relative(&nominal, 0.05, 2024)?;
    let probe_train = |ex: &str| ProbeTrain {
        plant: example_params(ex),
        collector_variation: if ex == "example I" {
            redraw.schedules(2)
        } else {
            Vec::new()
        },
        nominal: nominal.clone(),
    };
    let mut trains: Vec<(f64, &'static str, ProbeTrain)> = Vec::new();
    for (v, examples) in [
        (360.0, &["nominal"][..]),
        (340.0, &["nominal"][..]),
        (320.0, &["example I", "example II", "example III"][..]),
        (300.0, &["example I", "example II", "example III"][..]),
    ] {
        for &ex in examples {
            trains.push((v, ex, probe_train(ex)));
        }
    }
    let ff_enabled = !args.iter().any(|a| a == "--no-ff");
    let ids = if ff_enabled {
        eprintln!("identifying the contact point of {} trains …", trains.len());
        identify_all(&cat, &trains, k_mean)?
    } else {
        Vec::new()
    };
    for (ex, id) in &ids {
        for (p, fit) in id.fits.iter().enumerate() {
            eprintln!(
                "identified {:.0} km/h {ex} {}: k = {:.0} N/m, c_w = {:.0} N·s/m",
                id.speed_kmh,
                ["LP", "TP"][p],
                fit.k,
                fit.c_w
            );
        }
    }
    let mean_of = |f: fn(&dpcs::design::identify::ContactFit) -> f64, empty: f64| {
        let all: Vec<f64> = ids
            .iter()
            .flat_map(|(_, id)| id.fits.iter().map(f))
            .collect();
        if all.is_empty() {
            empty
        } else {
            all.iter().sum::<f64>() / all.len() as f64
        }
    };
    let c_w = mean_of(|f| f.c_w, 0.0);
    let k_id = mean_of(|f| f.k, k_mean);
    let mut damped = Designer::new(
        nominal.clone(),
        com.clone().with_contact_damping(c_w.max(0.0))?,
        DesignSettings::default(),
    )?;
    let (e2_30, e3_30, e2_40, e3_40) = if ff_enabled {
        let a = (want(2) || want(6))
            .then(|| damped.design(Controller::ConstantDelay { h: 0.03 }, None))
            .transpose()?;
        let b = (want(3) || want(6))
            .then(|| damped.design(Controller::IntervalDelay { h1: 0.0, h2: 0.03 }, None))
            .transpose()?;
        let c = want(4)
            .then(|| damped.design(Controller::ConstantDelay { h: 0.04 }, None))
            .transpose()?;
        let d = want(5)
            .then(|| damped.design(Controller::IntervalDelay { h1: 0.0, h2: 0.04 }, None))
            .transpose()?;
        (a, b, c, d)
    } else {
        (None, None, None, None)
    };
    for d in damped.designs() {
        eprintln!(
            "design {:>3} {:?} on spring+dashpot (c_w = {c_w:.0}): γ = {:.4}, ‖K‖ = {:.3e}, K = {:?}, {:.1} s",
            d.controller.label(),
            d.controller.delay_range(),
            d.gamma,
            d.gain.iter().map(|g| g * g).sum::<f64>().sqrt(),
            d.gain,
            d.solve_s
        );
    }
    let mut ff_settings = FeedforwardSettings::default();
    if let Some(v) = value("--ff-max-hz") {
        ff_settings.max_frequency_hz = v.parse()?;
    }
    if let Some(v) = value("--ff-mu") {
        ff_settings.learning_rate = v.parse()?;
    }
    if let Some(v) = value("--ff-margin") {
        ff_settings.min_modulus_margin = v.parse()?;
    }
    if let Some(v) = value("--ff-cap") {
        ff_settings.coefficient_cap_n = v.parse()?;
    }
    ff_settings.validate()?;
    let ff_loop = |speed: f64, ex: &str, nominal_delay: Option<f64>| -> Option<FeedforwardLoop> {
        let (_, id) = ids
            .iter()
            .find(|(e, id)| id.speed_kmh == speed && *e == ex)?;
        Some(FeedforwardLoop {
            settings: ff_settings.clone(),
            span_length: cat.params.span_length,
            model: PathModel::spring_dashpot(k_id, c_w.max(0.0)),
            reference: id
                .fits
                .iter()
                .map(|f| PathModel::Measured(f.impedance.clone()))
                .collect(),
            nominal_delay,
            warm_start: Vec::new(),
        })
    };
    for d in designer.designs() {
        eprintln!(
            "design {:>3} {:?} {}: γ = {:.4}, ε = {:?}, ‖K‖ = {:.3e}, K = {:?}, {:.1} s",
            d.controller.label(),
            d.controller.delay_range(),
            d.uncertainty.map_or("nominal".to_string(), |b| format!(
                "box m1 ±{:.1} % c1 ±{:.1} % k1 ±{:.1} %",
                100.0 * b[0],
                100.0 * b[1],
                100.0 * b[2]
            )),
            d.gamma,
            d.eps,
            d.gain.iter().map(|g| g * g).sum::<f64>().sqrt(),
            d.gain,
            d.solve_s
        );
    }
    let base = LoopSettings {
        model_stiffness: k_mean,
        ..Default::default()
    };
    let fixed = |ms: f64| DelayModel::Constant { tau: ms * 1e-3 };
    let time_varying = |ms: f64| DelayModel::TimeVarying {
        min: 0.0,
        max: ms * 1e-3,
    };
    let networked = |ms: f64| DelayModel::Networked {
        min: 0.0,
        max: ms * 1e-3,
    };
    // The feedback under the feedforward: the spring+dashpot design (default) or, with
    // `--ff-base spring`, the spring-only one. The loop-path model is spring+dashpot either way.
    // Measured on case 2 (360/340 km/h): 38.9/36.2 and 30.8/9.7 % on the spring+dashpot K,
    // 43.6/6.8 and 3.3/−49.0 % on the spring-only K (its TP saturates and a harmonic diverges).
    let ff_on_sd = value("--ff-base").as_deref() != Some("spring");
    let ff_base = |spring: &Design, sd: &Option<Design>| -> Option<Design> {
        sd.as_ref()?;
        if ff_on_sd {
            sd.clone()
        } else {
            Some(spring.clone())
        }
    };
    let mut cases = Vec::new();
    for v in [360.0, 340.0] {
        cases.push(CaseDef {
            case: 2,
            speed: v,
            delay: fixed(30.0),
            uncertainty: None,
            strategies: [
                ("I", Some(d1.clone()), false),
                ("II", Some(d2_30.clone()), false),
                ("II/sd", e2_30.clone(), false),
                ("II+FF", ff_base(&d2_30, &e2_30), true),
            ]
            .into_iter()
            .filter_map(|(n, d, f)| d.map(|d| (n, d, f)))
            .collect(),
        });
    }
    for v in [340.0, 360.0] {
        for delay in [time_varying(30.0), networked(30.0)] {
            cases.push(CaseDef {
                case: 3,
                speed: v,
                delay,
                uncertainty: None,
                strategies: [
                    ("I", Some(d1.clone()), false),
                    ("III", Some(d3_30.clone()), false),
                    ("III/sd", e3_30.clone(), false),
                    ("III+FF", ff_base(&d3_30, &e3_30), true),
                ]
                .into_iter()
                .filter_map(|(n, d, f)| d.map(|d| (n, d, f)))
                .collect(),
            });
        }
    }
    if let (Some(d2), Some(d3)) = (&d2_40, &d3_40) {
        for ex in ["example I", "example II", "example III"] {
            cases.push(CaseDef {
                case: 4,
                speed: 320.0,
                delay: fixed(40.0),
                uncertainty: Some(ex),
                strategies: [
                    ("I", Some(d1.clone()), false),
                    ("II", Some(d2.clone()), false),
                    ("II/sd", e2_40.clone(), false),
                    ("II+FF", ff_base(d2, &e2_40), true),
                ]
                .into_iter()
                .filter_map(|(n, d, f)| d.map(|d| (n, d, f)))
                .collect(),
            });
        }
        for ex in ["example I", "example II", "example III"] {
            for delay in [time_varying(40.0), networked(40.0)] {
                cases.push(CaseDef {
                    case: 5,
                    speed: 300.0,
                    delay,
                    uncertainty: Some(ex),
                    strategies: [
                        ("I", Some(d1.clone()), false),
                        ("III", Some(d3.clone()), false),
                        ("III/sd", e3_40.clone(), false),
                        ("III+FF", ff_base(d3, &e3_40), true),
                    ]
                    .into_iter()
                    .filter_map(|(n, d, f)| d.map(|d| (n, d, f)))
                    .collect(),
                });
            }
        }
    }
    cases.retain(|c| want(c.case));
    let sweep_delays: Vec<f64> = if !no_sweep && want(6) {
        (0..=6).map(|i| 10.0 * i as f64).collect()
    } else {
        Vec::new()
    };

    // Jobs: one passive run per (speed, plant), shared by every strategy.
    let mut jobs: Vec<Job> = Vec::new();
    let add = |jobs: &mut Vec<Job>, key: String, passage: Passage| {
        if !jobs.iter().any(|j| j.key == key) {
            jobs.push(Job { key, passage });
        }
    };
    // Example I: the ±5 % box around the nominal collector, one seed for the whole example
    // (`redraw`, above).
    let passage = |v: f64, ex: Option<&str>, control: Option<PassageControl>| Passage {
        speed_kmh: v,
        plant: example_params(ex.unwrap_or("")),
        nominal: nominal.clone(),
        analysed_spans: 8,
        offsets_m: SEED_OFFSETS_M.to_vec(),
        control,
        collector_redraw: (ex == Some("example I")).then_some(redraw),
    };
    let ctl = |d: &Design, delay: DelayModel, est: EstimatorKind| PassageControl {
        gain: d.gain,
        design: gain_design(d.controller),
        settings: LoopSettings {
            delay,
            estimator: est,
            ..base.clone()
        },
    };
    let ctl_ff = |d: &Design, delay: DelayModel, speed: f64, ex: &str, nominal_delay| {
        let mut c = ctl(d, delay, base.estimator);
        c.settings.feedforward = ff_loop(speed, ex, nominal_delay);
        c
    };
    let robust = base.estimator;
    for c in &cases {
        let ex = c.uncertainty.unwrap_or("nominal");
        add(
            &mut jobs,
            format!("passive {} {ex}", c.speed),
            passage(c.speed, c.uncertainty, None),
        );
        for (name, d, ff) in &c.strategies {
            let control = if *ff {
                ctl_ff(d, c.delay, c.speed, ex, None)
            } else {
                ctl(d, c.delay, robust)
            };
            add(
                &mut jobs,
                format!("{name} {} {ex} {:?}", c.speed, c.delay),
                passage(c.speed, c.uncertainty, Some(control)),
            );
        }
    }
    if want(1) {
        for (name, est) in [("robust", robust), ("kalman", EstimatorKind::Kalman)] {
            add(
                &mut jobs,
                format!("case1 {name}"),
                passage(380.0, None, Some(ctl(&d2_30, fixed(30.0), est))),
            );
            // The estimator's disturbance model: the white-equivalent of the FEM's wire force
            // (σ_d ≈ 40 N, 20 Hz band: σ_d·√(2τ_c/T_c) ≈ 160 N) instead of the library's 20 N.
            let mut c = ctl(&d2_30, fixed(30.0), est);
            c.settings.disturbance_std = CASE1_DISTURBANCE_STD;
            add(
                &mut jobs,
                format!("case1 {name}+d"),
                passage(380.0, None, Some(c)),
            );
        }
    }
    if !sweep_delays.is_empty() {
        add(
            &mut jobs,
            "passive 360 nominal".into(),
            passage(360.0, None, None),
        );
        for &ms in &sweep_delays {
            for (name, d) in [("I", &d1), ("II", &d2_30), ("III", &d3_30)] {
                add(
                    &mut jobs,
                    format!("sweep {name} {ms}"),
                    passage(360.0, None, Some(ctl(d, fixed(ms), robust))),
                );
            }
            if let Some(d) = ff_base(&d2_30, &e2_30) {
                // The feedforward's loop-path model keeps the design delay (30 ms, its default): the sweep shows
                // its robustness to a wrong delay, and the divergence watch where it gives way.
                add(
                    &mut jobs,
                    format!("sweep II+FF {ms}"),
                    passage(
                        360.0,
                        None,
                        Some(ctl_ff(&d, fixed(ms), 360.0, "nominal", None)),
                    ),
                );
            }
        }
    }
    eprintln!("{} passages on 2 threads …", jobs.len());
    let mut results = run_all(&cat, jobs)?;
    // The robust rows, once their designs are done: inserted after the nominal II (case 4) or
    // III (case 5) row.
    let mut robust_out = Vec::new();
    if let Some(h) = robust_designs {
        let designs = h
            .join()
            .map_err(|_| "the robust design thread panicked".to_string())??;
        let mut jobs: Vec<Job> = Vec::new();
        for c in cases.iter_mut().filter(|c| c.case == 4 || c.case == 5) {
            let (after, name, d) = match (c.case, designs.as_slice()) {
                (4, [ii, ..]) => ("II", "II/rob", ii),
                (5, [_, iii]) => ("III", "III/rob", iii),
                _ => continue,
            };
            let ex = c.uncertainty.unwrap_or("nominal");
            add(
                &mut jobs,
                format!("{name} {} {ex} {:?}", c.speed, c.delay),
                passage(c.speed, c.uncertainty, Some(ctl(d, c.delay, robust))),
            );
            let at = c
                .strategies
                .iter()
                .position(|(n, _, _)| *n == after)
                .map_or(c.strategies.len(), |i| i + 1);
            c.strategies.insert(at, (name, d.clone(), false));
        }
        eprintln!("{} robust-design passages on 2 threads …", jobs.len());
        results.extend(run_all(&cat, jobs)?);
        robust_out = designs;
    }
    let get = |key: &str| results.iter().find(|(k, _)| k == key).map(|(_, o)| o);

    // Case 1.
    let mut case1 = Vec::new();
    if want(1) {
        println!(
            "Case 1: estimation RMSE at 380 km/h (Controller II, 30 ms, γ̄ = {}):",
            base.arrival_probability
        );
        for name in ["robust", "kalman", "robust+d", "kalman+d"] {
            if let Some(o) = get(&format!("case1 {name}")) {
                for (p, e) in o.estimation.iter().enumerate() {
                    let r = e.rmse();
                    println!("  {name:>8} {}: y1 {:.3} mm, y1' {:.4} m/s, y2 {:.3} mm, y2' {:.4} m/s, y3 {:.3} mm, y3' {:.4} m/s",
                        ["LP", "TP"][p], r[0] * 1e3, r[1], r[2] * 1e3, r[3], r[4] * 1e3, r[5]);
                    let pan = ["LP", "TP"][p];
                    case1.push(json!({"estimator": name, "pantograph": pan, "rmse": r}));
                }
            }
        }
    }
    // Cases 2–5.
    let mut cases_json = Vec::new();
    let mut summary = Vec::new();
    for c in &cases {
        let ex = c.uncertainty.unwrap_or("nominal");
        let Some(passive) = get(&format!("passive {} {ex}", c.speed)) else {
            continue;
        };
        let (kind, ms) = match c.delay {
            DelayModel::Constant { tau } => ("fixed", [tau * 1e3, tau * 1e3]),
            DelayModel::TimeVarying { min, max } => ("time_varying", [min * 1e3, max * 1e3]),
            DelayModel::Networked { min, max } => ("networked", [min * 1e3, max * 1e3]),
            DelayModel::None => ("none", [0.0, 0.0]),
        };
        let mut strategies = vec![json!({
            "name": "passive", "lp": stats_json(&passive.force[0]), "tp": stats_json(&passive.force[1]),
            "sd_reduction_pct": {"lp": 0.0, "tp": 0.0}, "u_max_abs": {"lp": 0.0, "tp": 0.0}})];
        println!("Case {} {:.0} km/h, {kind} {:?} ms, {}: passive σ LP {:.2} TP {:.2} N, mean LP {:.1} TP {:.1} N",
            c.case, c.speed, ms, ex, passive.force[0].std, passive.force[1].std, passive.force[0].mean, passive.force[1].mean);
        for (name, _, _) in &c.strategies {
            let Some(o) = get(&format!("{name} {} {ex} {:?}", c.speed, c.delay)) else {
                continue;
            };
            let r = sd_red(passive, o);
            let shift = [0, 1]
                .map(|p| 100.0 * (o.force[p].mean - passive.force[p].mean) / passive.force[p].mean);
            println!("  {name:>6}: SD reduction LP {:5.1} % TP {:5.1} %, |u|max LP {:.1} TP {:.1} N, mean shift LP {:+.2} % TP {:+.2} %",
                r[0], r[1], o.u_max_abs[0], o.u_max_abs[1], shift[0], shift[1]);
            for (p, f) in o.feedforward.iter().enumerate() {
                let Some(f) = f else { continue };
                let line: Vec<String> = f
                    .harmonics
                    .iter()
                    .map(|h| {
                        let st = match h.status {
                            HarmonicStatus::Learning => "ok",
                            HarmonicStatus::Dropped { .. } => "dropped",
                            HarmonicStatus::Diverged { .. } => "DIVERGED",
                        };
                        format!(
                            "{:.1} Hz margin {:.0}° |c| {:.1} N {st}",
                            h.frequency_hz,
                            h.phase_margin_deg,
                            (h.coefficient[0].powi(2) + h.coefficient[1].powi(2)).sqrt()
                        )
                    })
                    .collect();
                let rate = &f.rate;
                println!(
                    "          FF {}: μ {:.3}/s, loop modulus margin {:.2} at {:.2} Hz (model{}), {} on the identified path; {} (frozen {} steps)",
                    ["LP", "TP"][p],
                    rate.mu,
                    rate.margin.modulus_margin,
                    rate.margin.at_hz,
                    if rate.margin_met { "" } else { ", NOT met" },
                    rate.reference_margin.map_or("–".to_string(), |m| format!("{:.2} at {:.2} Hz", m.modulus_margin, m.at_hz)),
                    line.join("; "),
                    f.frozen_steps
                );
            }
            summary.push((c.case, c.speed, ex, *name, kind, r));
            strategies.push(
                json!({"name": name, "lp": stats_json(&o.force[0]), "tp": stats_json(&o.force[1]),
                "sd_reduction_pct": {"lp": r[0], "tp": r[1]},
                "u_max_abs": {"lp": o.u_max_abs[0], "tp": o.u_max_abs[1]},
                "mean_shift_pct": {"lp": shift[0], "tp": shift[1]},
                "real_time_factor": o.sim_s / o.wall_s,
                "feedforward": o.feedforward,
                "control_cost_pct": 100.0 * (o.wall_s / passive.wall_s - 1.0)}),
            );
            if c.case == 2 && c.speed == 360.0 {
                println!("       RTF {:.2} (passive {:.2}), closed loop costs {:+.1} % wall vs passive ({:.2} s of {:.2} s inside the controller)",
                    o.sim_s / o.wall_s, passive.sim_s / passive.wall_s, 100.0 * (o.wall_s / passive.wall_s - 1.0), o.control_s, o.wall_s);
            }
        }
        cases_json.push(
            json!({"case": c.case, "speed_kmh": c.speed, "delay": {"kind": kind, "ms": ms},
            "uncertainty": c.uncertainty, "strategies": strategies}),
        );
    }
    // Sweep.
    let mut sweep_json = Vec::new();
    if let Some(passive) = get("passive 360 nominal").filter(|_| !sweep_delays.is_empty()) {
        println!(
            "Delay sweep at 360 km/h (designs I, II@30 ms, III@[0,30] ms; fixed actual delay):"
        );
        for name in ["I", "II", "III", "II+FF"] {
            let mut stop = None;
            let mut line = format!("  {name:>3}:");
            for &ms in &sweep_delays {
                if let Some(o) = get(&format!("sweep {name} {ms}")) {
                    let r = sd_red(passive, o);
                    line += &format!(" {ms:.0} ms {:.1}/{:.1}", r[0], r[1]);
                    if stop.is_none() && (r[0] <= 0.0 || r[1] <= 0.0) {
                        stop = Some(ms);
                    }
                    sweep_json.push(json!({"controller": name, "delay_ms": ms, "sd_reduction_pct": {"lp": r[0], "tp": r[1]}}));
                }
            }
            println!(
                "{line}  → stops improving on passive at {}",
                stop.map_or("> 60 ms".into(), |s| format!("{s:.0} ms"))
            );
        }
    }
    println!("Summary (SD reduction LP / TP, %; seed in brackets where reported):");
    for (case, v, ex, name, kind, r) in &summary {
        // The seed reports case 5 for example I only.
        let seed = SEED
            .iter()
            .find(|s| s.0 == *case && *kind != "networked" && (*case != 5 || *ex == "example I"))
            .map(|s| if *name == "I" { s.2 } else { s.3 });
        println!(
            "  case {case} {v:.0} km/h {ex:>11} {name:>6} {kind:>13}: {:5.1} / {:5.1}   {}",
            r[0],
            r[1],
            seed.map_or(String::new(), |s| format!("[{:.1} / {:.1}]", s[0], s[1]))
        );
    }
    println!("paper: wall time {:.1} s", t_start.elapsed().as_secs_f64());
    if json_out {
        let doc = json!({"cases": cases_json, "delay_sweep": sweep_json, "case1": case1,
            "com": {"k_sampled": com.k_sampled, "k_range": com.k_range, "fit_rms_rel_residual": com.fit.rms_rel_residual,
                    "fit_max_rel_residual": com.fit.max_rel_residual, "harmonics": com.fit.harmonics},
            "designs": designer.designs(), "designs_robust": robust_out, "designs_spring_dashpot": damped.designs(),
            "identification": ids, "identified": {"k": k_id, "c_w": c_w}});
        println!("{doc}");
    }
    Ok(())
}
