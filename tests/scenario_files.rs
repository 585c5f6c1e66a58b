//! Scenario files: the examples parse and build, defaults are the documented default case, bad
//! input names the key (and its line) or the field.

use dpcs::run::build_model;
use dpcs::scenario::{Scenario, ScenarioError};
use dpcs_core::pantograph::PantographParams;
use dpcs_core::BuildError;

fn example(name: &str) -> std::path::PathBuf {
    std::path::Path::new(env!("CARGO_MANIFEST_DIR"))
        .join("examples/scenarios")
        .join(name)
}

#[test]
fn default_example_is_the_default_scenario_and_the_seed_case() {
    let s = Scenario::from_file(example("default.toml")).unwrap();
    assert_eq!(s, Scenario::default());
    assert_eq!(Scenario::from_toml_str("").unwrap(), Scenario::default());
    let b = s.build().unwrap();
    // Seed set-up: 20 spans of 50 m, pantographs 150 m apart, middle 8 spans analysed.
    assert_eq!(b.plan.section, (300.0, 700.0));
    assert_eq!(b.plan.x0, vec![175.0, 25.0]);
    assert_eq!(b.config.speed_kmh, 360.0);
    assert!((b.config.speed() - 100.0).abs() < 1e-12);
    // Rearmost from 25 m to 705 m at 100 m/s.
    assert!((b.plan.duration - 6.8).abs() < 1e-12);
    assert_eq!(b.pantograph_names, vec!["sss400plus", "sss400plus"]);
}

#[test]
fn en50318_example_is_the_reference_case() {
    let s = Scenario::from_file(example("en50318.toml")).unwrap();
    let b = s.build().unwrap();
    assert_eq!(b.plan.section, (240.0, 360.0));
    assert_eq!(b.config.pantographs.len(), 1);
    assert_eq!(b.config.pantographs[0].params, PantographParams::en50318());
    assert_eq!(b.catenary_name, "en50318_2002");
    build_model(&b).unwrap();
}

#[test]
fn explicit_json_pantograph_builds_with_its_own_parameters() {
    let s = Scenario::from_file(example("explicit_pantograph.json")).unwrap();
    let b = s.build().unwrap();
    let p = &b.config.pantographs[0].params;
    assert_eq!(p.stages.len(), 2);
    assert_eq!(p.stages[0].mass, 7.2);
    assert_eq!(p.stages[1].damping, 90.0);
    assert_eq!(b.config.mesh.span_length, 50.0);
    assert_eq!(b.plan.section, (150.0, 350.0)); // 10 spans, middle 4
}

#[test]
fn json_round_trip_preserves_the_scenario() {
    let mut s = Scenario::default();
    s.catenary.n_spans = Some(7);
    s.pantographs[1].static_lift_n = Some(80.0);
    s.passage.duration_s = Some(0.5);
    assert_eq!(Scenario::from_json_str(&s.to_json()).unwrap(), s);
    let toml_text = toml::to_string(&s).unwrap();
    assert_eq!(Scenario::from_toml_str(&toml_text).unwrap(), s);
}

fn parse_error(e: ScenarioError) -> (usize, usize, Option<String>, String) {
    match e {
        ScenarioError::Parse {
            line,
            column,
            key,
            message,
            ..
        } => (line, column, key, message),
        other => panic!("expected a parse error, got {other}"),
    }
}

#[test]
fn unknown_toml_key_is_named_with_its_line() {
    let text = "speed_kmh = 300\n\n[catenary]\npreset = \"wuhan_guangzhou\"\nn_span = 12\n";
    let (line, column, key, message) = parse_error(Scenario::from_toml_str(text).unwrap_err());
    assert_eq!((line, column), (5, 1));
    assert_eq!(key.as_deref(), Some("n_span"));
    assert!(message.contains("n_spans"), "{message}"); // the expected keys are listed
                                                       // In an array of tables, and at the top level.
    let text = "[[pantographs]]\npreset = \"dsa380\"\n\n[[pantographs]]\noffset = 150\n";
    let (line, _, key, _) = parse_error(Scenario::from_toml_str(text).unwrap_err());
    assert_eq!((line, key.as_deref()), (5, Some("offset")));
    let (line, _, key, _) = parse_error(Scenario::from_toml_str("speed = 3\n").unwrap_err());
    assert_eq!((line, key.as_deref()), (1, Some("speed")));
    // Inside explicit pantograph parameters (a dpcs-core type).
    let text = "[[pantographs]]\n[pantographs.params]\nname = \"x\"\nstatic_lift = 70\naero_stage = 0\nstages = [{ mass = 1, stiffness = 1, damping = 1, spring = 2 }]\naero = { a = 0, b = 0, c = 0 }\n";
    let (line, _, key, _) = parse_error(Scenario::from_toml_str(text).unwrap_err());
    assert_eq!((line, key.as_deref()), (6, Some("spring")));
}

#[test]
fn unknown_json_key_is_named_with_its_line() {
    let text = "{\n  \"speed_kmh\": 300,\n  \"integrator\": {\n    \"dt\": 0.001\n  }\n}\n";
    let (line, _, key, message) = parse_error(Scenario::from_json_str(text).unwrap_err());
    assert_eq!(line, 4);
    assert_eq!(key.as_deref(), Some("dt"));
    assert!(message.contains("dt_s"), "{message}");
}

#[test]
fn file_errors_carry_the_path() {
    let dir = std::env::temp_dir().join(format!("dpcs-scen-{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    let path = dir.join("bad.toml");
    std::fs::write(&path, "speed_kmh = 300\nbogus = 1\n").unwrap();
    let msg = Scenario::from_file(&path).unwrap_err().to_string();
    assert!(
        msg.contains("bad.toml") && msg.contains("line 2") && msg.contains("bogus"),
        "{msg}"
    );
    let other = dir.join("s.yaml");
    std::fs::write(&other, "").unwrap();
    assert!(matches!(
        Scenario::from_file(&other),
        Err(ScenarioError::Format(_))
    ));
    std::fs::remove_dir_all(&dir).unwrap();
}

fn field_of(e: dpcs_core::ConfigError) -> String {
    match e {
        dpcs_core::ConfigError::OutOfRange { field, .. }
        | dpcs_core::ConfigError::Invalid { field, .. } => field,
    }
}

#[test]
fn out_of_range_values_name_the_scenario_field() {
    let with = |f: &dyn Fn(&mut Scenario)| {
        let mut s = Scenario::default();
        s.catenary.n_spans = Some(6);
        s.passage.analysed_spans = 2;
        s.pantographs.truncate(1);
        f(&mut s);
        s
    };
    let build_err = |s: Scenario| field_of(s.build().unwrap_err());
    assert_eq!(build_err(with(&|s| s.speed_kmh = -3.0)), "speed_kmh");
    assert_eq!(
        build_err(with(&|s| s.passage.analysed_spans = 7)),
        "passage.analysed_spans"
    );
    assert_eq!(
        build_err(with(&|s| s.catenary.preset = Some("nope".into()))),
        "catenary.preset"
    );
    assert_eq!(
        build_err(with(&|s| s.pantographs[0].preset = "nope".into())),
        "pantographs[0].preset"
    );
    assert_eq!(
        build_err(with(&|s| s.catenary.contact_tension_n = Some(-1.0))),
        "catenary.contact_tension_n"
    );
    assert_eq!(build_err(with(&|s| s.pantographs.clear())), "pantographs");
    assert_eq!(
        build_err(with(&|s| s.recording.decimation = 0)),
        "recording.decimation"
    );
    // Refused by the scenario's own check or, failing that, by the model build: either way the
    // scenario key is named.
    let model_err = |s: Scenario| {
        let e = match s.build() {
            Err(e) => e,
            Ok(b) => match build_model(&b) {
                Err(BuildError::Config(e)) => e,
                other => panic!("expected an input error, got {other:?}"),
            },
        };
        field_of(e)
    };
    assert_eq!(
        model_err(with(&|s| s.integrator.dt_s = 0.0)),
        "integrator.dt_s"
    );
    assert_eq!(
        model_err(with(&|s| s.integrator.contact_stiffness_n_m = -1.0)),
        "integrator.contact_stiffness_n_m"
    );
}

#[test]
fn controlled_example_parses_its_control_section() {
    use dpcs::core::control::closed_loop::{DelayPolicy, EstimatorKind, LoopSettings};
    use dpcs::scenario::control::{ControlSection, ControllerKind};
    use dpcs_core::control::actuator::DelayModel;
    use dpcs_lmi::synth::Controller;
    let s = Scenario::from_file(example("controlled.toml")).unwrap();
    let c = s.control.as_ref().unwrap();
    assert_eq!(c.controller, ControllerKind::III);
    // The design range follows the actuator's time-varying delay, [0, 30] ms.
    assert_eq!(
        c.controller().unwrap(),
        Controller::IntervalDelay { h1: 0.0, h2: 0.03 }
    );
    assert_eq!(c.settings().u_max, 100.0);
    let l = c.loop_settings(5000.0).unwrap();
    assert_eq!(
        l.delay,
        DelayModel::TimeVarying {
            min: 0.0,
            max: 0.03
        }
    );
    assert_eq!(l.estimator, EstimatorKind::Robust { lambda: 1.0 });
    assert_eq!(l.model_stiffness, 5000.0);
    assert_eq!(l.delay_policy, DelayPolicy::Warn);
    s.build().unwrap();
    // Apart from the delay kind, the example shows the library defaults.
    let d = LoopSettings::default();
    let defaults = ControlSection::default()
        .loop_settings(d.model_stiffness)
        .unwrap();
    assert_eq!(defaults, d);
    assert_eq!(
        LoopSettings {
            delay: d.delay,
            model_stiffness: d.model_stiffness,
            ..l
        },
        d
    );
    // An empty [control] section is the default one.
    let empty = Scenario::from_toml_str("[control]\n").unwrap();
    assert_eq!(empty.control.as_ref(), Some(&ControlSection::default()));
    assert_eq!(
        empty.control.unwrap().controller().unwrap(),
        Controller::IntervalDelay { h1: 0.0, h2: 0.03 }
    );
}

#[test]
fn control_keys_are_checked_with_their_line() {
    for (text, line, key) in [
        (
            "[control]\ncontroller = \"II\"\ndelay_s = 0.03\n",
            3,
            "delay_s",
        ),
        ("[control]\n[control.sensors]\nnoise = 1\n", 3, "noise"),
        (
            "[control.estimator]\nkind = \"kalman\"\n\nlamda = 2\n",
            4,
            "lamda",
        ),
        (
            "[control.delay]\nkind = \"networked\"\nmax = 30\n",
            3,
            "max",
        ),
        ("[control.uncertainty]\nm2 = 0.1\n", 2, "m2"),
    ] {
        let (l, _, k, m) = parse_error(Scenario::from_toml_str(text).unwrap_err());
        assert_eq!((l, k.as_deref()), (line, Some(key)), "{text}: {m}");
    }
    // A bad kind names the allowed ones.
    let (l, _, _, m) =
        parse_error(Scenario::from_toml_str("[control.delay]\nkind = \"uniform\"\n").unwrap_err());
    assert_eq!(l, 2);
    for kind in ["none", "fixed", "time_varying", "networked"] {
        assert!(m.contains(kind), "{m}");
    }
    // The old spelling of `networked` names the new one and the seed's delay.
    let (l, _, _, m) =
        parse_error(Scenario::from_toml_str("[control.delay]\nkind = \"random\"\n").unwrap_err());
    assert_eq!(l, 2);
    assert!(
        m.contains("\"networked\"") && m.contains("\"time_varying\""),
        "{m}"
    );
}

#[test]
fn delay_bound_reaches_the_design_settings() {
    use dpcs::lmi::synth::DelayBound;
    let default = Scenario::from_toml_str("[control]\n").unwrap();
    assert_eq!(
        default.control.unwrap().settings().delay_bound,
        DelayBound::Jensen
    );
    let w = Scenario::from_toml_str("[control]\ndelay_bound = \"wirtinger\"\n").unwrap();
    assert_eq!(
        w.control.unwrap().settings().delay_bound,
        DelayBound::Wirtinger
    );
    let (l, _, _, m) = parse_error(
        Scenario::from_toml_str("[control]\n\ndelay_bound = \"jenssen\"\n").unwrap_err(),
    );
    assert_eq!(l, 3);
    assert!(m.contains("wirtinger"), "{m}");
}

#[test]
fn bad_control_values_name_the_key() {
    use dpcs::scenario::control::{ControlSection, DelayKind, EstimatorChoice};
    let err = |f: &dyn Fn(&mut ControlSection)| {
        let mut c = ControlSection::default();
        f(&mut c);
        field_of(c.validate().unwrap_err())
    };
    assert_eq!(err(&|c| c.u_max_n = 0.0), "control.u_max_n");
    assert_eq!(
        err(&|c| c.control_period_ms = -1.0),
        "control.control_period_ms"
    );
    assert_eq!(err(&|c| c.q_input = 0.0), "control.q_input");
    assert_eq!(err(&|c| c.rho = f64::NAN), "control.rho");
    assert_eq!(err(&|c| c.delay.ms = Some(-5.0)), "control.delay.ms");
    assert_eq!(err(&|c| c.delay.min_ms = Some(1.0)), "control.delay.min_ms");
    assert_eq!(
        err(&|c| {
            c.delay.kind = DelayKind::Networked;
            c.delay.min_ms = Some(20.0);
            c.delay.max_ms = Some(10.0);
        }),
        "control.delay.max_ms"
    );
    assert_eq!(
        err(&|c| {
            c.estimator.kind = EstimatorChoice::Kalman;
            c.estimator.lambda = Some(1.0);
        }),
        "control.estimator.lambda"
    );
    assert_eq!(
        err(&|c| c.estimator.lambda = Some(-1.0)),
        "control.estimator.lambda"
    );
    assert_eq!(
        err(&|c| c.estimator.model_stiffness_n_m = Some(0.0)),
        "control.estimator.model_stiffness_n_m"
    );
    assert_eq!(
        err(&|c| c.sensors.arrival_probability = 0.0),
        "control.sensors.arrival_probability"
    );
    assert_eq!(
        err(&|c| c.sensors.velocity_noise_m_s[2] = 0.0),
        "control.sensors.velocity_noise_m_s[2]"
    );
    assert_eq!(
        err(&|c| c.sensors.force_noise_n = -2.0),
        "control.sensors.force_noise_n"
    );
    assert_eq!(
        err(&|c| c.design_delay_min_ms = Some(40.0)),
        "control.design_delay_min_ms"
    );
    assert_eq!(
        err(&|c| {
            c.delay.kind = DelayKind::None;
        }),
        "control.design_delay_ms"
    );
    assert_eq!(
        err(
            &|c| c.uncertainty = Some(dpcs::scenario::control::UncertaintySection {
                m1: 1.5,
                ..Default::default()
            })
        ),
        "control.uncertainty.m1"
    );
    assert_eq!(err(&|c| c.gain = Some([f64::INFINITY; 7])), "control.gain");
    // The control-oriented model's span count is checked against the catenary.
    let s = Scenario {
        control: Some(ControlSection {
            com_spans: 99,
            ..ControlSection::default()
        }),
        ..Scenario::default()
    };
    match dpcs::run::control_setup::scenario_com(&s).unwrap_err() {
        dpcs::design::DesignError::Config(e) => assert_eq!(field_of(e), "control.com_spans"),
        other => panic!("{other}"),
    }
}

#[test]
fn time_varying_delay_kind_builds_the_seeds_delay_model() {
    use dpcs::scenario::control::{ControlSection, DelayKind};
    use dpcs_core::control::actuator::DelayModel;
    use dpcs_lmi::synth::Controller;
    let s = Scenario::from_toml_str(
        "[control]\ncontroller = \"III\"\n[control.delay]\nkind = \"time_varying\"\nmin_ms = 5.0\nmax_ms = 30.0\n",
    )
    .unwrap();
    let c = s.control.as_ref().unwrap();
    assert_eq!(
        c.loop_settings(4000.0).unwrap().delay,
        DelayModel::TimeVarying {
            min: 0.005,
            max: 0.03
        }
    );
    // The design range follows the delay bounds, as for the newest-arrived random kind.
    assert_eq!(
        c.controller().unwrap(),
        Controller::IntervalDelay {
            h1: 0.005,
            h2: 0.03
        }
    );
    let err = |f: &dyn Fn(&mut ControlSection)| {
        let mut c = ControlSection::default();
        c.delay.kind = DelayKind::TimeVarying;
        f(&mut c);
        field_of(c.validate().unwrap_err())
    };
    assert_eq!(
        err(&|c| {
            c.delay.min_ms = Some(20.0);
            c.delay.max_ms = Some(10.0);
        }),
        "control.delay.max_ms"
    );
    assert_eq!(
        err(&|c| c.delay.min_ms = Some(-1.0)),
        "control.delay.min_ms"
    );
    assert_eq!(err(&|c| c.delay.ms = Some(30.0)), "control.delay.ms");
}

#[test]
fn integrator_choices_are_the_cores_own_enums() {
    use dpcs_core::{ActiveSetSolver, InitialCondition};
    let text = "[integrator]\nsolver = \"refactor\"\ninitial = \"undeformed\"\n";
    let built = Scenario::from_toml_str(text).unwrap().build().unwrap();
    assert_eq!(built.config.solver, ActiveSetSolver::Refactor);
    assert_eq!(built.config.initial, InitialCondition::Undeformed);
    // Configuration files written before the scenario and the core shared the enums still read.
    let old: ActiveSetSolver = serde_json::from_str("\"LowRank\"").unwrap();
    assert_eq!(old, ActiveSetSolver::LowRank);
    let old: InitialCondition = serde_json::from_str("\"StaticEquilibrium\"").unwrap();
    assert_eq!(old, InitialCondition::StaticEquilibrium);
    assert_eq!(
        serde_json::to_string(&ActiveSetSolver::LowRank).unwrap(),
        "\"low_rank\""
    );
    let bad = Scenario::from_toml_str("[integrator]\nsolver = \"cholesky\"\n").unwrap_err();
    assert!(bad.to_string().contains("cholesky"), "{bad}");
}
