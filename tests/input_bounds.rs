//! The scenario rules that refuse what cannot run (`docs/input-bounds.md`): each rule's key,
//! bound and message, the bound checked against an independent computation (the built mesh, the
//! filter design, the passage plan), and the command line's exit code 2 before any run.

use std::path::PathBuf;
use std::process::Command;

use dpcs::scenario::control::{ControlSection, DelayKind};
use dpcs::scenario::Scenario;
use dpcs_core::metrics::LowPass;
use dpcs_core::{BuildError, ConfigError, Model};

/// One pantograph on 4 spans of 50 m with 1 m elements at 360 km/h, spans 2–3 analysed.
const SMALL: &str = "speed_kmh = 360\n[catenary]\nn_spans = 4\nelement_length_m = 1.0\n[[pantographs]]\n[passage]\nanalysed_spans = 2\n";

fn small() -> Scenario {
    Scenario::from_toml_str(SMALL).unwrap()
}

/// `small()` changed by `f`, checked.
fn check(f: impl FnOnce(&mut Scenario)) -> Result<(), ConfigError> {
    let mut s = small();
    f(&mut s);
    s.check()
}

fn field(e: &ConfigError) -> &str {
    match e {
        ConfigError::OutOfRange { field, .. } | ConfigError::Invalid { field, .. } => field,
    }
}

/// The error of a check that must fail, with its field asserted.
fn refused(key: &str, f: impl FnOnce(&mut Scenario)) -> String {
    let e = check(f).expect_err("must be refused");
    assert_eq!(field(&e), key, "{e}");
    e.to_string()
}

/// Shortest contact-wire element of the built mesh [m]: the assembled elements, not the
/// parameters' station grid the rule uses.
fn shortest_built_element(s: &Scenario) -> f64 {
    let cat = s.catenary_params().unwrap().build().unwrap();
    cat.mesh
        .contact_wire
        .iter()
        .map(|e| e.length)
        .fold(f64::INFINITY, f64::min)
}

#[test]
fn a_step_that_skips_an_element_is_refused_with_the_bound() {
    let s = small();
    let h_min = shortest_built_element(&s);
    let v = 100.0; // 360 km/h
    let bound = h_min / v;
    let message = refused("integrator.dt_s", |s| s.integrator.dt_s = bound * 1.001);
    assert!(
        message.contains(&format!("<= {bound:.4e} s"))
            && message.contains("shortest contact-wire element"),
        "{message}"
    );
    check(|s| s.integrator.dt_s = bound * 0.999).unwrap();
    // A step of 10 s would move the contact point 1 km per step.
    refused("integrator.dt_s", |s| s.integrator.dt_s = 10.0);
    // The library refuses it too, on the model it would build.
    let mut built = s.build().unwrap();
    built.config.dt = bound * 1.001;
    let e = Model::build(&built.config).unwrap_err();
    assert_eq!(e.field(), "dt", "{e}");
    // Standing still there is no bound from the mesh (only the output rate's).
    let mut parked = built.config.clone();
    parked.speed_kmh = 0.0;
    parked.dt = 0.02;
    assert!(
        !matches!(Model::build(&parked), Err(BuildError::Config(ConfigError::OutOfRange { ref field, .. })) if field == "dt")
    );
}

#[test]
fn a_step_too_small_for_the_run_or_the_memory_is_refused() {
    let message = refused("integrator.dt_s", |s| s.integrator.dt_s = 1e-12);
    assert!(message.contains("at most 1e8 steps"), "{message}");
    // 1.3 s at 0.1 µs = 1.3e7 steps: kept every step that is 1.3e7 samples per signal.
    let message = refused("output.decimation", |s| s.integrator.dt_s = 1e-7);
    assert!(
        message.contains(">= 14") && message.contains("at most 1e6 samples"),
        "{message}"
    );
    check(|s| {
        s.integrator.dt_s = 1e-7;
        s.output.decimation = 14;
        s.output.field_decimation = 14;
    })
    .unwrap();
}

#[test]
fn an_output_rate_that_cannot_carry_the_20_hz_filter_is_refused() {
    // The rule is the filter's own Nyquist condition: refused exactly where the EN 50318
    // low-pass cannot be designed.
    for decimation in 15..35 {
        let rate = 1.0 / (1e-3 * decimation as f64);
        let filter = LowPass::en50318(rate);
        let checked = check(|s| s.output.decimation = decimation);
        assert_eq!(filter.is_ok(), checked.is_ok(), "decimation {decimation}");
        if let Err(e) = checked {
            assert_eq!(field(&e), "output.decimation");
            assert!(
                e.to_string().contains("must exceed 40 Hz") && e.to_string().contains("<= 24"),
                "{e}"
            );
        }
    }
    // The extreme: u64::MAX.
    refused("output.decimation", |s| s.output.decimation = usize::MAX);
    // The run log may be sparser than the statistics (smaller files); it needs ≥ 1 only.
    check(|s| s.recording.decimation = 100).unwrap();
    check(|s| s.recording.decimation = usize::MAX).unwrap();
    refused("recording.decimation", |s| s.recording.decimation = 0);
}

#[test]
fn support_uplift_too_sparse_for_the_window_is_refused() {
    // The analysed window of SMALL lasts 100 m / 100 m/s = 1 s = 1000 steps.
    let message = refused("output.field_decimation", |s| {
        s.output.field_decimation = 1002
    });
    assert!(message.contains("support-uplift sample"), "{message}");
    check(|s| s.output.field_decimation = 999).unwrap();
}

#[test]
fn elements_beyond_the_mesh_size_are_refused() {
    let message = refused("catenary.element_length_m", |s| {
        s.catenary.element_length_m = Some(1e-4)
    });
    assert!(message.contains("at most 5e4 elements"), "{message}");
    let message = refused("catenary.n_spans", |s| {
        s.catenary.n_spans = Some(1_000_000_000)
    });
    assert!(message.contains("at most 5e4 elements"), "{message}");
    // The size estimate is an upper bound of what the mesh builder makes.
    for h in [1.0, 0.5, 0.3] {
        let mut p = small().catenary_params().unwrap();
        p.mesh.element_length = h;
        let built = p.build().unwrap().mesh.contact_wire.len() as f64;
        assert!(
            built <= p.wire_elements(),
            "h = {h}: {built} > {}",
            p.wire_elements()
        );
        assert!(
            built >= 0.5 * p.wire_elements(),
            "h = {h}: estimate too loose"
        );
    }
}

#[test]
fn coincident_or_overlapping_pantographs_are_refused() {
    let two = |offset: f64| {
        move |s: &mut Scenario| {
            let mut p = s.pantographs[0].clone();
            p.offset_m = offset;
            s.pantographs.push(p);
        }
    };
    // The extreme: two at the same offset.
    let message = refused("pantographs[1].offset_m", two(0.0));
    assert!(
        message.contains("is 0 m from pantographs[0].offset_m") && message.contains("same element"),
        "{message}"
    );
    let h_min = shortest_built_element(&small());
    let grid = small().catenary_params().unwrap().shortest_element();
    assert!((grid - h_min).abs() < 1e-9, "grid {grid} vs mesh {h_min}");
    refused("pantographs[1].offset_m", two(0.5 * h_min));
    refused("pantographs[1].offset_m", two(0.999 * h_min));
    check(two(1.001 * h_min)).unwrap();
    // Listed out of order: the pair is found after sorting, the later entry is named.
    let message = refused("pantographs[2].offset_m", |s| {
        two(10.0)(s);
        two(10.0 - 0.25 * h_min)(s);
    });
    assert!(
        message.contains("pantographs[1].offset_m = 10 m"),
        "{message}"
    );
}

#[test]
fn a_run_shorter_than_the_filter_window_is_refused() {
    // SMALL: section [50, 150] m, the pantograph starts at 25 m: its window opens at 0.25 s.
    let plan = small().build().unwrap().plan;
    let ta = plan.windows[0].0;
    assert!((ta - 0.25).abs() < 1e-12);
    let message = refused("passage.duration_s", |s| s.passage.duration_s = Some(0.001));
    assert!(
        message.contains(&format!(">= {:.4} s", ta + 0.05))
            && message.contains("one period of the 20 Hz filter"),
        "{message}"
    );
    refused("passage.duration_s", |s| {
        s.passage.duration_s = Some(ta + 0.049)
    });
    check(|s| s.passage.duration_s = Some(ta + 0.051)).unwrap();
}

#[test]
fn a_step_thread_count_other_than_one_or_two_is_refused() {
    for bad in [0, 3] {
        let message = refused("integrator.step_threads", |s| {
            s.integrator.step_threads = bad
        });
        assert!(message.contains("1 or 2"), "{message}");
    }
    check(|s| s.integrator.step_threads = 2).unwrap();
}

/// `small()` with a `[control]` section changed by `f`.
fn controlled(f: impl FnOnce(&mut ControlSection)) -> Result<(), ConfigError> {
    check(|s| {
        let mut c = ControlSection::default();
        f(&mut c);
        s.control = Some(c);
    })
}

#[test]
fn control_bounds_against_the_run_are_refused() {
    controlled(|_| {}).unwrap();
    // The plant step (1 ms) may not exceed the control period.
    let e = controlled(|c| c.control_period_ms = 0.5).unwrap_err();
    assert_eq!(field(&e), "integrator.dt_s");
    assert!(
        e.to_string().contains("control.control_period_ms = 0.5 ms"),
        "{e}"
    );
    controlled(|c| c.control_period_ms = 1.0).unwrap();
    // A delay as long as the run never acts; a huge one would size the delay line past memory.
    let e = controlled(|c| {
        c.delay.kind = DelayKind::Networked;
        c.delay.max_ms = Some(1e300);
    })
    .unwrap_err();
    assert_eq!(field(&e), "control.delay.max_ms");
    assert!(e.to_string().contains("shorter than the run"), "{e}");
    let e = controlled(|c| c.delay.ms = Some(1400.0)).unwrap_err();
    assert_eq!(field(&e), "control.delay.ms", "{e}");
    controlled(|c| c.delay.ms = Some(1200.0)).unwrap();
    // Beyond 1e4 control periods even within a long run.
    let e = check(|s| {
        s.passage.duration_s = None;
        s.integrator.dt_s = 1e-5;
        let mut c = ControlSection {
            control_period_ms: 0.01,
            ..ControlSection::default()
        };
        c.delay.ms = Some(101.0);
        s.control = Some(c);
    })
    .unwrap_err();
    assert_eq!(field(&e), "control.delay.ms", "{e}");
    assert!(
        e.to_string().contains("1e4 control periods (100.0000 ms"),
        "{e}"
    );
    // The design's delay is held to the same bounds.
    let e = controlled(|c| c.design_delay_ms = Some(5000.0)).unwrap_err();
    assert_eq!(field(&e), "control.design_delay_ms", "{e}");
}

#[test]
fn sensor_probabilities_outside_the_unit_interval_are_refused() {
    for p in [-0.1, 0.0, 1.5, f64::NAN, f64::INFINITY] {
        let e = controlled(|c| c.sensors.arrival_probability = p).unwrap_err();
        assert_eq!(field(&e), "control.sensors.arrival_probability");
        assert!(e.to_string().contains("in (0, 1]"), "{e}");
    }
    controlled(|c| c.sensors.arrival_probability = 1.0).unwrap();
    controlled(|c| c.sensors.arrival_probability = 1e-3).unwrap();
}

#[test]
fn check_and_build_agree_on_the_default_and_example_scenarios() {
    for name in [
        "default.toml",
        "en50318.toml",
        "controlled.toml",
        "explicit_pantograph.json",
        "postprocess.toml",
        "line_file.toml",
        "irregular.toml",
    ] {
        let path = PathBuf::from(env!("CARGO_MANIFEST_DIR"))
            .join("examples/scenarios")
            .join(name);
        let s = Scenario::from_file(&path).unwrap();
        s.check().unwrap_or_else(|e| panic!("{name}: {e}"));
        s.build().unwrap_or_else(|e| panic!("{name}: {e}"));
    }
    Scenario::default().check().unwrap();
}

fn temp_dir(tag: &str) -> PathBuf {
    let dir = std::env::temp_dir().join(format!("dpcs-bounds-{tag}-{}", std::process::id()));
    let _ = std::fs::remove_dir_all(&dir);
    std::fs::create_dir_all(&dir).unwrap();
    dir
}

/// `dpcs run` on `text`: exit code and stderr.
fn run_cli(
    dir: &std::path::Path,
    name: &str,
    text: &str,
    extra: &[&std::ffi::OsStr],
) -> (i32, String) {
    let file = dir.join(name);
    std::fs::write(&file, text).unwrap();
    let out = Command::new(env!("CARGO_BIN_EXE_dpcs"))
        .arg("run")
        .arg(&file)
        .args(extra)
        .output()
        .unwrap();
    (
        out.status.code().unwrap_or(-1),
        String::from_utf8_lossy(&out.stderr).into_owned(),
    )
}

#[test]
fn values_that_cannot_run_exit_2_before_the_run() {
    let dir = temp_dir("cli");
    let cases = [
        (
            "dt.toml",
            format!("{SMALL}[integrator]\ndt_s = 10\n"),
            "integrator.dt_s",
        ),
        (
            "decimation.toml",
            format!("{SMALL}[output]\ndecimation = 18446744073709551615\n"),
            "output.decimation",
        ),
        (
            "coincident.toml",
            SMALL.replace("[passage]", "[[pantographs]]\noffset_m = 0.0\n[passage]"),
            "pantographs[1].offset_m",
        ),
        (
            "short.toml",
            SMALL.replace(
                "analysed_spans = 2\n",
                "analysed_spans = 2\nduration_s = 0.01\n",
            ),
            "passage.duration_s",
        ),
    ];
    for (name, text, key) in cases {
        let (code, err) = run_cli(&dir, name, &text, &[]);
        assert_eq!(code, 2, "{name}: {err}");
        assert!(err.contains(key), "{name}: {err}");
        // Refused before stepping: no statistics were attempted.
        assert!(!err.contains("metrics:"), "{name}: {err}");
    }
    std::fs::remove_dir_all(&dir).unwrap();
}

#[test]
fn a_non_regular_mcap_target_exits_2_and_is_left_alone() {
    let dir = temp_dir("target");
    let target = dir.join("out.mcap");
    std::fs::create_dir(&target).unwrap();
    let (code, err) = run_cli(
        &dir,
        "small.toml",
        SMALL,
        &["--mcap".as_ref(), target.as_os_str()],
    );
    assert_eq!(code, 2, "{err}");
    assert!(err.contains("out.mcap is a directory"), "{err}");
    assert!(target.is_dir());
    let fifo = dir.join("pipe.mcap");
    let made = Command::new("mkfifo").arg(&fifo).status();
    assert!(made.is_ok_and(|s| s.success()), "mkfifo {}", fifo.display());
    let (code, err) = run_cli(
        &dir,
        "small.toml",
        SMALL,
        &["--mcap".as_ref(), fifo.as_os_str()],
    );
    assert_eq!(code, 2, "{err}");
    assert!(err.contains("pipe.mcap is a FIFO"), "{err}");
    use std::os::unix::fs::FileTypeExt;
    assert!(std::fs::symlink_metadata(&fifo)
        .unwrap()
        .file_type()
        .is_fifo());
    std::fs::remove_dir_all(&dir).unwrap();
}
