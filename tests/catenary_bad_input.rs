//! Every invalid catenary parameter is rejected with a typed error naming the field.

use dpcs::core::catenary::{build, CatenaryParams, DropperStiffness};
use dpcs::core::ConfigError;

fn out_of_range(p: CatenaryParams, field: &str) {
    match build(&p) {
        Err(ConfigError::OutOfRange { field: f, .. }) => assert_eq!(f, field),
        other => panic!("{field}: expected OutOfRange, got {other:?}"),
    }
}

fn invalid(p: CatenaryParams, field: &str) {
    match build(&p) {
        Err(ConfigError::Invalid { field: f, .. }) => assert_eq!(f, field),
        other => panic!("{field}: expected Invalid, got {other:?}"),
    }
}

fn wg() -> CatenaryParams {
    CatenaryParams::wuhan_guangzhou()
}

#[test]
fn layout_fields() {
    out_of_range(
        CatenaryParams {
            span_length: -50.0,
            ..wg()
        },
        "catenary.span_length",
    );
    out_of_range(CatenaryParams { n_spans: 0, ..wg() }, "catenary.n_spans");
    out_of_range(
        CatenaryParams {
            encumbrance: 0.0,
            ..wg()
        },
        "catenary.encumbrance",
    );
    out_of_range(
        CatenaryParams {
            contact_height: f64::NAN,
            ..wg()
        },
        "catenary.contact_height",
    );
    out_of_range(
        CatenaryParams {
            presag: -0.01,
            ..wg()
        },
        "catenary.presag",
    );
    out_of_range(
        CatenaryParams {
            presag: 2.0,
            ..wg()
        },
        "catenary.presag",
    );
}

#[test]
fn wire_fields() {
    let mut p = wg();
    p.contact_wire.density = -1.35;
    out_of_range(p, "catenary.contact_wire.density");
    let mut p = wg();
    p.contact_wire.tension = 0.0;
    out_of_range(p, "catenary.contact_wire.tension");
    let mut p = wg();
    p.messenger_wire.ea = 0.0;
    out_of_range(p, "catenary.messenger_wire.ea");
    let mut p = wg();
    p.messenger_wire.ei = -1.0;
    out_of_range(p, "catenary.messenger_wire.ei");
    let mut p = wg();
    p.messenger_wire.tension = f64::INFINITY;
    out_of_range(p, "catenary.messenger_wire.tension");
    let mut p = wg();
    if let Some(s) = p.stitch_wire.as_mut() {
        s.wire.tension = 25_000.0;
    }
    out_of_range(p, "catenary.stitch_wire.wire.tension");
    let mut p = wg();
    if let Some(s) = p.stitch_wire.as_mut() {
        s.length = 50.0;
    }
    out_of_range(p, "catenary.stitch_wire.length");
    let mut p = wg();
    if let Some(s) = p.stitch_wire.as_mut() {
        s.wire.density = 0.0;
    }
    out_of_range(p, "catenary.stitch_wire.wire.density");
}

#[test]
fn dropper_fields() {
    let mut p = wg();
    p.droppers.positions[6] = 50.5;
    out_of_range(p, "catenary.droppers.positions[6]");
    let mut p = wg();
    p.droppers.positions[0] = -1.0;
    out_of_range(p, "catenary.droppers.positions[0]");
    let mut p = wg();
    p.droppers.positions[0] = 0.0;
    out_of_range(p, "catenary.droppers.positions[0]");
    let mut p = wg();
    p.droppers.positions.swap(2, 3);
    invalid(p, "catenary.droppers.positions[3]");
    let mut p = wg();
    p.droppers.positions.clear();
    invalid(p, "catenary.droppers.positions");
    let mut p = wg();
    p.droppers.positions[1] = 9.0; // on the stitch-wire clamp
    invalid(p, "catenary.droppers.positions[1]");
    let mut p = wg();
    p.droppers.density = -0.1;
    out_of_range(p, "catenary.droppers.density");
    let mut p = wg();
    p.droppers.stiffness = DropperStiffness::Spring(0.0);
    out_of_range(p, "catenary.droppers.stiffness.spring");
    let mut p = wg();
    p.droppers.stiffness = DropperStiffness::Axial(-2e5);
    out_of_range(p, "catenary.droppers.stiffness.axial");
    let mut p = wg();
    p.droppers.clamp_mass_upper = -0.2;
    out_of_range(p, "catenary.droppers.clamp_mass_upper");
    let mut p = wg();
    p.droppers.clamp_mass_lower = f64::NAN;
    out_of_range(p, "catenary.droppers.clamp_mass_lower");
}

#[test]
fn support_damping_and_mesh_fields() {
    let mut p = wg();
    p.steady_arm.mass = -1.0;
    out_of_range(p, "catenary.steady_arm.mass");
    let mut p = wg();
    p.steady_arm.stiffness = Some(0.0);
    out_of_range(p, "catenary.steady_arm.stiffness");
    out_of_range(
        CatenaryParams {
            messenger_support_stiffness: Some(-5e5),
            ..wg()
        },
        "catenary.messenger_support_stiffness",
    );
    let mut p = wg();
    p.rayleigh.alpha = -0.0125;
    out_of_range(p, "catenary.rayleigh.alpha");
    let mut p = wg();
    p.rayleigh.beta = f64::NAN;
    out_of_range(p, "catenary.rayleigh.beta");
    let mut p = wg();
    p.mesh.element_length = 0.0;
    out_of_range(p, "catenary.mesh.element_length");
    let mut p = wg();
    p.mesh.element_length = -0.5;
    out_of_range(p, "catenary.mesh.element_length");
    let mut p = wg();
    p.mesh.element_length = 60.0;
    out_of_range(p, "catenary.mesh.element_length");
}

#[test]
fn a_messenger_that_sags_below_the_contact_wire_names_a_dropper() {
    // A slack messenger (2 kN) would sag metres: the mid-span droppers would need a negative
    // length. Shape-finding must refuse, naming the dropper.
    let mut p = wg();
    p.stitch_wire = None;
    p.messenger_wire.tension = 2_000.0;
    match build(&p) {
        Err(ConfigError::Invalid { field, reason }) => {
            assert!(field.starts_with("catenary.droppers.positions["), "{field}");
            assert!(reason.contains("length"), "{reason}");
        }
        other => panic!("expected a dropper error, got {other:?}"),
    }
}

#[test]
fn unknown_json_field_is_rejected() {
    let s = serde_json::to_string(&wg()).expect("serialise");
    let bad = s.replacen("\"encumbrance\"", "\"encumbrence\"", 1);
    assert!(serde_json::from_str::<CatenaryParams>(&bad).is_err());
    let ok: CatenaryParams = serde_json::from_str(&s).expect("round trip");
    assert_eq!(ok, wg());
}
