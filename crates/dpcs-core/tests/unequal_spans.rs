//! Unequal spans (`CatenaryParams::span_lengths`): equal lengths given explicitly build the
//! same catenary bit for bit; a longer span in a line of equal ones is shape-found to its design
//! height, its messenger sags as the taut-string parabola scales (L²) and it is softer at
//! mid-span (about as L, the taut-string point-load elasticity L/(4(T_c + T_m))).

use dpcs_core::catenary::{build, CatenaryParams, GRAVITY};
use dpcs_core::model::stiffness_profile::contact_stiffness;

/// The EN 50318 catenary (no pre-sag, no stitch wire: a flat contact wire) on 7 spans.
fn en50318(spans: Option<Vec<f64>>) -> CatenaryParams {
    let mut p = CatenaryParams::en50318_2002();
    p.n_spans = 7;
    p.span_lengths = spans;
    p
}

#[test]
fn equal_span_lengths_given_explicitly_build_the_same_catenary() {
    for mut p in [en50318(None), CatenaryParams::wuhan_guangzhou()] {
        p.n_spans = 6;
        let mut q = p.clone();
        q.span_lengths = Some(vec![p.span_length; 6]);
        assert!(q.has_equal_spans());
        let (a, b) = (build(&p).unwrap(), build(&q).unwrap());
        assert_eq!(a.mesh, b.mesh, "{}", p.name);
        assert_eq!(a.statics, b.statics, "{}", p.name);
    }
}

#[test]
fn supports_and_droppers_follow_the_span_lengths() {
    let p = en50318(Some(vec![60.0, 60.0, 60.0, 75.0, 60.0, 60.0, 48.0]));
    p.validate().unwrap();
    assert!(!p.has_equal_spans());
    assert_eq!(p.total_length(), 423.0);
    let cat = build(&p).unwrap();
    let xs: Vec<f64> = cat.mesh.supports.iter().map(|s| s.x).collect();
    let expected = [0.0, 60.0, 120.0, 180.0, 255.0, 315.0, 375.0, 423.0];
    assert_eq!(xs.len(), expected.len());
    for (x, e) in xs.iter().zip(expected) {
        assert!((x - e).abs() < 1e-9, "support at {x}, expected {e}");
    }
    // The 75 m span's droppers: the 60 m layout (4.5 … 55.5 m) scaled by 75/60.
    let long: Vec<f64> = cat
        .statics
        .droppers
        .iter()
        .filter(|d| d.span == 3)
        .map(|d| d.x - 180.0)
        .collect();
    assert_eq!(long.len(), 9);
    for (i, x) in long.iter().enumerate() {
        let e = (4.5 + 6.375 * i as f64) * 1.25;
        assert!((x - e).abs() < 1e-9, "dropper {i} at {x}, expected {e}");
    }
    assert_eq!(p.central_spans("s", 1).unwrap(), (180.0, 255.0));
}

/// Length of dropper `index` of span `span` [m].
fn dropper_length(cat: &dpcs_core::catenary::Catenary, span: usize, index: usize) -> f64 {
    cat.statics
        .droppers
        .iter()
        .find(|d| d.span == span && d.index_in_span == index)
        .map(|d| d.upper_z - d.lower_z)
        .unwrap()
}

#[test]
fn a_longer_span_sags_as_the_taut_string_and_is_softer_at_mid_span() {
    let p = en50318(Some(vec![60.0, 60.0, 60.0, 75.0, 60.0, 60.0, 60.0]));
    let cat = build(&p).unwrap();
    // Static equilibrium: the independent 2D truss with the found dropper lengths holds the
    // contact wire at its design height in every span, the long one included.
    // (To round-off: build() itself only refuses beyond MAX_HEIGHT_ERROR = 1 mm.)
    assert!(
        cat.statics.max_height_error < 1e-9,
        "{}",
        cat.statics.max_height_error
    );
    assert!(
        cat.statics.check_residual < 1e-6,
        "{}",
        cat.statics.check_residual
    );
    for d in &cat.statics.droppers {
        assert!((d.lower_z - p.contact_height).abs() < 1e-6, "{d:?}");
    }

    // Messenger sag between the first and the middle dropper of a span. Taut string under a
    // uniform load w (wires, dropper and clamp masses spread over the span): the messenger is
    // the parabola z_s − w ξ(L − ξ)/(2 T_m) and, the contact wire being flat, the dropper length
    // drops by Δ = w/(2 T_m) · (L²/4 − ξ₀(L − ξ₀)), ξ₀ the first dropper (scaled with L): Δ ∝ L².
    let sag = |span: usize| dropper_length(&cat, span, 0) - dropper_length(&cat, span, 4);
    let (short, long) = (sag(2), sag(3));
    let ratio = long / short;
    let expected_ratio = (75.0f64 / 60.0).powi(2);
    assert!(
        (ratio / expected_ratio - 1.0).abs() < 0.02,
        "sag ratio {ratio} vs (75/60)² = {expected_ratio}"
    );
    let d = &p.droppers;
    let dropper_mass = d.positions.len() as f64
        * (d.clamp_mass_upper + d.clamp_mass_lower + d.density * p.encumbrance);
    let w = GRAVITY
        * (p.contact_wire.density + p.messenger_wire.density + dropper_mass / p.span_length);
    let xi0 = d.positions[0];
    let taut = w / (2.0 * p.messenger_wire.tension) * (60.0 * 60.0 / 4.0 - xi0 * (60.0 - xi0));
    assert!(
        (short / taut - 1.0).abs() < 0.05,
        "sag of a 60 m span {short} m vs taut string {taut} m"
    );

    // Elasticity at mid-span (1/k under a unit load). Taut-string estimate with the two wires
    // moving together: L / (4 (T_c + T_m)); the wires are tied only at the droppers and the
    // contact wire runs on through the steady arms, so the estimate is rough, but the ratio
    // of a 75 m to a 60 m span should be near 75/60.
    let prof = contact_stiffness(&cat.mesh, &[150.0, 217.5]).unwrap();
    let (e60, e75) = (1.0 / prof.k[0], 1.0 / prof.k[1]);
    let t = p.contact_wire.tension + p.messenger_wire.tension;
    let (s60, s75) = (60.0 / (4.0 * t), 75.0 / (4.0 * t));
    println!("mid-span elasticity: 60 m {e60:.4e} m/N (string {s60:.4e}), 75 m {e75:.4e} m/N (string {s75:.4e})");
    assert!(e75 > e60);
    assert!(
        ((e75 / e60) / 1.25 - 1.0).abs() < 0.10,
        "elasticity ratio {} vs 75/60",
        e75 / e60
    );
    for (e, s) in [(e60, s60), (e75, s75)] {
        assert!(
            (e / s - 1.0).abs() < 0.25,
            "elasticity {e} vs taut string {s}"
        );
    }
}

#[test]
fn bad_span_lengths_are_named() {
    let mut p = en50318(Some(vec![60.0; 6]));
    let e = p.validate().unwrap_err();
    assert_eq!(e.field(), "catenary.span_lengths");
    assert!(e.to_string().contains("n_spans = 7"), "{e}");
    p.span_lengths = Some(vec![60.0, 60.0, -1.0, 60.0, 60.0, 60.0, 60.0]);
    assert_eq!(
        p.validate().unwrap_err().field(),
        "catenary.span_lengths[2]"
    );
    // Element length bounded by the shortest span.
    p.span_lengths = Some(vec![60.0, 60.0, 0.4, 60.0, 60.0, 60.0, 60.0]);
    let e = p.validate().unwrap_err();
    assert_eq!(e.field(), "catenary.mesh.element_length");
    assert!(e.to_string().contains("the shortest span (0.4 m)"), "{e}");
}
