//! A catenary of one's own in the scenario (`[catenary] params = {…}` or `file = "…"`): a file
//! copying a preset reproduces the preset's run, the inline form reads back from TOML and JSON,
//! and bad input names the scenario key (and the bound, or the file, line and column).

mod common;

use dpcs::core::catenary::CatenaryParams;
use dpcs::core::ConfigError;
use dpcs::run::run_quiet;
use dpcs::scenario::{CatenarySection, Scenario, ScenarioError};

fn example(name: &str) -> std::path::PathBuf {
    std::path::Path::new(env!("CARGO_MANIFEST_DIR"))
        .join("examples/scenarios")
        .join(name)
}

/// The preset the example line file copies, as the preset keys give it.
fn preset_twin(of: &Scenario) -> Scenario {
    let mut s = of.clone();
    s.catenary = CatenarySection::preset("benchmark_55m");
    s.catenary.n_spans = Some(6);
    s.catenary.element_length_m = Some(1.0);
    s
}

fn close(a: f64, b: f64) -> bool {
    (a - b).abs() <= 1e-12 * a.abs().max(b.abs()).max(1.0)
}

#[test]
fn file_copying_a_preset_reproduces_the_preset_run() {
    // The file is named relative to the scenario's directory, not to the working directory.
    let own = Scenario::from_file(example("own_catenary.toml")).unwrap();
    assert_eq!(
        own.catenary.file.as_deref(),
        Some(example("own_catenary_line.json").as_path())
    );
    let preset = preset_twin(&own);
    let mut from_file = own.catenary_params().unwrap();
    assert_eq!(from_file.name, "my_line");
    from_file.name = "benchmark_55m".into();
    assert_eq!(from_file, preset.catenary_params().unwrap());

    let a = run_quiet(&own, None).unwrap();
    let b = run_quiet(&preset, None).unwrap();
    assert_eq!(a.catenary, "my_line");
    assert_eq!(a.pantographs.len(), 1);
    for (pa, pb) in a.pantographs.iter().zip(&b.pantographs) {
        let (ma, mb) = (&pa.metrics, &pb.metrics);
        // A run that means something: a varying force and a recorded uplift.
        assert!(ma.std > 1.0 && ma.mean > 50.0, "{ma:?}");
        let (ua, ub) = (ma.uplift_max_mm.unwrap(), mb.uplift_max_mm.unwrap());
        assert!(ua > 1.0, "uplift {ua} mm");
        for (x, y, what) in [
            (ma.std, mb.std, "σ"),
            (ua, ub, "uplift"),
            (ma.mean, mb.mean, "mean"),
            (ma.max, mb.max, "max"),
            (ma.min, mb.min, "min"),
        ] {
            assert!(close(x, y), "{what}: file {x} vs preset {y}");
        }
    }
}

#[test]
fn inline_params_read_back_from_toml_and_json() {
    let p = CatenaryParams::en50318_2002();
    let s = Scenario {
        catenary: CatenarySection::with_params(p.clone()),
        ..Scenario::default()
    };
    let toml_text = toml::to_string(&s).unwrap();
    assert!(toml_text.contains("[catenary.params]"), "{toml_text}");
    let back = Scenario::from_toml_str(&toml_text).unwrap();
    assert_eq!(back, s);
    assert_eq!(back.catenary.preset, None);
    assert_eq!(back.catenary_params().unwrap(), p);
    assert_eq!(Scenario::from_json_str(&s.to_json()).unwrap(), s);

    // Written by hand as an inline table (integers where floats are meant are accepted).
    let text = r#"
[catenary.params]
name = "hand"
span_length = 60
n_spans = 4
encumbrance = 1.2
contact_height = 5.3
presag = 0.0
contact_wire = { density = 1.35, tension = 20000, ea = 1.8e7, ei = 195 }
messenger_wire = { density = 1.07, tension = 16000, ea = 1.2e7, ei = 131.7 }
droppers = { positions = [10, 30, 50], density = 0.14, stiffness = { spring = 1e5 }, clamp_mass_upper = 0.195, clamp_mass_lower = 0.165 }
steady_arm = { mass = 1.0 }
rayleigh = { alpha = 0.0125, beta = 1e-4 }
mesh = { element_length = 1.0 }
"#;
    let s = Scenario::from_toml_str(text).unwrap();
    let q = s.catenary_params().unwrap();
    assert_eq!(q.droppers.positions, vec![10.0, 30.0, 50.0]);
    assert_eq!(q.stitch_wire, None);
    assert_eq!(q.steady_arm.stiffness, None);
    // The default passage analyses 8 spans: with 4 the scenario says so by key.
    let mut s = s;
    assert_eq!(s.build().unwrap_err().field(), "passage.analysed_spans");
    s.passage.analysed_spans = 2;
    // Two pantographs 150 m apart do not fit before a section of a 240 m line: one does.
    s.pantographs.truncate(1);
    let b = s.build().unwrap();
    assert_eq!(b.catenary_name, "hand");
    assert_eq!(b.config.mesh.span_length, 60.0);
    assert_eq!(b.plan.section, (60.0, 180.0));
}

fn invalid(e: ConfigError) -> (String, String) {
    match e {
        ConfigError::Invalid { field, reason } => (field, reason),
        other => panic!("expected an invalid-input error, got {other}"),
    }
}

#[test]
fn own_catenary_next_to_preset_keys_is_refused_naming_the_keys() {
    let mut s = Scenario::default();
    s.catenary.params = Some(CatenaryParams::en50318_2002());
    s.catenary.contact_tension_n = Some(25_000.0);
    // The default preset is still set: both it and the override are named.
    let (field, reason) = invalid(s.build().unwrap_err());
    assert_eq!(field, "catenary.params");
    assert!(
        reason.contains("catenary.preset") && reason.contains("catenary.contact_tension_n"),
        "{reason}"
    );
    assert!(!reason.contains("catenary.n_spans"), "{reason}");

    let text = "[catenary]\npreset = \"en50318_2002\"\nfile = \"x.json\"\n";
    let (field, reason) = invalid(
        Scenario::from_toml_str(text)
            .unwrap()
            .catenary_params()
            .unwrap_err(),
    );
    assert_eq!(field, "catenary.file");
    assert!(reason.contains("catenary.preset"), "{reason}");

    let mut s = Scenario {
        catenary: CatenarySection::with_file("x.json"),
        ..Scenario::default()
    };
    s.catenary.params = Some(CatenaryParams::en50318_2002());
    let (field, reason) = invalid(s.catenary_params().unwrap_err());
    assert_eq!(field, "catenary.params");
    assert!(reason.contains("catenary.file"), "{reason}");
}

#[test]
fn bad_values_inside_the_params_name_the_scenario_key_and_the_bound() {
    let mut p = CatenaryParams::en50318_2002();
    p.contact_wire.tension = -5.0;
    let mut s = Scenario {
        catenary: CatenarySection::with_params(p.clone()),
        ..Scenario::default()
    };
    match s.build().unwrap_err() {
        ConfigError::OutOfRange {
            field,
            value,
            expected,
        } => {
            assert_eq!(field, "catenary.params.contact_wire.tension");
            assert_eq!(value, -5.0);
            assert_eq!(expected, "finite and > 0");
        }
        other => panic!("{other}"),
    }

    let dir = common::temp_dir("own-catenary-bad");
    let path = dir.join("line.json");
    std::fs::write(&path, serde_json::to_string(&p).unwrap()).unwrap();
    s.catenary = CatenarySection::with_file(&path);
    let e = s.build().unwrap_err();
    assert_eq!(e.field(), "catenary.file.contact_wire.tension");

    let mut p = CatenaryParams::en50318_2002();
    p.droppers.positions[2] = 70.0;
    s.catenary = CatenarySection::with_params(p);
    let e = s.build().unwrap_err();
    assert_eq!(e.field(), "catenary.params.droppers.positions[2]");
    assert!(e.to_string().contains("span_length = 60"), "{e}");
}

#[test]
fn unreadable_or_malformed_files_name_the_file_line_and_column() {
    let dir = common::temp_dir("own-catenary-files");
    let mut s = Scenario {
        catenary: CatenarySection::with_file(dir.join("absent.json")),
        ..Scenario::default()
    };
    let (field, reason) = invalid(s.catenary_params().unwrap_err());
    assert_eq!(field, "catenary.file");
    assert!(
        reason.contains("cannot read") && reason.contains("absent.json"),
        "{reason}"
    );

    let text = serde_json::to_string_pretty(&CatenaryParams::en50318_2002()).unwrap();
    let bad = text.replacen("\"presag\"", "\"pre_sag\"", 1);
    let line = bad.lines().position(|l| l.contains("pre_sag")).unwrap() + 1;
    std::fs::write(dir.join("bad.json"), &bad).unwrap();
    s.catenary = CatenarySection::with_file(dir.join("bad.json"));
    let (field, reason) = invalid(s.catenary_params().unwrap_err());
    assert_eq!(field, "catenary.file");
    assert!(
        reason.contains("bad.json")
            && reason.contains(&format!("line {line},"))
            && reason.contains("pre_sag"),
        "{reason}"
    );

    std::fs::write(
        dir.join("bad.toml"),
        "name = \"x\"\nspan_length = \"long\"\n",
    )
    .unwrap();
    s.catenary = CatenarySection::with_file(dir.join("bad.toml"));
    let (_, reason) = invalid(s.catenary_params().unwrap_err());
    assert!(reason.contains("bad.toml: line 2, column"), "{reason}");

    std::fs::write(dir.join("line.csv"), "span,length\n0,60\n").unwrap();
    s.catenary = CatenarySection::with_file(dir.join("line.csv"));
    let (_, reason) = invalid(s.catenary_params().unwrap_err());
    assert!(
        reason.contains("expected a .json or .toml file"),
        "{reason}"
    );

    // An unknown key inside the inline table is a parse error naming the key and its line.
    let text = "[catenary.params]\nname = \"x\"\nspan_lenght = 50\n";
    match Scenario::from_toml_str(text).unwrap_err() {
        ScenarioError::Parse { line, key, .. } => {
            assert_eq!(key.as_deref(), Some("span_lenght"));
            assert_eq!(line, 3);
        }
        other => panic!("{other}"),
    }
}

#[test]
fn a_catenary_with_unequal_spans_runs_from_the_scenario() {
    // The EN 50318 case on 5 spans whose central one is 72 m (droppers scaled by 72/60).
    let mut p = CatenaryParams::en50318_2002();
    p.n_spans = 5;
    p.span_lengths = Some(vec![60.0, 60.0, 72.0, 60.0, 60.0]);
    p.mesh.element_length = 1.0;
    let mut s = Scenario::from_file(example("en50318.toml")).unwrap();
    s.catenary = CatenarySection::with_params(p.clone());
    s.passage.analysed_spans = 1;
    let b = s.build().unwrap();
    assert_eq!(b.plan.section, (120.0, 192.0));
    let r = run_quiet(&s, None).unwrap();
    let m = &r.pantographs[0].metrics;
    assert!(m.mean > 50.0 && m.std > 1.0 && m.min > 0.0, "{m:?}");
    assert!(m.uplift_max_mm.unwrap() > 1.0, "{m:?}");

    // The same line with equal 60 m spans: the long span lowers the mean stiffness under the
    // pantograph, so the 72 m span's peak uplift is larger.
    let mut q = p.clone();
    q.span_lengths = None;
    s.catenary = CatenarySection::with_params(q);
    let r60 = run_quiet(&s, None).unwrap();
    let m60 = &r60.pantographs[0].metrics;
    println!("72 m span: {m:?}\n60 m span: {m60:?}");
    assert!(m.uplift_max_mm.unwrap() > m60.uplift_max_mm.unwrap());

    // Bad span lengths and the outputs that assume equal spans are refused by key.
    let mut bad = p.clone();
    bad.span_lengths = Some(vec![60.0, 60.0, 72.0]);
    s.catenary = CatenarySection::with_params(bad);
    assert_eq!(
        s.build().unwrap_err().field(),
        "catenary.params.span_lengths"
    );
    s.catenary = CatenarySection::with_params(p);
    s.postprocess = Some(Default::default());
    assert_eq!(s.build().unwrap_err().field(), "postprocess");
}
