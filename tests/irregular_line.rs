//! `[catenary] height_errors = { std_m, seed }` in a scenario: zero spread runs the design line
//! bit for bit, a seed repeats its run, errors change the run, and a spread out of range is
//! refused before the run, naming the scenario key.

mod common;

use common::small_scenario;
use dpcs::run::run_quiet;
use dpcs::scenario::Scenario;
use dpcs_core::catenary::HeightErrors;

fn irregular(std_m: f64, seed: u64) -> Scenario {
    let mut s = small_scenario();
    s.catenary.height_errors = Some(HeightErrors { std_m, seed });
    s
}

#[test]
fn height_errors_in_a_scenario() {
    let design = run_quiet(&small_scenario(), None).unwrap();
    let zero = run_quiet(&irregular(0.0, 3), None).unwrap();
    for (a, b) in design.pantographs.iter().zip(&zero.pantographs) {
        assert_eq!(a.metrics, b.metrics);
    }
    let a = run_quiet(&irregular(0.001, 3), None).unwrap();
    let b = run_quiet(&irregular(0.001, 3), None).unwrap();
    for ((x, y), d) in a
        .pantographs
        .iter()
        .zip(&b.pantographs)
        .zip(&design.pantographs)
    {
        assert_eq!(x.metrics, y.metrics);
        assert_ne!(x.metrics.std, d.metrics.std);
    }
    // The key round-trips through the scenario's TOML form.
    let text = "[catenary]\nn_spans = 6\nheight_errors = { std_m = 0.001, seed = 3 }\n";
    let s = Scenario::from_toml_str(text).unwrap();
    assert_eq!(
        s.catenary.height_errors,
        Some(HeightErrors {
            std_m: 0.001,
            seed: 3
        })
    );
    let err = run_quiet(&irregular(0.2, 1), None).unwrap_err();
    assert!(err.is_bad_input(), "{err}");
    assert!(
        err.to_string().contains("catenary.height_errors.std_m"),
        "{err}"
    );
}
