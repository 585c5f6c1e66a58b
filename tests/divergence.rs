//! A diverging run stops with `StepError::Diverged` naming the step, the time and the place.

mod common;

use dpcs_core::catenary::WireKind;
use dpcs_core::{simulate_with, step, Model, Place, State, StepError, Workspace};

fn model() -> Model {
    common::single_wire_model(200.0, 0.5)
}

#[test]
fn runaway_actuator_is_reported_with_time_and_stage() {
    let model = model();
    // From t = 0.1 s the actuator pushes with 1e9 N: the frame runs away past the 5 m limit.
    let mut push =
        |_: &Model, s: &State, u: &mut [f64]| u[0] = if s.time >= 0.1 { 1e9 } else { 0.0 };
    let err = simulate_with(&model, &mut push).unwrap_err();
    match err {
        StepError::Diverged {
            step,
            time,
            place,
            value,
            limit,
        } => {
            println!("{err}");
            assert!(time > 0.1 && time < 0.2, "time {time}");
            assert_eq!(step, (time / model.dt()).round() as u64);
            assert_eq!(limit, 5.0);
            assert!(value.abs() > 5.0);
            assert!(
                matches!(place, Place::Pantograph { index: 0, .. }),
                "{place:?}"
            );
        }
        e => panic!("expected Diverged, got {e:?}"),
    }
}

#[test]
fn nan_in_the_state_is_traced_to_its_dof() {
    let model = model();
    let mut state = State::new(&model);
    let mut ws = Workspace::new(&model);
    for _ in 0..10 {
        step(&model, &mut state, &mut ws, &[0.0]).unwrap();
    }
    // Corrupt the wire's displacement at the node nearest x = 30 m.
    let node = model
        .mesh()
        .nodes
        .iter()
        .find(|n| (n.x - 30.0).abs() < 1e-9)
        .unwrap();
    let dof = node.dof_w.unwrap();
    state.q[dof] = f64::NAN;
    let before = state.time;
    let err = step(&model, &mut state, &mut ws, &[0.0]).unwrap_err();
    println!("{err}");
    match err {
        StepError::Diverged {
            step, time, place, ..
        } => {
            assert_eq!(step, 11);
            assert!((time - 11.0 * model.dt()).abs() < 1e-12);
            assert_eq!(
                place,
                Place::Catenary {
                    dof,
                    x: 30.0,
                    wire: WireKind::Contact,
                    rotation: false
                }
            );
        }
        e => panic!("expected Diverged, got {e:?}"),
    }
    // The state is left at the last completed step.
    assert_eq!(state.time, before);
    assert_eq!(state.step, 10);
}

#[test]
fn stepping_past_the_wire_end_is_an_error() {
    let model = model();
    let mut state = State::new(&model);
    let mut ws = Workspace::new(&model);
    // 60 m wire, start at 10 m, 55.6 m/s: off the wire after 0.9 s.
    let mut last = Ok(());
    for _ in 0..1000 {
        last = step(&model, &mut state, &mut ws, &[0.0]);
        if last.is_err() {
            break;
        }
    }
    match last {
        Err(StepError::OffTheWire { pantograph, x, .. }) => {
            assert_eq!(pantograph, 0);
            assert!(x > 60.0);
        }
        other => panic!("expected OffTheWire, got {other:?}"),
    }
}
