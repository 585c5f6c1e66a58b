//! `[catenary] height_profile = "profile.csv"`: a measured contact-wire height deviation along
//! the line, interpolated linearly to the droppers and added to their design heights. A zero
//! profile runs the design line bit for bit; a profile gives each dropper the offset
//! interpolated by hand, shape-finding puts the wire there, random height errors add on top;
//! a profile that does not cover a dropper and bad rows are refused, named.

mod common;

use std::path::{Path, PathBuf};

use common::{small_scenario, temp_dir};
use dpcs::run::run_quiet;
use dpcs::scenario::Scenario;
use dpcs_core::catenary::HeightErrors;

fn write(dir: &Path, name: &str, body: &str) -> PathBuf {
    let path = dir.join(name);
    std::fs::write(&path, body).unwrap();
    path
}

fn with_profile(path: &Path) -> Scenario {
    let mut s = small_scenario();
    s.catenary.height_profile = Some(path.to_path_buf());
    s
}

/// The hand interpolation of the profile (0, 0), (100, 4 mm), (300, −2 mm) [m].
fn by_hand(x: f64) -> f64 {
    if x <= 100.0 {
        0.004 * x / 100.0
    } else {
        0.004 - 0.006 * (x - 100.0) / 200.0
    }
}

const PROFILE: &str = "x_m,z_m\n0,0\n100,0.004\n300,-0.002\n";

#[test]
fn a_zero_profile_runs_the_design_line_bit_for_bit() {
    let dir = temp_dir("profile-zero");
    let mut body = String::from("x_m,z_m\n");
    for i in 0..=30 {
        body.push_str(&format!("{},0\n", 10 * i));
    }
    let s = with_profile(&write(&dir, "zero.csv", &body));
    let p = s.catenary_params().unwrap();
    assert!(p.height_offsets.is_some());
    let design = run_quiet(&small_scenario(), None).unwrap();
    let zero = run_quiet(&s, None).unwrap();
    for (a, b) in design.pantographs.iter().zip(&zero.pantographs) {
        assert_eq!(a.metrics, b.metrics);
    }
}

#[test]
fn a_profile_gives_the_offsets_interpolated_by_hand() {
    let dir = temp_dir("profile-hand");
    let s = with_profile(&write(&dir, "profile.csv", PROFILE));
    let p = s.catenary_params().unwrap();
    let offsets = p.height_offsets.clone().unwrap();
    let supports = p.support_positions();
    for (k, span) in offsets.iter().enumerate() {
        for (i, &o) in span.iter().enumerate() {
            let x = supports[k] + p.dropper_positions_in(k)[i];
            assert!(
                (o - by_hand(x)).abs() < 1e-15,
                "x {x}: {o} vs {}",
                by_hand(x)
            );
        }
    }
    let cat = p.build().unwrap();
    // The independent 2D truss holds them there to round-off (build() itself only refuses
    // beyond MAX_HEIGHT_ERROR = 1 mm, so that bound could not fail here).
    assert!(
        cat.statics.max_height_error < 1e-9,
        "{}",
        cat.statics.max_height_error
    );
    for d in &cat.statics.droppers {
        let target = p.design_height(d.x - supports[d.span]) + by_hand(d.x);
        assert!((d.lower_z - target).abs() < 1e-9, "x {}", d.x);
    }
    // The profile changes the run.
    let a = run_quiet(&small_scenario(), None).unwrap();
    let b = run_quiet(&s, None).unwrap();
    assert_ne!(a.pantographs[0].metrics.std, b.pantographs[0].metrics.std);

    // Random height errors add on top of the profile.
    let mut t = s.clone();
    t.catenary.height_errors = Some(HeightErrors {
        std_m: 0.001,
        seed: 4,
    });
    let q = t.catenary_params().unwrap();
    let errors = q.dropper_height_errors();
    let cat = q.build().unwrap();
    for (d, e) in cat.statics.droppers.iter().zip(&errors) {
        let target = q.design_height(d.x - supports[d.span]) + by_hand(d.x) + e;
        assert!((d.lower_z - target).abs() < 1e-9, "x {}", d.x);
    }
}

#[test]
fn a_profile_must_cover_every_dropper_and_bad_rows_are_named() {
    let dir = temp_dir("profile-bad");
    let short = write(&dir, "short.csv", "x_m,z_m\n0,0\n200,0\n");
    let err = with_profile(&short).check().unwrap_err();
    assert_eq!(err.field(), "catenary.height_profile");
    assert!(err.to_string().contains("outside"), "{err}");
    for (name, body, place) in [
        (
            "order.csv",
            "x_m,z_m\n0,0\n150,0\n100,0\n",
            "row 3 (line 4), column x_m",
        ),
        (
            "nan.csv",
            "x_m,z_m\n0,0\n300,abc\n",
            "row 2 (line 3), column z_m",
        ),
        ("col.csv", "x,z_m\n0,0\n", "header: unknown column 'x'"),
    ] {
        let err = with_profile(&write(&dir, name, body)).check().unwrap_err();
        assert_eq!(err.field(), "catenary.height_profile", "{err}");
        let msg = err.to_string();
        assert!(msg.contains(place) && msg.contains(name), "{msg}");
    }
}
