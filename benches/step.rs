//! Step cost on the default double-pantograph model (Wuhan–Guangzhou, 20 spans, 0.5 m elements,
//! SSS400+ pair 150 m apart, 360 km/h, dt = 1 ms), against the floor: one banded forward/backward
//! solve (one right-hand side, one chain) with the same effective matrix, measured in the same
//! run, and the step's own solve of it (the band split into four blocks solved side by side). Also the
//! low-rank step on faer's sparse Cholesky (`LinearSolver::Sparse`, the unfolded reference) and
//! its one-RHS solve, the refactoring twin of the low-rank step, and the low-rank step with both
//! collectors' (m1, c1, k1) redrawn in the ±5 % box at every step (the seed's example I); the
//! low-rank steps also on two threads (`step_threads = 2`, the same results to the bit).
//!
//! ```text
//! cargo bench --bench step
//! ```

use criterion::{criterion_group, criterion_main, Criterion};
use dpcs_core::analysis::passage::train_on_catenary;
use dpcs_core::catenary::CatenaryParams;
use dpcs_core::model::collector::{CollectorBox, CollectorSchedule};
use dpcs_core::pantograph::PantographParams;
use dpcs_core::{step, ActiveSetSolver, LinearSolver, Model, State, Workspace};
use std::hint::black_box;

fn model(solver: ActiveSetSolver, varies: bool, linear: LinearSolver, threads: usize) -> Model {
    let cat = CatenaryParams::wuhan_guangzhou()
        .build()
        .expect("preset builds");
    let (mut cfg, _) = train_on_catenary(
        &cat,
        &PantographParams::sss400plus(),
        &[0.0, 150.0],
        8,
        360.0,
    )
    .expect("valid passage");
    cfg.solver = solver;
    cfg.linear_solver = linear;
    cfg.step_threads = threads;
    if varies {
        let bounds = CollectorBox::relative(&PantographParams::sss400plus(), 0.05).expect("box");
        cfg.collector_variation = (0..2)
            .map(|seed| Some(CollectorSchedule::Uniform { bounds, seed }))
            .collect();
    }
    Model::build(&cfg).expect("model builds")
}

/// A state 1 s into the run (pantographs moving, droppers near them active).
fn warm_state(model: &Model, ws: &mut Workspace) -> State {
    let mut s = State::new(model);
    for _ in 0..1000 {
        step(model, &mut s, ws, &[0.0, 0.0]).expect("warm-up");
    }
    s
}

fn bench_step(c: &mut Criterion) {
    let mut g = c.benchmark_group("double_pantograph_360");
    let (low, auto) = (ActiveSetSolver::LowRank, LinearSolver::Auto);
    for (name, solver, varies, linear, threads) in [
        ("step_low_rank", low, false, auto, 1),
        ("step_low_rank_two_threads", low, false, auto, 2),
        ("step_low_rank_sparse", low, false, LinearSolver::Sparse, 1),
        ("step_refactor", ActiveSetSolver::Refactor, false, auto, 1),
        ("step_low_rank_collector_redraw", low, true, auto, 1),
        (
            "step_low_rank_collector_redraw_two_threads",
            low,
            true,
            auto,
            2,
        ),
    ] {
        let m = model(solver, varies, linear, threads);
        let mut ws = Workspace::new(&m);
        let snapshot = warm_state(&m, &mut ws);
        let mut state = snapshot.clone();
        // Stay within the run: rewind every 3000 steps (a cheap clone, amortised).
        g.bench_function(name, |b| {
            b.iter(|| {
                if state.step >= snapshot.step + 3000 {
                    state.clone_from(&snapshot);
                }
                step(&m, &mut state, &mut ws, black_box(&[0.0, 0.0])).expect("step");
            })
        });
    }
    let m = model(ActiveSetSolver::LowRank, false, LinearSolver::Auto, 1);
    let mut buf = m.solve_buffer();
    let source: Vec<f64> = (0..m.n_dof()).map(|i| (i as f64 * 0.1).sin()).collect();
    let mut rhs = source.clone();
    let (nnz_a, nnz_l) = m.matrix_nnz();
    println!(
        "model: {} DOFs, nnz(A lower) = {nnz_a}, nnz(L, sparse) = {nnz_l}, half-bandwidth {:?}, \
         influence radius {:?} DOFs",
        m.n_dof(),
        m.half_bandwidth(),
        m.influence_radius()
    );
    // Fresh right-hand side each time (repeated solves would shrink it into denormals); the
    // copy is a few µs, included.
    g.bench_function("solve_floor", |b| {
        b.iter(|| {
            rhs.copy_from_slice(&source);
            m.solve_effective_in_place(black_box(&mut rhs), &mut buf);
        })
    });
    let mut lanes = Vec::new();
    if m.solve_effective_split_in_place(&mut rhs, &mut lanes) {
        g.bench_function("solve_split", |b| {
            b.iter(|| {
                rhs.copy_from_slice(&source);
                m.solve_effective_split_in_place(black_box(&mut rhs), &mut lanes);
            })
        });
    }
    g.bench_function("solve_floor_sparse", |b| {
        b.iter(|| {
            rhs.copy_from_slice(&source);
            m.solve_effective_sparse_in_place(black_box(&mut rhs), &mut buf);
        })
    });
    g.finish();
}

criterion_group! {
    name = benches;
    config = Criterion::default().sample_size(30);
    targets = bench_step
}
criterion_main!(benches);
