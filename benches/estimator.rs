//! One estimator step (predict + update with an arrived measurement), Kalman and robust, on the
//! pantograph estimator model: 6 states / 3 measurements and 7 states / 6 measurements.
//!
//! `cargo bench --bench estimator` (targets: Kalman < 2 µs, robust < 5 µs per step).

use std::hint::black_box;

use criterion::{criterion_group, criterion_main, Criterion};
use dpcs::core::control::estimation::{
    pantograph_model, Arrival, Estimator, IntermittentKalman, PantographModelConfig,
    RobustEstimator, SensorConfig, Signal, UnknownArrivalFilter,
};
use dpcs::core::pantograph::PantographParams;
use nalgebra::DMatrix;

fn case(
    include_integral: bool,
    channels: Vec<Signal>,
    noise: Vec<f64>,
) -> (
    String,
    dpcs::core::control::estimation::PantographEstimationModel,
) {
    let sensor = SensorConfig {
        channels,
        noise_std: noise,
        ..Default::default()
    };
    let cfg = PantographModelConfig {
        include_integral,
        ..Default::default()
    };
    let m = pantograph_model(&PantographParams::sss400plus(), &sensor, &cfg).expect("model");
    (
        format!("n{}_p{}", m.model.n_states(), m.model.n_outputs()),
        m,
    )
}

fn bench_steps(c: &mut Criterion) {
    let cases = [
        case(
            false,
            vec![
                Signal::Displacement(0),
                Signal::Displacement(1),
                Signal::Displacement(2),
            ],
            vec![1e-3; 3],
        ),
        case(
            true,
            (0..3)
                .flat_map(|s| [Signal::Displacement(s), Signal::Velocity(s)])
                .collect(),
            vec![1e-3, 0.02, 1e-3, 0.02, 1e-3, 0.02],
        ),
    ];
    for (name, m) in cases {
        let n = m.model.n_states();
        let p = m.model.n_outputs();
        let x0 = vec![0.0; n];
        let p0 = DMatrix::identity(n, n) * 1e-4;
        let y: Vec<f64> = (0..p).map(|i| 1e-3 * (i as f64 + 1.0)).collect();
        let mut kf = IntermittentKalman::new(m.model.clone(), &x0, &p0).expect("kf");
        c.bench_function(&format!("kalman_step_{name}"), |b| {
            b.iter(|| {
                kf.step(black_box(&[1.0]), black_box(&y), Arrival::All)
                    .expect("step")
            })
        });
        let mut rb =
            RobustEstimator::new(m.model.clone(), &m.sensitivity, 1.0, &x0, &p0).expect("robust");
        c.bench_function(
            &format!("robust_step_{name}_m{}", m.sensitivity.n_parameters()),
            |b| {
                b.iter(|| {
                    rb.step(black_box(&[1.0]), black_box(&y), Arrival::All)
                        .expect("step")
                })
            },
        );
        let mut ua = UnknownArrivalFilter::new(m.model.clone(), 0.7, &x0, &p0).expect("ua");
        c.bench_function(&format!("unknown_arrival_step_{name}"), |b| {
            b.iter(|| {
                ua.step(black_box(&[1.0]), black_box(&y), Arrival::All)
                    .expect("step")
            })
        });
    }
}

criterion_group!(benches, bench_steps);
criterion_main!(benches);
