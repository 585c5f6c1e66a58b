//! Bad input to the closed loop: typed errors naming the field.

mod common;

use dpcs::core::control::actuator::DelayModel;
use dpcs::core::control::closed_loop::{
    ClosedLoop, DelayPolicy, LoopError, LoopSettings, PantographLoopSpec,
};
use dpcs::core::error::ConfigError;
use dpcs::core::pantograph::PantographParams;
use dpcs::core::Model;
use dpcs::design::gain_design;
use dpcs::lmi::synth::Controller;

fn model() -> Model {
    common::single_wire_model(150.0, 0.05)
}

fn spec(controller: Controller) -> PantographLoopSpec {
    PantographLoopSpec {
        nominal: PantographParams::sss400plus(),
        gain: [0.0; 7],
        design: gain_design(controller),
        reference_force: 100.0,
    }
}

fn field(e: LoopError) -> String {
    match e {
        LoopError::Config(ConfigError::OutOfRange { field, .. }) => field,
        LoopError::Config(ConfigError::Invalid { field, .. }) => field,
        other => panic!("unexpected {other}"),
    }
}

#[test]
fn non_positive_u_max_is_rejected() {
    for u in [0.0, -5.0, f64::NAN] {
        let s = LoopSettings {
            u_max: u,
            ..Default::default()
        };
        let e = ClosedLoop::new(&model(), vec![spec(Controller::NoDelay)], &s).unwrap_err();
        assert_eq!(field(e), "loop.u_max");
    }
}

#[test]
fn negative_delays_are_rejected() {
    let s = LoopSettings {
        delay: DelayModel::Constant { tau: -0.01 },
        ..Default::default()
    };
    let e = ClosedLoop::new(&model(), vec![spec(Controller::NoDelay)], &s).unwrap_err();
    assert_eq!(field(e), "loop.delay.tau");
    let s = LoopSettings {
        delay: DelayModel::Networked {
            min: -0.01,
            max: 0.02,
        },
        ..Default::default()
    };
    let e = ClosedLoop::new(&model(), vec![spec(Controller::NoDelay)], &s).unwrap_err();
    assert_eq!(field(e), "loop.delay.min");
}

#[test]
fn delay_outside_the_design_range_warns_or_errors() {
    let c = Controller::IntervalDelay { h1: 0.0, h2: 0.03 };
    let delay = DelayModel::Networked {
        min: 0.0,
        max: 0.04,
    };
    let warn = LoopSettings {
        delay,
        ..Default::default()
    };
    let cl = ClosedLoop::new(&model(), vec![spec(c)], &warn).unwrap();
    assert_eq!(cl.warnings().len(), 1);
    assert!(
        cl.warnings()[0].contains("[0, 40] ms"),
        "{}",
        cl.warnings()[0]
    );
    let reject = LoopSettings {
        delay,
        delay_policy: DelayPolicy::Reject,
        ..Default::default()
    };
    match ClosedLoop::new(&model(), vec![spec(c)], &reject).unwrap_err() {
        LoopError::DelayOutsideDesign {
            hi_ms,
            design_hi_ms,
            ..
        } => {
            assert!((hi_ms - 40.0).abs() < 1e-9 && (design_hi_ms - 30.0).abs() < 1e-9)
        }
        other => panic!("unexpected {other}"),
    }
    // Inside the range: no warning.
    let inside = LoopSettings {
        delay: DelayModel::Networked {
            min: 0.0,
            max: 0.03,
        },
        delay_policy: DelayPolicy::Reject,
        ..Default::default()
    };
    assert!(ClosedLoop::new(&model(), vec![spec(c)], &inside)
        .unwrap()
        .warnings()
        .is_empty());
}

#[test]
fn spec_count_must_match_the_pantographs() {
    let e = ClosedLoop::new(&model(), vec![], &LoopSettings::default()).unwrap_err();
    assert_eq!(field(e), "loop.specs");
}
