//! `[control.feedforward]`: defaults, the loop it builds, and typed errors naming key and bound.

use dpcs::core::control::feedforward::{FeedforwardSettings, PathModel};
use dpcs::core::ConfigError;
use dpcs::scenario::Scenario;

fn field_of(e: ConfigError) -> String {
    match e {
        ConfigError::OutOfRange { field, .. } | ConfigError::Invalid { field, .. } => field,
    }
}

#[test]
fn section_defaults_and_the_loop_it_builds() {
    let s = Scenario::from_toml_str("[control]\n[control.feedforward]\n").unwrap();
    let control = s.control.as_ref().unwrap();
    let ff = control.feedforward.unwrap();
    assert_eq!(ff.settings().unwrap(), FeedforwardSettings::default());
    let cat = s.catenary_params().unwrap();
    let l = ff
        .feedforward_loop(
            cat.span_length,
            cat.contact_wire.tension,
            cat.contact_wire.density,
            3100.0,
        )
        .unwrap();
    assert_eq!(l.span_length, cat.span_length);
    // Default wire damping: the string value 2√(T·ρ) of the contact wire.
    let c = 2.0 * (cat.contact_wire.tension * cat.contact_wire.density).sqrt();
    assert_eq!(l.model, PathModel::spring_dashpot(3100.0, c));
    assert!(l.nominal_delay.is_none());
    // Without the section there is no feedforward.
    let none = Scenario::from_toml_str("[control]\n").unwrap();
    assert!(none.control.unwrap().feedforward.is_none());
    let given = Scenario::from_toml_str(
        "[control.feedforward]\nlearning_rate = 0.5\ncontact_damping_n_s_m = 350.0\nnominal_delay_ms = 20.0\n",
    )
    .unwrap();
    let ff = given.control.unwrap().feedforward.unwrap();
    assert_eq!(ff.settings().unwrap().learning_rate, 0.5);
    let l = ff.feedforward_loop(50.0, 30_000.0, 1.35, 3100.0).unwrap();
    assert_eq!(l.model, PathModel::spring_dashpot(3100.0, 350.0));
    assert_eq!(l.nominal_delay, Some(0.02));
}

#[test]
fn one_key_wrong_names_the_key() {
    for (text, key) in [
        ("learning_rate = 0.0", "control.feedforward.learning_rate"),
        ("learning_rate = 200.0", "control.feedforward.learning_rate"),
        (
            "max_frequency_hz = -1.0",
            "control.feedforward.max_frequency_hz",
        ),
        (
            "coefficient_cap_n = 0.0",
            "control.feedforward.coefficient_cap_n",
        ),
        (
            "max_phase_error_deg = 95.0",
            "control.feedforward.max_phase_error_deg",
        ),
        (
            "min_modulus_margin = 1.0",
            "control.feedforward.min_modulus_margin",
        ),
        (
            "min_modulus_margin = -0.1",
            "control.feedforward.min_modulus_margin",
        ),
        (
            "divergence_factor = 1.0",
            "control.feedforward.divergence_factor",
        ),
        (
            "budget_fraction = 1.5",
            "control.feedforward.budget_fraction",
        ),
        (
            "contact_stiffness_n_m = -5.0",
            "control.feedforward.contact_stiffness_n_m",
        ),
        (
            "contact_damping_n_s_m = -1.0",
            "control.feedforward.contact_damping_n_s_m",
        ),
        (
            "nominal_delay_ms = -3.0",
            "control.feedforward.nominal_delay_ms",
        ),
    ] {
        let s = Scenario::from_toml_str(&format!("[control.feedforward]\n{text}\n")).unwrap();
        let e = s.control.unwrap().validate().unwrap_err();
        let msg = e.to_string();
        assert_eq!(field_of(e), key, "{text}: {msg}");
    }
    // An unknown key is refused at parse time.
    assert!(Scenario::from_toml_str("[control.feedforward]\nlearning = 1.0\n").is_err());
}
