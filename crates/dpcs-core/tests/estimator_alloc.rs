//! The estimator steps must not allocate once constructed: counted with a global allocator.
//!
//! A program of its own (`harness = false`): the count is process-wide, and libtest's own threads
//! allocate at moments the scheduler decides.

use std::alloc::{GlobalAlloc, Layout, System};
use std::sync::atomic::{AtomicUsize, Ordering};

use dpcs_core::control::estimation::{
    pantograph_model, Arrival, Estimator, IntermittentKalman, PantographModelConfig,
    RobustEstimator, Sensor, SensorConfig, Signal, UnknownArrivalFilter,
};
use dpcs_core::pantograph::PantographParams;
use nalgebra::DMatrix;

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
    estimator_and_sensor_steps_do_not_allocate();
    println!("test estimator_and_sensor_steps_do_not_allocate ... ok");
}

fn estimator_and_sensor_steps_do_not_allocate() {
    let sensor_cfg = SensorConfig {
        channels: vec![
            Signal::Displacement(0),
            Signal::Displacement(2),
            Signal::Velocity(0),
            Signal::ContactForce,
        ],
        noise_std: vec![1e-3, 1e-3, 0.02, 5.0],
        arrival_probability: 0.7,
        ..Default::default()
    };
    let m = pantograph_model(
        &PantographParams::sss400plus(),
        &sensor_cfg,
        &PantographModelConfig::default(),
    )
    .unwrap();
    let n = m.model.n_states();
    let x0 = vec![0.0; n];
    let p0 = DMatrix::identity(n, n) * 1e-4;
    let mut kf = IntermittentKalman::new(m.model.clone(), &x0, &p0).unwrap();
    let mut rb = RobustEstimator::new(m.model.clone(), &m.sensitivity, 5.0, &x0, &p0).unwrap();
    let mut ua = UnknownArrivalFilter::new(m.model.clone(), 0.7, &x0, &p0).unwrap();
    let mut sensor = Sensor::new(sensor_cfg, 3).unwrap();
    let mut y = [0.0; 4];
    let mut flags = [false; 4];
    let state = [1e-3, 0.0, 2e-3, 0.0, 3e-3, 0.0];
    let before = ALLOCATIONS.load(Ordering::SeqCst);
    for k in 0..200 {
        sensor.measure(&state, 3.0, &mut y, &mut flags).unwrap();
        let arrival = match k % 3 {
            0 => Arrival::Channels(&flags),
            1 => Arrival::All,
            _ => Arrival::None,
        };
        let u = [(k as f64 * 0.1).sin()];
        kf.step(&u, &y, arrival).unwrap();
        rb.step(&u, &y, arrival).unwrap();
        ua.step(&u, &y, arrival).unwrap();
    }
    let after = ALLOCATIONS.load(Ordering::SeqCst);
    assert_eq!(after - before, 0, "allocations during 200 steps");
    assert!(kf.estimate().iter().all(|v| v.is_finite()));
}
