//! Write throughput of the MCAP recorder: one simulated step at the recording rate writes the
//! eleven messages of a double-pantograph run (five per pantograph plus the support uplift).
//! Reports messages per second; the file size per step is printed once.

use std::hint::black_box;
use std::path::Path;

use criterion::{criterion_group, criterion_main, Criterion, Throughput};
use dpcs::core::record::{
    CatenaryUplift, ContactForce, Control, Estimate, Measurement, PantographState, Recorder,
    RecorderOptions,
};

const STEPS: usize = 1000;
const MESSAGES_PER_STEP: usize = 11;

fn record_run(path: &Path, options: RecorderOptions) -> u64 {
    let mut rec = Recorder::create_with_options(path, r#"{"bench":true}"#, options).unwrap();
    let pans = [
        rec.pantograph_channels("/lp").unwrap(),
        rec.pantograph_channels("/tp").unwrap(),
    ];
    let uplift = rec.uplift_channel().unwrap();
    let mut uplift_m = vec![0.0; 21];
    for k in 0..STEPS {
        let t = k as f64 * 1e-3;
        for (p, ch) in pans.iter().enumerate() {
            let f = 110.0 + 30.0 * (t * 37.0 + p as f64).sin();
            rec.write(
                ch.contact_force,
                t,
                &ContactForce {
                    force_n: f,
                    x_m: 100.0 * t,
                },
            )
            .unwrap();
            rec.write(
                ch.state,
                t,
                &PantographState {
                    displacement_m: vec![1e-3 * f, 2e-3 * f, 3e-3 * f],
                    velocity_m_s: vec![0.1 * t, 0.2 * t, 0.3 * t],
                },
            )
            .unwrap();
            rec.write(
                ch.estimate,
                t,
                &Estimate {
                    state: vec![1e-3 * f; 7],
                },
            )
            .unwrap();
            rec.write(
                ch.measurement,
                t,
                &Measurement {
                    arrived: k % 5 != 0,
                    y: vec![f, t],
                },
            )
            .unwrap();
            rec.write(
                ch.control,
                t,
                &Control {
                    command_n: -0.1 * f,
                    applied_n: -0.09 * f,
                    delay_s: 0.03,
                },
            )
            .unwrap();
        }
        for (i, u) in uplift_m.iter_mut().enumerate() {
            *u = 0.05 * (t * 3.0 + i as f64).sin();
        }
        rec.write(
            uplift,
            t,
            &CatenaryUplift {
                uplift_m: uplift_m.clone(),
            },
        )
        .unwrap();
    }
    let out = rec.finish().unwrap();
    std::fs::metadata(out).unwrap().len()
}

fn bench_record(c: &mut Criterion) {
    let dir = std::env::temp_dir().join(format!("dpcs-bench-record-{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    let path = dir.join("bench.mcap");
    let mut group = c.benchmark_group("record");
    group.throughput(Throughput::Elements((STEPS * MESSAGES_PER_STEP) as u64));
    for (name, options) in [
        ("zstd_inline", RecorderOptions::default()),
        (
            "zstd_1_thread",
            RecorderOptions {
                compression_threads: 1,
                ..Default::default()
            },
        ),
    ] {
        let bytes = record_run(&path, options);
        eprintln!(
            "record/{name}: {STEPS} steps x {MESSAGES_PER_STEP} messages -> {bytes} bytes ({:.1} bytes/step)",
            bytes as f64 / STEPS as f64
        );
        group.bench_function(format!("{name}/1000_steps"), |b| {
            b.iter(|| black_box(record_run(&path, options)))
        });
    }
    group.finish();
    let _ = std::fs::remove_dir_all(&dir);
}

criterion_group!(benches, bench_record);
criterion_main!(benches);
