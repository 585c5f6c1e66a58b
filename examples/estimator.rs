//! Seed case 1: state estimation of the leading and trailing pantograph at 380 km/h with randomly
//! missing measurements — Kalman filter vs the sensitivity-penalised robust estimator.
//!
//! ```text
//! cargo run --release --example estimator              # human-readable tables
//! cargo run --release --example estimator -- --json    # {"rows":[...]} on stdout
//! cargo run --release --example estimator -- --dump DIR  # also DIR/replay.json (one Kalman run)
//! options: --lambda L (robust penalty, default 1000), --spans N (evaluated spans, default 8),
//!          --sweep (robust/Kalman ratio for a range of λ instead of the table)
//! ```
//!
//! **Plant ("com").** The SSS400+ three-mass pantograph (`PantographParams::sss400plus`) on a
//! catenary of position-dependent stiffness, simulated exactly (ZOH over each 1 ms sample, in
//! absolute coordinates, with the stiffness of the current position):
//!
//! ```text
//! k(x) = k0 [1 − α cos(2π x/L) − β cos(2π·7 x/L)],   k0 = 4000 N/m, α = 0.10, β = 0.05, L = 50 m
//! ```
//!
//! (span harmonic, stiffest at the supports, plus the 7-dropper harmonic; illustrative values
//! inside the catenary-founded range [3000, 5000] N/m of control-estimation.md §0.1, to be replaced
//! by the fit to the FEM catenary's static stiffness). The wire has an irregularity
//! `yc(t) = Σ a_j sin(2π f_j t + φ_j)` (0.3 mm at 5.3, 8.9, 13.7 Hz), so the head sees
//! `Fpc = k(x)(y1 − yc)`. The reference force is the static lift plus the aerodynamic uplift at
//! 380 km/h and the feedforward u0 holds the nominal equilibrium (§A.3).
//!
//! **Trailing pantograph.** It runs 150 m (three spans) behind, so it sees the same k(t); until the
//! FEM plant is available, the wave the leading pantograph leaves in the wire is modelled as an
//! extra force on the TP head, `d_wave(t) = A_w [cos(2π f_s t + π/3) + 0.5 cos(4π f_s t + 2π/3)]`
//! with the span frequency `f_s = v/L` and `A_w = 0.5 α k0 y1*` (half the span-harmonic
//! amplitude of the lumped disturbance). A FEM plant plugs in by implementing
//! [`ObservedPantograph`] (true deviation state and contact-force deviation, advanced one sample with
//! the applied actuator force); nothing else in this file depends on the plant.
//!
//! **Input.** No controller is in the loop: the actuator applies the known signal
//! `ũ(t − τ)`, `ũ(t) = 15 sin(2π 1.1 t) + 8 sin(2π 3.7 t)` N with τ = 30 ms; the estimators get
//! the applied (delayed) value, as they would in the closed loop.
//!
//! **Sensor and estimators.** All six mechanical states are measured (the seed's "measured,
//! estimated and actual states"), with noise 0.5 mm and 0.02 m/s, arriving per vector with
//! probability γ̄ ∈ {1, 0.9, 0.7, 0.5}. Both estimators use the nominal model at k0 with the wire
//! disturbance as white process noise (σ_d = 20 N) and know the arrival flag. The robust one
//! penalises the sensitivity to (m1, c1, k1), normalised by the ±5 % half-widths, on whitened
//! measurements (`estimation::whiten`). Mismatch: the true collector at each of the 8 corners of
//! the ±5 % (m1, c1, k1) box. RMSE of the posterior estimate over the evaluated spans (one span of
//! warm-up), per state, in m and m/s.

use std::f64::consts::PI;
use std::path::PathBuf;

use dpcs::core::control::estimation::{
    discretize, pantograph_model, whiten, Arrival, ContinuousModel, DiscreteModel, Estimator,
    IntermittentKalman, ModelSensitivity, PantographModelConfig, RobustEstimator, Sensor,
    SensorConfig, Signal,
};
use dpcs::core::control::plant::{augmented_plant, equilibrium, OutputWeights};
use dpcs::core::pantograph::PantographParams;
use nalgebra::{DMatrix, DVector};
use serde::Serialize;

const SPEED_KMH: f64 = 380.0;
const SPAN: f64 = 50.0;
const K0: f64 = 4000.0;
const ALPHA: f64 = 0.10;
const BETA: f64 = 0.05;
const TS: f64 = 1e-3;
const DELAY: f64 = 0.03;
const N_STATES: usize = 6;

/// What the example needs from a plant. The control-oriented plant below implements it; the FEM
/// simulator's pantograph will implement it once it exists (read the pantograph's DOFs minus the
/// nominal equilibrium, and the contact force minus the reference).
trait ObservedPantograph {
    /// Advances one sample period with the applied actuator deviation ũ [N].
    fn advance(&mut self, applied_input: f64);
    /// True deviation `[ỹ1, ỹ1', ỹ2, ỹ2', ỹ3, ỹ3']` from the nominal equilibrium [m, m/s].
    fn state(&self) -> [f64; N_STATES];
    /// True contact-force deviation `Fpc − Fr` [N].
    fn force_deviation(&self) -> f64;
}

/// The three-mass pantograph on the varying-stiffness catenary, integrated exactly per sample.
struct ComPlant {
    params: PantographParams,
    /// Absolute state [y1, y1', y2, y2', y3, y3'].
    x: DVector<f64>,
    /// Nominal equilibrium (absolute) the deviations are taken from.
    x_nominal: DVector<f64>,
    /// Constant forces on m3 (Fl + u0) and m2 (aero) [N].
    lift_plus_u0: f64,
    uplift: f64,
    reference_force: f64,
    speed: f64,
    t: f64,
    wave: bool,
    y1_star: f64,
}

fn stiffness_at(x: f64) -> f64 {
    K0 * (1.0 - ALPHA * (2.0 * PI * x / SPAN).cos() - BETA * (2.0 * PI * 7.0 * x / SPAN).cos())
}

fn irregularity(t: f64) -> f64 {
    [(5.3, 0.4), (8.9, 1.9), (13.7, 4.1)]
        .iter()
        .map(|(f, phi)| 0.3e-3 * (2.0 * PI * f * t + phi).sin())
        .sum()
}

impl ComPlant {
    fn new(nominal: &PantographParams, truth: PantographParams, wave: bool) -> Self {
        let speed = SPEED_KMH / 3.6;
        let uplift = nominal.aero.force(SPEED_KMH);
        let fr = nominal.static_lift + uplift;
        let eq = equilibrium(nominal, K0, fr, uplift).expect("valid nominal pantograph");
        let x_nominal = DVector::from_column_slice(&eq.mechanical_state());
        Self {
            params: truth,
            x: x_nominal.clone(),
            x_nominal,
            lift_plus_u0: nominal.static_lift + eq.u0,
            uplift,
            reference_force: fr,
            speed,
            t: 0.0,
            wave,
            y1_star: eq.y[0],
        }
    }

    /// Extra head force of the trailing pantograph (the LP's wave), documented in the module doc.
    fn wave_force(&self, t: f64) -> f64 {
        if !self.wave {
            return 0.0;
        }
        let fs = self.speed / SPAN;
        let a_w = 0.5 * ALPHA * K0 * self.y1_star;
        a_w * ((2.0 * PI * fs * t + PI / 3.0).cos()
            + 0.5 * (4.0 * PI * fs * t + 2.0 * PI / 3.0).cos())
    }

    fn contact_force(&self) -> f64 {
        stiffness_at(self.speed * self.t) * (self.x[0] - irregularity(self.t))
    }
}

impl ObservedPantograph for ComPlant {
    fn advance(&mut self, applied_input: f64) {
        let k = stiffness_at(self.speed * self.t);
        let g = augmented_plant(&self.params, k, &OutputWeights::default()).expect("valid plant");
        let a = g.a.view((0, 0), (N_STATES, N_STATES)).into_owned();
        // Forces held over the sample: head (wire irregularity + wave), m3 (lift + u0 + ũ), m2 (aero).
        let mut b = DMatrix::zeros(N_STATES, 3);
        b[(1, 0)] = 1.0 / self.params.stages[0].mass;
        b[(5, 1)] = 1.0 / self.params.stages[2].mass;
        b[(3, 2)] = 1.0 / self.params.stages[1].mass;
        let d = discretize(
            &ContinuousModel {
                a,
                b_w: b,
                b_u: DMatrix::zeros(N_STATES, 0),
            },
            TS,
        )
        .expect("valid discretisation");
        let f = DVector::from_column_slice(&[
            k * irregularity(self.t) + self.wave_force(self.t),
            self.lift_plus_u0 + applied_input,
            self.uplift,
        ]);
        self.x = &d.ad * &self.x + &d.bwd * f;
        self.t += TS;
    }
    fn state(&self) -> [f64; N_STATES] {
        let mut s = [0.0; N_STATES];
        for (i, v) in s.iter_mut().enumerate() {
            *v = self.x[i] - self.x_nominal[i];
        }
        s
    }
    fn force_deviation(&self) -> f64 {
        self.contact_force() + self.wave_force(self.t) - self.reference_force
    }
}

fn applied_input(t: f64) -> f64 {
    let s = t - DELAY;
    if s < 0.0 {
        0.0
    } else {
        15.0 * (2.0 * PI * 1.1 * s).sin() + 8.0 * (2.0 * PI * 3.7 * s).sin()
    }
}

/// One simulated truth: states and inputs per step.
struct Truth {
    states: Vec<[f64; N_STATES]>,
    forces: Vec<f64>,
    inputs: Vec<f64>,
}

fn simulate(plant: &mut dyn ObservedPantograph, steps: usize) -> Truth {
    let mut tr = Truth {
        states: Vec::with_capacity(steps + 1),
        forces: Vec::with_capacity(steps + 1),
        inputs: Vec::with_capacity(steps),
    };
    tr.states.push(plant.state());
    tr.forces.push(plant.force_deviation());
    for k in 0..steps {
        let u = applied_input(k as f64 * TS);
        plant.advance(u);
        tr.inputs.push(u);
        tr.states.push(plant.state());
        tr.forces.push(plant.force_deviation());
    }
    tr
}

#[derive(Serialize, Clone, Copy)]
struct Mismatch {
    m1: f64,
    c1: f64,
    k1: f64,
}

#[derive(Serialize)]
struct Row {
    plant: &'static str,
    pantograph: &'static str,
    mismatch: Mismatch,
    arrival: f64,
    estimator: &'static str,
    rmse: Vec<f64>,
}

#[derive(Serialize)]
struct Replay {
    description: &'static str,
    ad: Vec<Vec<f64>>,
    bud: Vec<Vec<f64>>,
    c: Vec<Vec<f64>>,
    /// Full state-noise covariance Bwd Q Bwdᵀ (n×n).
    q: Vec<Vec<f64>>,
    r: Vec<Vec<f64>>,
    x0: Vec<f64>,
    p0: Vec<Vec<f64>>,
    /// inputs[k] is u_k, applied between measurement k and k+1.
    inputs: Vec<Vec<f64>>,
    /// measurements[k] is y_{k+1} (zeros plus noise when not arrived).
    measurements: Vec<Vec<f64>>,
    arrived: Vec<bool>,
    /// estimates[k] is x̂_{k+1|k+1}.
    kalman_estimates: Vec<Vec<f64>>,
    kalman_final_covariance: Vec<Vec<f64>>,
    truth: Vec<Vec<f64>>,
}

fn rows_of(m: &DMatrix<f64>) -> Vec<Vec<f64>> {
    (0..m.nrows())
        .map(|i| m.row(i).iter().copied().collect())
        .collect()
}

struct Setup {
    /// Whitened model and sensitivities (the estimators run on these).
    model: DiscreteModel,
    sens: ModelSensitivity,
    whitener: DMatrix<f64>,
    /// Physical model (for the replay dump).
    physical: DiscreteModel,
    sensor: SensorConfig,
    x0: Vec<f64>,
    p0: DMatrix<f64>,
}

fn setup(nominal: &PantographParams) -> Setup {
    let sensor = SensorConfig {
        channels: (0..3)
            .flat_map(|s| [Signal::Displacement(s), Signal::Velocity(s)])
            .collect(),
        noise_std: vec![0.5e-3, 0.02, 0.5e-3, 0.02, 0.5e-3, 0.02],
        ..Default::default()
    };
    let cfg = PantographModelConfig {
        sample_time: TS,
        stiffness: K0,
        ..Default::default()
    };
    let m = pantograph_model(nominal, &sensor, &cfg).expect("valid estimator model");
    let (model, sens, whitener) = whiten(&m.model, &m.sensitivity).expect("whitening");
    let p0 = DMatrix::from_diagonal(&DVector::from_fn(N_STATES, |i, _| {
        if i % 2 == 0 {
            1e-5
        } else {
            1e-2
        }
    }));
    Setup {
        model,
        sens,
        whitener,
        physical: m.model,
        sensor,
        x0: vec![0.0; N_STATES],
        p0,
    }
}

/// Runs both estimators on one truth with one sensor realisation; returns their RMSE per state
/// over `eval_from..` and, if asked, the replay record of the Kalman filter on the physical model.
fn run_pair(
    s: &Setup,
    truth: &Truth,
    arrival: f64,
    seed: u64,
    lambda: f64,
    eval_from: usize,
    want_replay: bool,
) -> ([Vec<f64>; 2], Option<Replay>) {
    let mut sensor = Sensor::new(
        SensorConfig {
            arrival_probability: arrival,
            seed,
            ..s.sensor.clone()
        },
        3,
    )
    .expect("valid sensor");
    let mut kf = IntermittentKalman::new(s.model.clone(), &s.x0, &s.p0).expect("valid filter");
    let mut rb =
        RobustEstimator::new(s.model.clone(), &s.sens, lambda, &s.x0, &s.p0).expect("valid robust");
    let mut kf_phys = if want_replay {
        Some(IntermittentKalman::new(s.physical.clone(), &s.x0, &s.p0).expect("valid filter"))
    } else {
        None
    };
    let p = s.sensor.channels.len();
    let (mut y, mut yw, mut flags) = (vec![0.0; p], vec![0.0; p], vec![false; p]);
    let mut sq = [vec![0.0; N_STATES], vec![0.0; N_STATES]];
    let mut count = 0usize;
    let mut replay = want_replay.then(|| Replay {
        description: "Kalman filter with intermittent observations on the physical model: \
            for k in 0..N: x = Ad x + Bud u[k]; P = Ad P Adᵀ + Q; if arrived[k]: \
            K = P Cᵀ (C P Cᵀ + R)⁻¹, x += K (y[k] − C x), P −= K C P. estimates[k] is x after step k.",
        ad: rows_of(&s.physical.a),
        bud: rows_of(&s.physical.b_u),
        c: rows_of(&s.physical.c),
        q: rows_of(&s.physical.state_noise()),
        r: rows_of(&s.physical.r),
        x0: s.x0.clone(),
        p0: rows_of(&s.p0),
        inputs: Vec::new(),
        measurements: Vec::new(),
        arrived: Vec::new(),
        kalman_estimates: Vec::new(),
        kalman_final_covariance: Vec::new(),
        truth: Vec::new(),
    });
    for (k, u) in truth.inputs.iter().enumerate() {
        let x_true = &truth.states[k + 1];
        sensor
            .measure(x_true, truth.forces[k + 1], &mut y, &mut flags)
            .expect("sized buffers");
        for (i, v) in yw.iter_mut().enumerate() {
            *v = (0..p).map(|j| s.whitener[(i, j)] * y[j]).sum();
        }
        let arr = if flags[0] {
            Arrival::All
        } else {
            Arrival::None
        };
        kf.step(&[*u], &yw, arr).expect("kalman step");
        rb.step(&[*u], &yw, arr).expect("robust step");
        if let (Some(f), Some(r)) = (kf_phys.as_mut(), replay.as_mut()) {
            f.step(&[*u], &y, arr).expect("kalman step");
            r.inputs.push(vec![*u]);
            r.measurements.push(y.clone());
            r.arrived.push(flags[0]);
            r.kalman_estimates.push(f.estimate().to_vec());
            r.truth.push(x_true.to_vec());
        }
        if k + 1 >= eval_from {
            count += 1;
            for (e, est) in [kf.estimate(), rb.estimate()].iter().enumerate() {
                for i in 0..N_STATES {
                    sq[e][i] += (est[i] - x_true[i]).powi(2);
                }
            }
        }
    }
    if let (Some(f), Some(r)) = (kf_phys.as_ref(), replay.as_mut()) {
        r.kalman_final_covariance = rows_of(f.covariance());
    }
    let rmse = sq.map(|v| v.iter().map(|s| (s / count as f64).sqrt()).collect());
    (rmse, replay)
}

fn main() {
    let mut json = false;
    let mut dump: Option<PathBuf> = None;
    let mut lambda = 1e3;
    let mut spans = 8usize;
    let mut sweep = false;
    let mut args = std::env::args().skip(1);
    while let Some(a) = args.next() {
        match a.as_str() {
            "--json" => json = true,
            "--sweep" => sweep = true,
            "--dump" => dump = args.next().map(PathBuf::from),
            "--lambda" => lambda = args.next().and_then(|v| v.parse().ok()).unwrap_or(lambda),
            "--spans" => spans = args.next().and_then(|v| v.parse().ok()).unwrap_or(spans),
            other => {
                eprintln!(
                    "unknown argument {other}; use --json, --dump DIR, --lambda L, --spans N, --sweep"
                );
                std::process::exit(2);
            }
        }
    }
    let nominal = PantographParams::sss400plus();
    let s = setup(&nominal);
    let rows = compute_rows(&nominal, &s, lambda, spans, dump.as_deref());
    if sweep {
        println!(
            "λ sweep: robust/Kalman RMSE ratio, mean over states and cases (< 1: robust better)"
        );
        for l in [1e1, 1e2, 3e2, 1e3, 3e3, 1e4, 1e5] {
            let r = compute_rows(&nominal, &s, l, spans, None);
            let (m_mis, lo, hi, _) = summary(&r, |x| !is_nominal(&x.mismatch));
            let (m_nom, _, _, _) = summary(&r, |x| is_nominal(&x.mismatch));
            println!(
                "λ = {l:>8.0e}: mismatch {m_mis:.4} (min {lo:.4}, max {hi:.4}), nominal {m_nom:.4}"
            );
        }
        return;
    }
    if json {
        println!(
            "{}",
            serde_json::json!({ "rows": rows, "lambda": lambda, "spans": spans })
        );
        return;
    }
    print_tables(&rows, lambda, spans);
}

/// All rows of the table for one penalty λ; writes `dump/replay.json` (LP, nominal, γ̄ = 0.7) if asked.
fn compute_rows(
    nominal: &PantographParams,
    s: &Setup,
    lambda: f64,
    spans: usize,
    dump: Option<&std::path::Path>,
) -> Vec<Row> {
    let speed = SPEED_KMH / 3.6;
    let steps_per_span = (SPAN / speed / TS).round() as usize;
    let eval_from = steps_per_span;
    let steps = steps_per_span * (spans + 1);

    let mut mismatches = vec![Mismatch {
        m1: 1.0,
        c1: 1.0,
        k1: 1.0,
    }];
    for v in 0..8 {
        let f = |bit: usize| if (v >> bit) & 1 == 1 { 1.05 } else { 0.95 };
        mismatches.push(Mismatch {
            m1: f(0),
            c1: f(1),
            k1: f(2),
        });
    }
    let arrivals = [1.0, 0.9, 0.7, 0.5];
    let mut rows = Vec::new();
    let mut replay_written = false;
    for (pi, (panto, wave)) in [("lp", false), ("tp", true)].into_iter().enumerate() {
        for (mi, mm) in mismatches.iter().enumerate() {
            let mut truth_params = nominal.clone();
            truth_params.stages[0].mass *= mm.m1;
            truth_params.stages[0].damping *= mm.c1;
            truth_params.stages[0].stiffness *= mm.k1;
            let mut plant = ComPlant::new(nominal, truth_params, wave);
            let truth = simulate(&mut plant, steps);
            for (ai, &g) in arrivals.iter().enumerate() {
                let seed = 1000 + (pi * 100 + mi * 10 + ai) as u64;
                let want = dump.is_some() && !replay_written && mi == 0 && g == 0.7;
                let ([kf, rb], replay) = run_pair(s, &truth, g, seed, lambda, eval_from, want);
                if let (Some(dir), Some(r)) = (dump, replay) {
                    if let Err(e) = std::fs::create_dir_all(dir).and_then(|_| {
                        std::fs::write(
                            dir.join("replay.json"),
                            serde_json::to_string(&r).unwrap_or_default(),
                        )
                    }) {
                        eprintln!("cannot write {}: {e}", dir.display());
                        std::process::exit(1);
                    }
                    replay_written = true;
                }
                for (name, rmse) in [("kf", kf), ("robust", rb)] {
                    rows.push(Row {
                        plant: "com",
                        pantograph: panto,
                        mismatch: *mm,
                        arrival: g,
                        estimator: name,
                        rmse,
                    });
                }
            }
        }
    }
    rows
}

fn is_nominal(m: &Mismatch) -> bool {
    m.m1 == 1.0 && m.c1 == 1.0 && m.k1 == 1.0
}

/// Mean over the six states of `a[i] / b[i]`.
fn mean_ratio(a: &[f64], b: &[f64]) -> f64 {
    a.iter().zip(b).map(|(x, y)| x / y).sum::<f64>() / a.len() as f64
}

/// Robust/Kalman RMSE ratio (mean over states), averaged over the cases that pass `keep`,
/// with its min and max. Rows come in (kf, robust) pairs.
fn summary(rows: &[Row], keep: impl Fn(&Row) -> bool) -> (f64, f64, f64, usize) {
    let ratios: Vec<f64> = rows
        .chunks(2)
        .filter(|c| keep(&c[0]))
        .map(|c| mean_ratio(&c[1].rmse, &c[0].rmse))
        .collect();
    let mean = ratios.iter().sum::<f64>() / ratios.len().max(1) as f64;
    let (lo, hi) = ratios
        .iter()
        .fold((f64::INFINITY, f64::NEG_INFINITY), |(a, b), &r| {
            (a.min(r), b.max(r))
        });
    (mean, lo, hi, ratios.len())
}

fn print_tables(rows: &[Row], lambda: f64, spans: usize) {
    println!(
        "Seed case 1 on the control-oriented plant: 380 km/h, {spans} evaluated spans, λ = {lambda}"
    );
    println!("RMSE per state [mm | mm/s]");
    println!(
        "{:<4} {:<17} {:>5} {:<7} {:>6} {:>6} {:>6} | {:>7} {:>7} {:>7}",
        "pan", "mismatch m1/c1/k1", "γ̄", "est", "y1", "y2", "y3", "y1'", "y2'", "y3'"
    );
    for r in rows {
        let m = &r.rmse;
        println!(
            "{:<4} {:<17} {:>5.2} {:<7} {:>6.3} {:>6.3} {:>6.3} | {:>7.2} {:>7.2} {:>7.2}",
            r.pantograph,
            format!(
                "{:.2}/{:.2}/{:.2}",
                r.mismatch.m1, r.mismatch.c1, r.mismatch.k1
            ),
            r.arrival,
            r.estimator,
            m[0] * 1e3,
            m[2] * 1e3,
            m[4] * 1e3,
            m[1] * 1e3,
            m[3] * 1e3,
            m[5] * 1e3
        );
    }
    // How much the mismatch costs the Kalman filter: corner RMSE / nominal RMSE, same γ̄.
    println!("\nKalman RMSE under mismatch / nominal (mean over states and the 8 corners)");
    for panto in ["lp", "tp"] {
        for g in [1.0, 0.9, 0.7, 0.5] {
            let kf = |nom: bool| {
                rows.iter()
                    .filter(move |r| {
                        r.estimator == "kf"
                            && r.pantograph == panto
                            && r.arrival == g
                            && is_nominal(&r.mismatch) == nom
                    })
                    .collect::<Vec<_>>()
            };
            let nom = kf(true);
            let corners = kf(false);
            let mean = corners
                .iter()
                .map(|r| mean_ratio(&r.rmse, &nom[0].rmse))
                .sum::<f64>()
                / corners.len() as f64;
            println!("{panto} γ̄ = {g:.1}: {mean:.4}");
        }
    }
    println!("\nRobust vs Kalman: mean over states of RMSE_robust/RMSE_kf (< 1: robust better)");
    for panto in ["lp", "tp"] {
        for nominal in [true, false] {
            for g in [1.0, 0.9, 0.7, 0.5] {
                let (mean, lo, hi, n) = summary(rows, |r| {
                    r.pantograph == panto && r.arrival == g && is_nominal(&r.mismatch) == nominal
                });
                println!(
                    "{panto} {:<9} γ̄ = {g:.1}: mean {mean:.4} (min {lo:.4}, max {hi:.4}) over {n} cases",
                    if nominal { "nominal" } else { "mismatch" },
                );
            }
        }
    }
}
