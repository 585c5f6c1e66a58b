//! One field wrong at a time: every invalid dynamic parameter gives the exact `ConfigError`
//! variant naming the field.

use dpcs_core::catenary::single_wire::SingleWire;
use dpcs_core::catenary::{CatenaryMesh, Dropper};
use dpcs_core::pantograph::PantographParams;
use dpcs_core::{
    step, BuildError, BuiltMatrix, ConfigError, Integrator, Model, PantographSetup, Place,
    SimConfig, State, StepError, Workspace,
};

fn mesh() -> CatenaryMesh {
    SingleWire {
        length: 60.0,
        n_elements: 60,
        ei: 195.0,
        tension: 20_000.0,
        density: 1.35,
    }
    .build()
    .unwrap()
}

fn valid() -> SimConfig {
    let p = PantographSetup {
        params: PantographParams::sss400plus(),
        x0: 10.0,
    };
    SimConfig::new(mesh(), vec![p], 200.0, 0.5)
}

fn out_of_range(cfg: &SimConfig) -> String {
    match Model::build(cfg) {
        Err(BuildError::Config(ConfigError::OutOfRange { field, .. })) => field,
        Err(e) => panic!("expected OutOfRange, got {e:?}"),
        Ok(_) => panic!("expected an error"),
    }
}

fn invalid(cfg: &SimConfig) -> String {
    match Model::build(cfg) {
        Err(BuildError::Config(ConfigError::Invalid { field, .. })) => field,
        Err(e) => panic!("expected Invalid, got {e:?}"),
        Ok(_) => panic!("expected an error"),
    }
}

#[test]
fn the_valid_config_builds() {
    Model::build(&valid()).unwrap();
}

#[test]
fn negative_mass() {
    let mut c = valid();
    c.pantographs[0].params.stages[1].mass = -6.0;
    assert_eq!(out_of_range(&c), "pantographs[0].params.stages[1].mass");
}

#[test]
fn negative_damping_and_lift() {
    let mut c = valid();
    c.pantographs[0].params.stages[2].damping = -1.0;
    assert_eq!(out_of_range(&c), "pantographs[0].params.stages[2].damping");
    let mut c = valid();
    c.pantographs[0].params.static_lift = -70.0;
    assert_eq!(out_of_range(&c), "pantographs[0].params.static_lift");
}

#[test]
fn aero_stage_outside_the_chain() {
    let mut c = valid();
    c.pantographs[0].params.aero_stage = 3;
    assert_eq!(out_of_range(&c), "pantographs[0].params.aero_stage");
}

#[test]
fn zero_or_negative_time_step() {
    for dt in [0.0, -1e-3, f64::NAN] {
        let mut c = valid();
        c.dt = dt;
        assert_eq!(out_of_range(&c), "dt");
    }
}

#[test]
fn zero_duration() {
    let mut c = valid();
    c.duration = 0.0;
    assert_eq!(out_of_range(&c), "duration");
}

#[test]
fn speed_at_or_above_wave_speed() {
    let c_wave_kmh = (20_000.0f64 / 1.35).sqrt() * 3.6;
    for v in [c_wave_kmh, c_wave_kmh + 1.0] {
        let mut c = valid();
        c.speed_kmh = v;
        c.duration = 0.01;
        assert_eq!(out_of_range(&c), "speed_kmh");
    }
    let mut c = valid();
    c.speed_kmh = -10.0;
    assert_eq!(out_of_range(&c), "speed_kmh");
    // Just below is fine.
    let mut c = valid();
    c.speed_kmh = c_wave_kmh - 1.0;
    c.duration = 0.01;
    Model::build(&c).unwrap();
}

#[test]
fn zero_contact_wire_tension() {
    let mut c = valid();
    c.mesh.contact_tension = 0.0;
    assert_eq!(out_of_range(&c), "mesh.contact_tension");
}

#[test]
fn pantograph_outside_the_model() {
    let mut c = valid();
    c.pantographs[0].x0 = -5.0;
    assert_eq!(out_of_range(&c), "pantographs[0].x0");
    let mut c = valid();
    c.pantographs[0].x0 = 61.0;
    assert_eq!(out_of_range(&c), "pantographs[0].x0");
    // Starts on the wire but runs off it within the duration (55.6 m/s × 0.9 s from 20 m).
    let mut c = valid();
    c.pantographs[0].x0 = 20.0;
    c.duration = 0.9;
    assert_eq!(out_of_range(&c), "pantographs[0].x0");
    // The second of two.
    let mut c = valid();
    let mut p = c.pantographs[0].clone();
    p.x0 = f64::NAN;
    c.pantographs.push(p);
    assert_eq!(out_of_range(&c), "pantographs[1].x0");
}

#[test]
fn penalty_and_damping_settings() {
    let mut c = valid();
    c.contact_stiffness = 0.0;
    assert_eq!(out_of_range(&c), "contact_stiffness");
    let mut c = valid();
    c.rayleigh.alpha = -0.1;
    assert_eq!(out_of_range(&c), "rayleigh.alpha");
    let mut c = valid();
    c.rayleigh.beta = f64::INFINITY;
    assert_eq!(out_of_range(&c), "rayleigh.beta");
}

#[test]
fn hht_alpha_outside_its_range() {
    for a in [0.1, -0.34, f64::NAN] {
        let mut c = valid();
        c.integrator = Integrator::Hht { alpha: a };
        assert_eq!(out_of_range(&c), "integrator.alpha");
    }
}

#[test]
fn output_and_iteration_settings() {
    let mut c = valid();
    c.output.decimation = 0;
    assert_eq!(out_of_range(&c), "output.decimation");
    let mut c = valid();
    c.output.field_decimation = 0;
    assert_eq!(out_of_range(&c), "output.field_decimation");
    let mut c = valid();
    c.max_active_set_iterations = 0;
    assert_eq!(out_of_range(&c), "max_active_set_iterations");
    let mut c = valid();
    c.divergence_limit = 0.0;
    assert_eq!(out_of_range(&c), "divergence_limit");
}

fn with_dropper(d: Dropper) -> SimConfig {
    let mut c = valid();
    c.mesh.droppers.push(d);
    c
}

fn dropper() -> Dropper {
    Dropper {
        x: 30.0,
        span: 0,
        index_in_span: 0,
        dof_upper: None,
        dof_lower: Some(5),
        stiffness: 1e5,
        pretension: 100.0,
        length: 1.0,
    }
}

#[test]
fn dropper_fields() {
    let mut d = dropper();
    d.stiffness = -1.0;
    assert_eq!(out_of_range(&with_dropper(d)), "mesh.droppers[0].stiffness");
    let mut d = dropper();
    d.pretension = -1.0;
    assert_eq!(
        out_of_range(&with_dropper(d)),
        "mesh.droppers[0].pretension"
    );
    let mut d = dropper();
    d.dof_upper = Some(10_000);
    assert_eq!(invalid(&with_dropper(d)), "mesh.droppers[0].dof_upper");
    // The valid dropper builds.
    Model::build(&with_dropper(dropper())).unwrap();
}

#[test]
fn bad_actuator_input_at_step_time() {
    let model = Model::build(&valid()).unwrap();
    let mut state = State::new(&model);
    let mut ws = Workspace::new(&model);
    assert_eq!(
        step(&model, &mut state, &mut ws, &[]),
        Err(StepError::ActuatorCount {
            expected: 1,
            got: 0
        })
    );
    assert!(matches!(
        step(&model, &mut state, &mut ws, &[f64::NAN]),
        Err(StepError::ActuatorNotFinite { pantograph: 0, .. })
    ));
    assert_eq!(state.step, 0);
}

#[test]
fn initial_displacement_of_wrong_length() {
    let model = Model::build(&valid()).unwrap();
    let e = State::with_displacement(&model, &[0.0; 3], &[0.0; 3]).unwrap_err();
    assert!(matches!(e, ConfigError::Invalid { ref field, .. } if field == "q"));
}

#[test]
fn a_floating_stage_is_named_with_its_pivot_by_the_static_start() {
    // Springs k2 = k3 = 0 leave the third stage held by nothing: its row of the static stiffness
    // is zero whatever the contact state, so the static start's factorisation fails there.
    let mut c = valid();
    c.pantographs[0].params.stages[1].stiffness = 0.0;
    c.pantographs[0].params.stages[2].stiffness = 0.0;
    let e = Model::build(&c).unwrap_err();
    match &e {
        BuildError::NotPositiveDefinite {
            matrix: BuiltMatrix::StaticStiffness,
            pivot,
            place: Place::Pantograph { index: 0, stage: 2 },
        } => assert_eq!(*pivot, c.mesh.n_dof + 2),
        other => panic!("expected the static stiffness's pivot, got {other:?}"),
    }
    assert_eq!(e.field(), "initial");
    assert!(e.to_string().contains("pantograph 0, stage 2"), "{e}");
}
