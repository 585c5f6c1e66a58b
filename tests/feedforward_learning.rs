//! The learning law of `dpcs::core::control::feedforward` on a linear plant with a known periodic disturbance and
//! an input delay (an independent RK4 simulation of the pantograph on a spring+dashpot wire):
//! it converges when the loop-path model is right, diverges — and is detected, reported and
//! stopped — where the model's phase error passes 90°, and the anti-windup holds the command at
//! the actuator bound.

use std::f64::consts::PI;

use dpcs::core::control::feedforward::{
    FeedforwardSettings, HarmonicLearner, HarmonicStatus, PathModel,
};
use dpcs::core::control::plant::{augmented_plant, OutputWeights};
use dpcs::core::pantograph::PantographParams;

const K: f64 = 4000.0;
const CW: f64 = 300.0;
const SPEED: f64 = 100.0;
const SPAN: f64 = 50.0;
const TS: f64 = 1e-3;
const DELAY: f64 = 0.03;

/// Disturbance on the head (wire force variation) at position x: span harmonics 1–6.
fn disturbance(x: f64, scale: f64) -> f64 {
    let phi = 2.0 * PI * x / SPAN;
    let amp = [8.0, 5.0, 3.0, 4.0, 6.0, 3.0];
    let ph = [0.3, 1.1, -0.7, 2.0, -2.5, 0.9];
    scale
        * (0..6)
            .map(|i| amp[i] * ((i as f64 + 1.0) * phi + ph[i]).cos())
            .sum::<f64>()
}

struct Run {
    /// Force error RMS over the first and the last two spans [N].
    rms_first: f64,
    rms_last: f64,
    /// Largest |command before saturation| over the last half [N].
    max_command: f64,
    /// Largest |applied force| [N].
    max_applied: f64,
    learner: HarmonicLearner,
}

/// Pantograph on k + c_w·s, input delay DELAY, K = 0, the learner in the loop for `spans` spans.
fn run(learner: HarmonicLearner, spans: usize, scale: f64, u_max: f64, anti_windup: bool) -> Run {
    let p = PantographParams::sss400plus();
    let plant = augmented_plant(&p, K, &OutputWeights::default()).unwrap();
    let m1 = p.stages[0].mass;
    let mut a = [[0.0; 6]; 6];
    for (i, row) in a.iter_mut().enumerate() {
        for (j, v) in row.iter_mut().enumerate() {
            *v = plant.a[(i, j)];
        }
    }
    a[1][1] -= CW / m1;
    let b_u = 1.0 / p.stages[2].mass;
    let deriv = |x: &[f64; 6], u: f64, d: f64| {
        let mut dx = [0.0; 6];
        for i in 0..6 {
            dx[i] = (0..6).map(|j| a[i][j] * x[j]).sum();
        }
        dx[1] += d / m1;
        dx[5] += b_u * u;
        dx
    };
    let mut learner = learner;
    let mut x = [0.0; 6];
    let n_delay = (DELAY / TS).round() as usize;
    let mut queue = vec![0.0; n_delay + 1];
    let steps = (spans as f64 * SPAN / SPEED / TS) as usize;
    let span_steps = (SPAN / SPEED / TS) as usize;
    let sub = 10;
    let h = TS / sub as f64;
    let (mut s_first, mut n_first, mut s_last, mut n_last) = (0.0, 0, 0.0, 0);
    let (mut max_command, mut max_applied) = (0.0f64, 0.0f64);
    let mut rng = 12345u64;
    for j in 0..steps {
        let t = j as f64 * TS;
        let pos = SPEED * t;
        let force = K * x[0] + CW * x[1] - disturbance(pos, scale);
        // Force sensor: 2 N noise, 10 % lost.
        rng = rng
            .wrapping_mul(6364136223846793005)
            .wrapping_add(1442695040888963407);
        let r1 = (rng >> 11) as f64 / (1u64 << 53) as f64;
        rng = rng
            .wrapping_mul(6364136223846793005)
            .wrapping_add(1442695040888963407);
        let r2 = (rng >> 11) as f64 / (1u64 << 53) as f64;
        let noise = 2.0 * 3f64.sqrt() * (2.0 * r2 - 1.0);
        let reading = (r1 < 0.9).then_some(force + noise);
        let command = learner.output(pos);
        let applied_cmd = command.clamp(-u_max, u_max);
        let saturated = anti_windup && command.abs() >= u_max;
        learner.update(pos, t, reading, saturated);
        if std::env::var("FF_DEBUG").is_ok() && j % span_steps == 0 {
            let hs = learner.harmonics();
            println!(
                "t {t:.2}: amps {:?}",
                hs.iter()
                    .map(|h| (h.last_amplitude * 100.0).round() / 100.0)
                    .collect::<Vec<_>>()
            );
        }
        if j < 2 * span_steps {
            s_first += force * force;
            n_first += 1;
        }
        if j >= steps - 2 * span_steps {
            s_last += force * force;
            n_last += 1;
        }
        if j >= steps / 2 {
            max_command = max_command.max(command.abs());
        }
        queue.push(applied_cmd);
        let u = queue.remove(0);
        max_applied = max_applied.max(u.abs());
        for k in 0..sub {
            let tt = t + k as f64 * h;
            let d0 = disturbance(SPEED * tt, scale);
            let dm = disturbance(SPEED * (tt + h / 2.0), scale);
            let d1 = disturbance(SPEED * (tt + h), scale);
            let k1 = deriv(&x, u, d0);
            let x2: [f64; 6] = std::array::from_fn(|i| x[i] + h / 2.0 * k1[i]);
            let k2 = deriv(&x2, u, dm);
            let x3: [f64; 6] = std::array::from_fn(|i| x[i] + h / 2.0 * k2[i]);
            let k3 = deriv(&x3, u, dm);
            let x4: [f64; 6] = std::array::from_fn(|i| x[i] + h * k3[i]);
            let k4 = deriv(&x4, u, d1);
            for i in 0..6 {
                x[i] += h / 6.0 * (k1[i] + 2.0 * k2[i] + 2.0 * k3[i] + k4[i]);
            }
        }
    }
    Run {
        rms_first: (s_first / n_first as f64).sqrt(),
        rms_last: (s_last / n_last as f64).sqrt(),
        max_command,
        max_applied,
        learner,
    }
}

fn learner(
    settings: &FeedforwardSettings,
    model: &PathModel,
    reference: Option<&PathModel>,
) -> HarmonicLearner {
    learner_with_bound(settings, 100.0, model, reference)
}

fn learner_with_bound(
    settings: &FeedforwardSettings,
    u_max: f64,
    model: &PathModel,
    reference: Option<&PathModel>,
) -> HarmonicLearner {
    HarmonicLearner::new(
        settings,
        u_max,
        &PantographParams::sss400plus(),
        &[0.0; 7],
        DELAY + TS,
        SPEED,
        SPAN,
        TS,
        model,
        reference,
    )
    .unwrap()
}

/// The force error RMS over the last two spans with (practically) no learning.
fn passive_rms(spans: usize, scale: f64) -> f64 {
    let s = FeedforwardSettings {
        learning_rate: 1e-9,
        ..Default::default()
    };
    run(
        learner(&s, &PathModel::spring_dashpot(K, CW), None),
        spans,
        scale,
        100.0,
        true,
    )
    .rms_last
}

#[test]
fn converges_with_the_right_loop_path_model() {
    let s = FeedforwardSettings {
        learning_rate: std::env::var("FF_MU")
            .ok()
            .and_then(|v| v.parse().ok())
            .unwrap_or(1.0),
        ..Default::default()
    };
    let l = learner(&s, &PathModel::spring_dashpot(K, CW), None);
    assert_eq!(l.harmonics().len(), 6, "harmonics up to 12 Hz at 2 Hz");
    for h in l.harmonics() {
        println!(
            "{:.0} Hz: |T̂| {:.3}, arg {:.0}°",
            h.frequency_hz, h.model_gain, h.model_phase_deg
        );
    }
    let r = run(l, 16, 1.0, 100.0, true);
    for h in r.learner.harmonics() {
        println!(
            "{:.0} Hz: {:?}, |c| {:.1}, last amplitude {:.3}",
            h.frequency_hz,
            h.status,
            (h.coefficient[0].powi(2) + h.coefficient[1].powi(2)).sqrt(),
            h.last_amplitude
        );
    }
    let passive = passive_rms(16, 1.0);
    println!(
        "rms passive {passive:.3} N, first spans {:.3} N, last spans {:.3} N",
        r.rms_first, r.rms_last
    );
    // The force error is the periodic part (learnable) plus nothing else: the sensor noise does
    // not enter the plant. 16 spans at μ = 1/s are 8 e-folds at zero phase error.
    assert!(
        r.rms_last < 0.05 * passive,
        "learning did not converge: rms {passive} → {}",
        r.rms_last
    );
    for h in r.learner.harmonics() {
        assert_eq!(h.status, HarmonicStatus::Learning, "harmonic {}", h.n);
        assert!(
            h.last_amplitude < 0.6,
            "harmonic {} left {} N",
            h.n,
            h.last_amplitude
        );
    }
    assert!(r.max_applied <= 100.0);
}

#[test]
fn diverges_where_the_phase_error_passes_90_degrees_and_is_stopped() {
    let s = FeedforwardSettings::default();
    // Model without the delay: phase error ω·τ = 2π·f·0.031 s → 22°, 45°, 67°, 89°, 112°, 134°
    // at 2–12 Hz; harmonics 5 and 6 diverge.
    let wrong = |s: &FeedforwardSettings| {
        HarmonicLearner::new(
            s,
            100.0,
            &PantographParams::sss400plus(),
            &[0.0; 7],
            0.0,
            SPEED,
            SPAN,
            TS,
            &PathModel::spring_dashpot(K, CW),
            None,
        )
        .unwrap()
    };
    let r = run(wrong(&s), 24, 1.0, 100.0, true);
    let reports = r.learner.harmonics();
    for h in &reports {
        println!(
            "{:.0} Hz: {:?}, last amplitude {:.3}",
            h.frequency_hz, h.status, h.last_amplitude
        );
    }
    for h in &reports {
        // The true path has the 31 ms delay and the 1 ms hold (≈ 0.5 ms more) the model lacks.
        let true_error = 360.0 * h.frequency_hz * (DELAY + 1.5 * TS);
        let diverged = matches!(h.status, HarmonicStatus::Diverged { .. });
        if let HarmonicStatus::Diverged {
            amplitude,
            reference,
            time,
        } = h.status
        {
            assert!(amplitude > 3.0 * reference);
            assert!(time > 0.0 && time < 12.0);
            assert_eq!(h.coefficient, [0.0, 0.0], "a stopped harmonic is zeroed");
        }
        assert!(
            !matches!(h.status, HarmonicStatus::Dropped { .. }),
            "no reference, nothing dropped"
        );
        // Beyond 90° the harmonic must be caught; well inside it must keep learning. Between
        // 60° and 100° the learning is marginal (rate μ·cos of the error) and the cross terms of
        // the diverging neighbours can tip it either way.
        if true_error > 100.0 {
            assert!(
                diverged,
                "harmonic {} (phase error {true_error:.0}°) not detected",
                h.n
            );
        }
        if true_error < 60.0 {
            assert!(
                !diverged,
                "harmonic {} (phase error {true_error:.0}°) flagged",
                h.n
            );
            assert!(
                h.last_amplitude < 1.0,
                "harmonic {} left {} N",
                h.n,
                h.last_amplitude
            );
        }
    }
    assert!(r.learner.diverged());
    // Stopped: the run ends bounded, the stable harmonics learnt.
    assert!(
        r.rms_last < r.rms_first,
        "rms {} → {}",
        r.rms_first,
        r.rms_last
    );
    // With the true path as the reference the check drops exactly those harmonics up front.
    let checked = HarmonicLearner::new(
        &s,
        100.0,
        &PantographParams::sss400plus(),
        &[0.0; 7],
        0.0,
        SPEED,
        SPAN,
        TS,
        &PathModel::spring_dashpot(K, CW),
        Some(&PathModel::spring_dashpot(K, CW)),
    )
    .unwrap();
    // Same model as reference, zero delay in both: the check sees no error …
    assert!(checked
        .harmonics()
        .iter()
        .all(|h| h.phase_error_deg.abs() < 1e-9));
    // … while a reference with the dashpot against a spring-only model shows the dashpot's phase.
    let spring_only = learner(
        &s,
        &PathModel::spring_dashpot(K, 0.0),
        Some(&PathModel::spring_dashpot(K, CW)),
    );
    let margins: Vec<f64> = spring_only
        .harmonics()
        .iter()
        .map(|h| h.phase_margin_deg)
        .collect();
    assert!(margins.iter().all(|m| *m < 90.0), "{margins:?}");
}

#[test]
fn anti_windup_holds_the_command_at_the_bound() {
    let s = FeedforwardSettings {
        coefficient_cap_n: 200.0,
        ..Default::default()
    };
    let u_max = 20.0;
    // Disturbance 4× larger: cancelling it needs far more than 20 N.
    let passive = passive_rms(16, 4.0);
    let with = run(
        learner_with_bound(&s, u_max, &PathModel::spring_dashpot(K, CW), None),
        16,
        4.0,
        u_max,
        true,
    );
    println!(
        "budget: max command {:.2} N, rms {passive:.2} → {:.2} N",
        with.max_command, with.rms_last
    );
    assert!(with.max_applied <= u_max);
    // The budget Σ|cₙ| ≤ 0.8·u_max bounds the feedforward at every phase …
    assert!(
        with.max_command <= s.budget_fraction * u_max + 1e-9,
        "anti-windup: command {} N against u_max {u_max}",
        with.max_command
    );
    // … it is active (the learner would want more: Σ|cₙ| sits at the budget) and still buys a
    // reduction.
    let total: f64 = with
        .learner
        .coefficients()
        .iter()
        .map(|c| c[0].hypot(c[1]))
        .sum();
    assert!(total > 0.95 * s.budget_fraction * u_max, "Σ|c| = {total}");
    assert!(
        with.rms_last < 0.95 * passive,
        "rms {passive} → {}",
        with.rms_last
    );
    // Freezing on saturation alone (no budget: the learner told of a huge bound) winds up: updates
    // at unsaturated phases keep raising the peak at the others.
    let freeze_only = run(
        learner_with_bound(&s, 1e6, &PathModel::spring_dashpot(K, CW), None),
        16,
        4.0,
        u_max,
        true,
    );
    println!(
        "freeze only: max command {:.1} N, frozen {} steps",
        freeze_only.max_command,
        freeze_only.learner.frozen_steps()
    );
    assert!(freeze_only.learner.frozen_steps() > 0);
    assert!(
        freeze_only.max_command > 2.0 * u_max,
        "without the budget: command {} N",
        freeze_only.max_command
    );
}

#[test]
fn a_warm_start_carries_the_learning_across_passages() {
    let s = FeedforwardSettings::default();
    let model = PathModel::spring_dashpot(K, CW);
    let first = run(learner(&s, &model, None), 16, 1.0, 100.0, true);
    let mut second = learner(&s, &model, None);
    second.warm_start(&first.learner.coefficients());
    let r = run(second, 4, 1.0, 100.0, true);
    let cold = run(learner(&s, &model, None), 4, 1.0, 100.0, true);
    println!(
        "first two spans: cold {:.3} N, warm {:.3} N",
        cold.rms_first, r.rms_first
    );
    // The second passage starts near where the first ended; its first two spans still carry the
    // pantograph's start transient (state at rest, feedforward at full amplitude): measured 1.05 N
    // warm against 4.39 N cold.
    assert!(
        r.rms_first < 0.3 * cold.rms_first,
        "warm {} vs cold {}",
        r.rms_first,
        cold.rms_first
    );
}

/// The learner at rate `mu` exactly (no automatic lowering) on the test plant's model path.
fn learner_at(mu: f64) -> HarmonicLearner {
    let s = FeedforwardSettings {
        learning_rate: mu,
        min_modulus_margin: 0.0,
        ..Default::default()
    };
    learner(&s, &PathModel::spring_dashpot(K, CW), None)
}

#[test]
fn the_learning_loop_margin_predicts_which_rates_are_stable() {
    // The learner as a bank of resonators (`learner_compensator`): the loop T·C reaches −1 at
    // the first unstable rate μ*. Scan μ upward on a 2^(1/8) grid for the first rate whose
    // modulus margin falls below 0.02.
    let mut margins = Vec::new();
    let mut mu_star = None;
    for k in 0..64 {
        let mu = 0.125 * 2f64.powf(f64::from(k) / 8.0);
        let m = learner_at(mu).rate().margin;
        margins.push((mu, m.modulus_margin));
        if m.modulus_margin < 0.02 {
            mu_star = Some(mu);
            break;
        }
    }
    println!("μ, modulus margin: {margins:?}");
    let mu_star = mu_star.expect("the learning loop loses its margin at some rate below 30/s");
    // The margin falls with μ from ≈ 1 (model = plant, no phase error) …
    assert!(margins[0].1 > 0.9, "{margins:?}");
    // … and the independent RK4 simulation (delayed plant, sampled learner, sensor noise and
    // loss) agrees: half the critical rate converges, twice it does not (the divergence watch
    // catches it).
    let slow = run(learner_at(0.5 * mu_star), 24, 1.0, 100.0, true);
    let fast = run(learner_at(2.0 * mu_star), 24, 1.0, 100.0, true);
    let passive = passive_rms(24, 1.0);
    println!(
        "μ* = {mu_star:.2}/s: rms passive {passive:.2}, at μ*/2 {:.3}, at 2μ* {:.3} (diverged: {} / {})",
        slow.rms_last,
        fast.rms_last,
        slow.learner.diverged(),
        fast.learner.diverged()
    );
    assert!(!slow.learner.diverged());
    assert!(
        slow.rms_last < 0.1 * passive,
        "{} vs {passive}",
        slow.rms_last
    );
    assert!(fast.learner.diverged() || fast.rms_last > passive);
    // The automatic rate keeps the default margin and lies below μ*.
    let auto = learner(
        &FeedforwardSettings {
            learning_rate: 8.0,
            ..Default::default()
        },
        &PathModel::spring_dashpot(K, CW),
        None,
    );
    let r = auto.rate();
    let wanted = FeedforwardSettings::default().min_modulus_margin;
    assert!(r.margin_met && r.margin.modulus_margin >= wanted, "{r:?}");
    assert!(r.mu < mu_star, "{r:?}");
}
