//! The closed loop sees only what a train has: its sensors' readings and its own commands. Its
//! estimator is fed the force those commands imply through the delay range the design assumes,
//! never the force that acted (the actuator's delay realisation). So loops whose actuators
//! differ — the seed's time-varying delay, newest-arrived packets, a constant delay, all inside
//! one design range — given the same measurements issue the same commands to the bit, while
//! their actuators apply different forces. An actuator force sensor, an explicit option, does
//! read the realisation: then the commands differ, which shows the comparison can tell.

use dpcs_core::catenary::single_wire::SingleWire;
use dpcs_core::control::actuator::DelayModel;
use dpcs_core::control::closed_loop::{ClosedLoop, GainDesign, LoopSettings, PantographLoopSpec};
use dpcs_core::pantograph::PantographParams;
use dpcs_core::{step, Model, PantographSetup, SimConfig, State, Workspace};

/// Two pantographs on a single tensioned wire: the plant the loops watch.
fn model() -> Model {
    let mesh = SingleWire {
        length: 300.0,
        n_elements: 300,
        ei: 195.0,
        tension: 20e3,
        density: 1.35,
    }
    .build()
    .unwrap();
    let p = PantographParams::sss400plus();
    let pantos = [80.0, 40.0]
        .map(|x0| PantographSetup {
            params: p.clone(),
            x0,
        })
        .to_vec();
    Model::build(&SimConfig::new(mesh, pantos, 250.0, 1.0)).unwrap()
}

/// Commands issued and forces applied by both loops over `steps` plant steps of the passive
/// plant (the loop's forces are not fed back, so every loop sees the same states and, from the
/// same seed, the same sensor readings).
fn watch(model: &Model, settings: &LoopSettings, steps: usize) -> (Vec<u64>, Vec<u64>) {
    let spec = |_| PantographLoopSpec {
        nominal: PantographParams::sss400plus(),
        gain: [-400.0, -60.0, 150.0, 10.0, -30.0, -5.0, -300.0],
        design: GainDesign {
            label: "III",
            delay_range: [0.0, 0.03],
        },
        reference_force: 120.0,
    };
    let mut closed = ClosedLoop::new(model, (0..2).map(spec).collect(), settings).unwrap();
    let mut state = State::new(model);
    let mut ws = Workspace::new(model);
    let (mut commands, mut applied) = (Vec::new(), Vec::new());
    let mut forces = [0.0; 2];
    for _ in 0..steps {
        closed.try_actuate(model, &state, &mut forces).unwrap();
        for p in 0..2 {
            let s = closed.snapshot(p).unwrap();
            commands.push(s.command.to_bits());
            applied.push(s.applied.to_bits());
        }
        step(model, &mut state, &mut ws, &[0.0, 0.0]).unwrap();
    }
    (commands, applied)
}

#[test]
fn the_commands_do_not_depend_on_the_actuators_delay_realisation() {
    let model = model();
    let with = |delay| LoopSettings {
        delay,
        ..LoopSettings::default()
    };
    let runs: Vec<_> = [
        DelayModel::TimeVarying {
            min: 0.0,
            max: 0.03,
        },
        DelayModel::Networked {
            min: 0.0,
            max: 0.03,
        },
        DelayModel::Constant { tau: 0.015 },
    ]
    .into_iter()
    .map(|d| watch(&model, &with(d), 600))
    .collect();
    for r in &runs[1..] {
        assert!(r.0 == runs[0].0, "the commands differ between actuators");
        assert!(
            r.1 != runs[0].1,
            "the actuators must apply different forces"
        );
    }
    // The same with an actuator force sensor: its readings carry the realisation, and the
    // commands now differ (the comparison above can see a dependence).
    let sensed = |delay| LoopSettings {
        actuator_force_noise_std: Some(0.5),
        ..with(delay)
    };
    let a = watch(
        &model,
        &sensed(DelayModel::TimeVarying {
            min: 0.0,
            max: 0.03,
        }),
        600,
    );
    let b = watch(&model, &sensed(DelayModel::Constant { tau: 0.015 }), 600);
    assert!(a.0 != b.0);
}

/// For a known constant delay that matches the design, the force the commands imply is the force
/// that acted: the estimator's input equals the oracle's to the bit, so a loop with an actuator
/// force sensor of negligible noise issues nearly the same commands as one without.
#[test]
fn a_known_delay_implies_the_force_that_acted() {
    let model = model();
    let settings = |sensor| LoopSettings {
        delay: DelayModel::Constant { tau: 0.03 },
        actuator_force_noise_std: sensor,
        arrival_probability: 1.0,
        ..LoopSettings::default()
    };
    let spec = |_| PantographLoopSpec {
        nominal: PantographParams::sss400plus(),
        gain: [-400.0, -60.0, 150.0, 10.0, -30.0, -5.0, -300.0],
        design: GainDesign {
            label: "II",
            delay_range: [0.03, 0.03],
        },
        reference_force: 120.0,
    };
    let run = |sensor| {
        let mut closed =
            ClosedLoop::new(&model, (0..2).map(spec).collect(), &settings(sensor)).unwrap();
        let mut state = State::new(&model);
        let mut ws = Workspace::new(&model);
        let mut forces = [0.0; 2];
        let mut commands = Vec::new();
        for _ in 0..400 {
            closed.try_actuate(&model, &state, &mut forces).unwrap();
            commands.push(closed.snapshot(0).unwrap().command);
            step(&model, &mut state, &mut ws, &forces).unwrap();
        }
        commands
    };
    let (model_input, sensed) = (run(None), run(Some(1e-9)));
    let worst = model_input
        .iter()
        .zip(&sensed)
        .map(|(a, b)| (a - b).abs())
        .fold(0.0, f64::max);
    assert!(
        model_input.iter().any(|c| c.abs() > 1.0),
        "the loop must act"
    );
    assert!(worst < 1e-4, "commands differ by {worst} N");
}
