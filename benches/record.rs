//! Write throughput of the MCAP recorder. One simulated step at the recording rate writes the
//! eleven messages of a double-pantograph run (five per pantograph plus the support uplift).
//!
//! - `steps`: the write loop alone, 1000 steps into an open recorder (create and finish excluded),
//!   i.e. the per-step cost a simulator pays while recording;
//! - `run`: a whole 1000-step recording including create, summary, fsync and rename.
//!
//! - `json_only`: the same messages serialised into a reused buffer, the JSON floor of `steps`.
//!
//! Throughput is in messages; the file size per step is printed once per configuration.

use std::hint::black_box;
use std::path::Path;
use std::time::{Duration, Instant};

use criterion::{criterion_group, criterion_main, Criterion, Throughput};
use dpcs::core::record::{
    CatenaryUplift, ContactForce, Control, Estimate, Measurement, PantographChannels,
    PantographState, Recorder, RecorderOptions,
};

const STEPS: usize = 1000;
const MESSAGES_PER_STEP: usize = 11;

struct Run {
    rec: Recorder,
    pans: [PantographChannels; 2],
    uplift: dpcs::core::record::ChannelId,
    uplift_m: Vec<f64>,
    next_step: usize,
}

impl Run {
    fn create(path: &Path, options: RecorderOptions) -> Self {
        let mut rec = Recorder::create_with_options(path, r#"{"bench":true}"#, options).unwrap();
        let pans = [
            rec.pantograph_channels("/lp").unwrap(),
            rec.pantograph_channels("/tp").unwrap(),
        ];
        let uplift = rec.uplift_channel().unwrap();
        Self {
            rec,
            pans,
            uplift,
            uplift_m: vec![0.0; 21],
            next_step: 0,
        }
    }

    /// Writes the next `STEPS` steps at 1 kHz.
    fn write_steps(&mut self) {
        for k in self.next_step..self.next_step + STEPS {
            let t = k as f64 * 1e-3;
            for (p, ch) in self.pans.iter().enumerate() {
                let f = 110.0 + 30.0 * (t * 37.0 + p as f64).sin();
                let rec = &mut self.rec;
                rec.write(
                    ch.contact_force,
                    t,
                    &ContactForce {
                        force_n: f,
                        x_m: 100.0 * t,
                    },
                )
                .unwrap();
                let state = PantographState {
                    displacement_m: vec![1e-3 * f, 2e-3 * f, 3e-3 * f],
                    velocity_m_s: vec![0.1 * t, 0.2 * t, 0.3 * t],
                };
                rec.write(ch.state, t, &state).unwrap();
                rec.write(
                    ch.estimate,
                    t,
                    &Estimate {
                        state: vec![1e-3 * f; 7],
                    },
                )
                .unwrap();
                let y = Measurement {
                    y: vec![f, t],
                    arrived: vec![k % 5 != 0; 2],
                    force_n: f,
                    force_arrived: k % 5 != 0,
                };
                rec.write(ch.measurement, t, &y).unwrap();
                let u = Control {
                    command_n: -0.1 * f,
                    saturated_n: -0.1 * f,
                    applied_n: -0.09 * f,
                    delay_s: 0.03,
                    feedforward_n: 0.0,
                };
                rec.write(ch.control, t, &u).unwrap();
            }
            for (i, u) in self.uplift_m.iter_mut().enumerate() {
                *u = 0.05 * (t * 3.0 + i as f64).sin();
            }
            let uplift = CatenaryUplift {
                uplift_m: self.uplift_m.clone(),
            };
            self.rec.write(self.uplift, t, &uplift).unwrap();
        }
        self.next_step += STEPS;
    }

    fn finish(self) -> u64 {
        let out = self.rec.finish().unwrap();
        std::fs::metadata(out).unwrap().len()
    }
}

fn bench_record(c: &mut Criterion) {
    let dir = std::env::temp_dir().join(format!("dpcs-bench-record-{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    let path = dir.join("bench.mcap");
    let mut group = c.benchmark_group("record");
    group.throughput(Throughput::Elements((STEPS * MESSAGES_PER_STEP) as u64));
    group.bench_function("json_only", |b| {
        let mut buf = Vec::with_capacity(1 << 12);
        let mut uplift_m = vec![0.0; 21];
        b.iter(|| {
            for k in 0..STEPS {
                let t = k as f64 * 1e-3;
                for p in 0..2 {
                    let f = 110.0 + 30.0 * (t * 37.0 + p as f64).sin();
                    let state = PantographState {
                        displacement_m: vec![1e-3 * f, 2e-3 * f, 3e-3 * f],
                        velocity_m_s: vec![0.1 * t, 0.2 * t, 0.3 * t],
                    };
                    buf.clear();
                    serde_json::to_writer(
                        &mut buf,
                        &ContactForce {
                            force_n: f,
                            x_m: 100.0 * t,
                        },
                    )
                    .unwrap();
                    serde_json::to_writer(&mut buf, &state).unwrap();
                    serde_json::to_writer(
                        &mut buf,
                        &Estimate {
                            state: vec![1e-3 * f; 7],
                        },
                    )
                    .unwrap();
                    let y = Measurement {
                        y: vec![f, t],
                        arrived: vec![k % 5 != 0; 2],
                        force_n: f,
                        force_arrived: k % 5 != 0,
                    };
                    serde_json::to_writer(&mut buf, &y).unwrap();
                    let u = Control {
                        command_n: -0.1 * f,
                        saturated_n: -0.1 * f,
                        applied_n: -0.09 * f,
                        delay_s: 0.03,
                        feedforward_n: 0.0,
                    };
                    serde_json::to_writer(&mut buf, &u).unwrap();
                    black_box(&buf);
                }
                for (i, u) in uplift_m.iter_mut().enumerate() {
                    *u = 0.05 * (t * 3.0 + i as f64).sin();
                }
                buf.clear();
                let uplift = CatenaryUplift {
                    uplift_m: uplift_m.clone(),
                };
                serde_json::to_writer(&mut buf, &uplift).unwrap();
                black_box(&buf);
            }
        })
    });
    for (name, options) in [
        ("zstd_level_1_inline", RecorderOptions::default()),
        (
            "zstd_1_thread",
            RecorderOptions {
                compression_threads: 1,
                ..Default::default()
            },
        ),
        (
            "zstd_level_3",
            RecorderOptions {
                zstd_level: 3,
                ..Default::default()
            },
        ),
    ] {
        let mut run = Run::create(&path, options);
        run.write_steps();
        let bytes = run.finish();
        eprintln!(
            "record/{name}: {STEPS} steps x {MESSAGES_PER_STEP} messages -> {bytes} bytes \
             ({:.1} bytes/step)",
            bytes as f64 / STEPS as f64
        );
        group.bench_function(format!("steps/{name}"), |b| {
            b.iter_custom(|iters| {
                // One long recording; only the write loop is timed.
                let mut run = Run::create(&path, options);
                let mut spent = Duration::ZERO;
                for _ in 0..iters {
                    let start = Instant::now();
                    run.write_steps();
                    spent += start.elapsed();
                }
                black_box(run.finish());
                spent
            })
        });
        group.bench_function(format!("run/{name}"), |b| {
            b.iter(|| {
                let mut run = Run::create(&path, options);
                run.write_steps();
                black_box(run.finish())
            })
        });
    }
    group.finish();
    let _ = std::fs::remove_dir_all(&dir);
}

criterion_group!(benches, bench_record);
criterion_main!(benches);
