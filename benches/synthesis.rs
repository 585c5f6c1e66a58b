//! Synthesis time of Controllers I, II, III on the SSS400+ control-oriented plant (same set-up as
//! `examples/design_controllers.rs`), γ search included.
//!
//! `full/*` runs the whole search (ε grid {1, 3, 10, 30} + 3 refinements for II; II's ε + 2
//! refinements for III); `fixed_eps/*` only the
//! γ bisection at the ε that the full search picked, for a like-for-like comparison with
//! `benches/cvxpy_synthesis.py --fixed-eps`.
//!
//! ```text
//! OPENBLAS_NUM_THREADS=1 cargo bench --bench synthesis
//! ```

use criterion::{criterion_group, criterion_main, Criterion};
use dpcs::design::{design_scaling, polytopic_plant};
use dpcs_core::control::plant::{stiffness_vertices, OutputWeights};
use dpcs_core::pantograph::PantographParams;
use dpcs_lmi::synth::{
    synthesise, Controller, EpsSearch, ForceLimit, PolytopicPlant, SynthesisSettings,
};
use std::hint::black_box;
use std::time::Duration;

fn plant() -> PolytopicPlant {
    let params = PantographParams::sss400plus();
    let vertices = stiffness_vertices(&params, 3000.0, 5000.0, &OutputWeights::default())
        .expect("valid preset");
    polytopic_plant(&vertices).expect("consistent plant")
}

fn settings() -> SynthesisSettings {
    SynthesisSettings {
        scaling: design_scaling(100.0),
        eps: EpsSearch::Grid {
            values: vec![1.0, 3.0, 10.0, 30.0],
            refine: 3,
        },
        ..Default::default()
    }
}

fn bench(c: &mut Criterion) {
    let plant = plant();
    let force = ForceLimit {
        u_max: vec![100.0],
        rho: 1000.0,
    };
    let base = settings();
    let mut group = c.benchmark_group("synthesis");
    group
        .sample_size(10)
        .warm_up_time(Duration::from_millis(100));
    let mut eps_ii = 15.0;
    let mut gamma_ii = None;
    for (name, ctrl) in [
        ("I", Controller::NoDelay),
        ("II", Controller::ConstantDelay { h: 0.03 }),
        ("III", Controller::IntervalDelay { h1: 0.0, h2: 0.03 }),
    ] {
        // As in the example: III is seeded with II's ε (refined twice) and II's γ (first bracket).
        let base = if name == "III" {
            SynthesisSettings {
                eps: EpsSearch::Grid {
                    values: vec![eps_ii],
                    refine: 2,
                },
                gamma_hint: gamma_ii,
                ..base.clone()
            }
        } else {
            base.clone()
        };
        let full = synthesise(&plant, ctrl, Some(&force), &base).expect("valid input");
        if name == "II" {
            eps_ii = full.eps.unwrap_or(eps_ii);
            gamma_ii = full.gamma;
        }
        group.measurement_time(Duration::from_secs_f64(
            (full.stats.wall_time_s * 12.0).max(1.0),
        ));
        group.bench_function(format!("full/{name}"), |b| {
            b.iter(|| {
                synthesise(black_box(&plant), ctrl, Some(&force), &base).expect("valid input")
            })
        });
        if let Some(eps) = full.eps {
            let fixed = SynthesisSettings {
                eps: EpsSearch::Fixed(eps),
                ..base.clone()
            };
            group.bench_function(format!("fixed_eps/{name}"), |b| {
                b.iter(|| {
                    synthesise(black_box(&plant), ctrl, Some(&force), &fixed).expect("valid input")
                })
            });
        }
    }
    group.finish();
}

criterion_group!(benches, bench);
criterion_main!(benches);
