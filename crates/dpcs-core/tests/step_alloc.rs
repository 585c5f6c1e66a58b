//! `step` must not allocate once the model and workspace exist — with and without time-varying
//! collectors, on both active-set solvers, on one thread and on two. Counted with a global allocator.
//!
//! A program of its own (`harness = false`): the count is process-wide, and libtest's own threads
//! (the runner that waits on its test threads, output capture) allocate at moments the scheduler
//! decides, so under load they landed inside the counting window. Here the only threads are this
//! one and the step's helper.

use std::alloc::{GlobalAlloc, Layout, System};
use std::sync::atomic::{AtomicUsize, Ordering};

use dpcs_core::catenary::single_wire::SingleWire;
use dpcs_core::catenary::CatenaryMesh;
use dpcs_core::model::collector::{CollectorBox, CollectorSchedule};
use dpcs_core::pantograph::PantographParams;
use dpcs_core::{step, ActiveSetSolver, Model, PantographSetup, SimConfig, State, Workspace};

struct Counting;
static ALLOCATIONS: AtomicUsize = AtomicUsize::new(0);

unsafe impl GlobalAlloc for Counting {
    unsafe fn alloc(&self, layout: Layout) -> *mut u8 {
        ALLOCATIONS.fetch_add(1, Ordering::SeqCst);
        unsafe { System.alloc(layout) }
    }
    unsafe fn dealloc(&self, ptr: *mut u8, layout: Layout) {
        unsafe { System.dealloc(ptr, layout) }
    }
}

#[global_allocator]
static GLOBAL: Counting = Counting;

fn main() {
    steps_do_not_allocate();
    println!("test steps_do_not_allocate ... ok");
    if std::thread::available_parallelism().map_or(1, |n| n.get()) < 2 {
        // The step takes no helper where the process may use one CPU only.
        println!(
            "test two_thread_steps_do_not_allocate ... skipped: this process may use one CPU only"
        );
    } else {
        two_thread_steps_do_not_allocate();
        println!("test two_thread_steps_do_not_allocate ... ok");
    }
}

fn steps_do_not_allocate() {
    let mesh = wire(80.0, 160);
    let p = PantographParams::sss400plus();
    let pantos = vec![
        PantographSetup {
            params: p.clone(),
            x0: 25.0,
        },
        PantographSetup {
            params: p.clone(),
            x0: 10.0,
        },
    ];
    for solver in [ActiveSetSolver::LowRank, ActiveSetSolver::Refactor] {
        for varies in [false, true] {
            let mut cfg = SimConfig::new(mesh.clone(), pantos.clone(), 200.0, 0.5);
            cfg.solver = solver;
            if varies {
                let bounds = CollectorBox::relative(&p, 0.05).unwrap();
                cfg.collector_variation = vec![
                    Some(CollectorSchedule::Uniform { bounds, seed: 1 }),
                    Some(CollectorSchedule::Uniform { bounds, seed: 2 }),
                ];
            }
            let n = allocations_in_steps(&cfg, 1);
            assert_eq!(n, 0, "{solver:?}, variation {varies}: {n} allocations");
        }
    }
}

/// The two-thread step hands its halves over without allocating either (a wire long enough for
/// the split solve: 600 elements, 1 200 catenary DOFs).
fn two_thread_steps_do_not_allocate() {
    let mesh = wire(300.0, 600);
    let p = PantographParams::sss400plus();
    let pantos = [60.0, 40.0]
        .map(|x0| PantographSetup {
            params: p.clone(),
            x0,
        })
        .to_vec();
    let cfg = SimConfig::new(mesh, pantos, 200.0, 0.5);
    let n = allocations_in_steps(&cfg, 2);
    assert_eq!(n, 0, "two threads: {n} allocations");
}

/// A single tensioned wire of `length` [m] in `n_elements` elements.
fn wire(length: f64, n_elements: usize) -> CatenaryMesh {
    SingleWire {
        length,
        n_elements,
        ei: 195.0,
        tension: 20e3,
        density: 1.35,
    }
    .build()
    .unwrap()
}

/// Allocations during 300 steps of `cfg` (after 10 warm-up steps) on `threads` step threads;
/// checks that the step ran on that many and that both pantographs stayed in contact.
fn allocations_in_steps(cfg: &SimConfig, threads: usize) -> usize {
    let mut cfg = cfg.clone();
    cfg.step_threads = threads;
    let model = Model::build(&cfg).unwrap();
    let mut state = State::new(&model);
    let mut ws = Workspace::new(&model);
    assert_eq!(ws.step_threads(), threads);
    for _ in 0..10 {
        step(&model, &mut state, &mut ws, &[1.0, -1.0]).unwrap();
    }
    let before = ALLOCATIONS.load(Ordering::SeqCst);
    for _ in 0..300 {
        step(&model, &mut state, &mut ws, &[1.0, -1.0]).unwrap();
    }
    let n = ALLOCATIONS.load(Ordering::SeqCst) - before;
    assert!(state.contacts.iter().all(|c| c.force > 0.0));
    n
}
