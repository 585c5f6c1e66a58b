//! The learning feedforward on the FEM plant: on top of Controller III it converges — the
//! contact-force error it leaves falls from span to span as it learns, where the feedback alone
//! is stationary — and it lowers σ below the feedback alone, by the measured amounts.
//!
//! Set-up: the default line (20 spans of 50 m) at 340 km/h, Controller III designed for
//! [0, 30] ms under the seed's time-varying 0–30 ms delay, the feedforward at its defaults.

use dpcs::core::metrics::LowPass;
use dpcs::run::{run_quiet, RunReport};
use dpcs::scenario::Scenario;

const BASE: &str = "speed_kmh = 340.0\n";
const CONTROL: &str = "
[control]
controller = \"III\"
[control.delay]
kind = \"time_varying\"
min_ms = 0.0
max_ms = 30.0
";

fn run(text: &str) -> RunReport {
    run_quiet(&Scenario::from_toml_str(text).unwrap(), None).unwrap()
}

/// RMS of the 20 Hz low-passed contact force of pantograph `p` about its mean over the whole
/// run, per span the contact point crosses (complete spans only).
fn rms_per_span(r: &RunReport, p: usize, span: f64) -> Vec<f64> {
    let t = &r.result.time;
    let fs = 1.0 / (t[1] - t[0]);
    let trace = &r.result.pantographs[p];
    let f = LowPass::en50318(fs)
        .unwrap()
        .filtfilt(&trace.contact_force)
        .unwrap();
    let mean = f.iter().sum::<f64>() / f.len() as f64;
    let first = (trace.x[0] / span).ceil() as usize;
    let last = (trace.x[trace.x.len() - 1] / span).floor() as usize;
    (first..last)
        .map(|k| {
            let (a, b) = (k as f64 * span, (k + 1) as f64 * span);
            let e: Vec<f64> = trace
                .x
                .iter()
                .zip(&f)
                .filter(|(x, _)| (a..b).contains(*x))
                .map(|(_, v)| (v - mean).powi(2))
                .collect();
            (e.iter().sum::<f64>() / e.len() as f64).sqrt()
        })
        .collect()
}

#[test]
fn feedforward_converges_and_lowers_sigma_below_the_feedback_alone() {
    let (passive, (iii, ff)) = std::thread::scope(|s| {
        let passive = s.spawn(|| run(BASE));
        let iii = s.spawn(|| run(&format!("{BASE}{CONTROL}")));
        let ff = run(&format!("{BASE}{CONTROL}[control.feedforward]\n"));
        (passive.join().unwrap(), (iii.join().unwrap(), ff))
    });
    let reduction = |r: &RunReport, p: usize| {
        100.0 * (1.0 - r.pantographs[p].metrics.std / passive.pantographs[p].metrics.std)
    };
    let r_iii = [reduction(&iii, 0), reduction(&iii, 1)];
    let r_ff = [reduction(&ff, 0), reduction(&ff, 1)];
    println!("SD reduction III {r_iii:?} %, III+FF {r_ff:?} %");
    for p in 0..2 {
        // Learning: the error left by III+FF relative to III alone over the run's first three
        // spans and its last three (measured 0.89 → 0.55 LP, 0.90 → 0.77 TP).
        let (a, b) = (rms_per_span(&ff, p, 50.0), rms_per_span(&iii, p, 50.0));
        let ratio: Vec<f64> = a.iter().zip(&b).map(|(x, y)| x / y).collect();
        let n = ratio.len();
        let early = ratio[..3].iter().sum::<f64>() / 3.0;
        let late = ratio[n - 3..].iter().sum::<f64>() / 3.0;
        println!("pantograph {p}: III+FF / III error per span {ratio:.3?}");
        assert!(
            late < early - 0.1,
            "pantograph {p}: no convergence, ratio {early:.3} → {late:.3}"
        );
        let report = ff.control.as_ref().unwrap().pantographs[p]
            .feedforward
            .as_ref()
            .unwrap();
        assert!(!report.diverged, "pantograph {p}: {report:?}");
        // Lower σ than the feedback alone, by the measured margin.
        assert!(r_ff[p] > r_iii[p] + 10.0, "{r_ff:?} vs {r_iii:?}");
    }
    // The measured reductions (±1 point for other machines' round-off).
    for (got, measured) in [(r_iii, MEASURED_III), (r_ff, MEASURED_FF)] {
        for p in 0..2 {
            assert!(
                (got[p] - measured[p]).abs() < 1.0,
                "pantograph {p}: {got:?} %, measured {measured:?} %"
            );
        }
    }
}

/// Measured SD reductions LP/TP [%] of the set-up above.
const MEASURED_III: [f64; 2] = [14.52, 16.13];
const MEASURED_FF: [f64; 2] = [46.13, 35.57];
