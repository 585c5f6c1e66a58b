//! Random contact-wire height errors at the droppers (`CatenaryParams::height_errors`): none and
//! a zero standard deviation build the design line bit for bit; the same seed builds the same
//! line and another seed another; shape-finding puts every dropper's contact-wire clamp at its
//! design height plus its drawn error, and the drawn errors have the asked spread.

use dpcs_core::catenary::{build, CatenaryParams, HeightErrors};

fn with_errors(std_m: f64, seed: u64) -> CatenaryParams {
    let mut p = CatenaryParams::wuhan_guangzhou();
    p.height_errors = Some(HeightErrors { std_m, seed });
    p
}

#[test]
fn zero_spread_is_the_design_line_and_seeds_repeat() {
    let design = build(&CatenaryParams::wuhan_guangzhou()).unwrap();
    let zero = build(&with_errors(0.0, 5)).unwrap();
    assert_eq!(design.mesh, zero.mesh);
    assert_eq!(design.statics, zero.statics);

    let a = build(&with_errors(0.001, 7)).unwrap();
    let b = build(&with_errors(0.001, 7)).unwrap();
    let c = build(&with_errors(0.001, 8)).unwrap();
    assert_eq!(a.mesh, b.mesh);
    assert_eq!(a.statics, b.statics);
    assert_ne!(a.statics.droppers, c.statics.droppers);
    assert_ne!(a.mesh, design.mesh);
}

#[test]
fn each_dropper_sits_at_its_design_height_plus_its_error() {
    let std = 0.001;
    let p = with_errors(std, 2026);
    let errors = p.dropper_height_errors();
    let cat = build(&p).unwrap();
    let droppers = &cat.statics.droppers;
    assert_eq!(droppers.len(), errors.len());
    // Layout order is span by span along the track: the report's order (sorted by x).
    for (d, e) in droppers.iter().zip(&errors) {
        let xi = p.dropper_positions_in(d.span)[d.index_in_span];
        let design = p.design_height_in_span(p.span_length_of(d.span), xi);
        assert!(
            (d.lower_z - (design + e)).abs() < 1e-9,
            "dropper at {} m: {} vs {} + {e}",
            d.x,
            d.lower_z,
            design
        );
    }
    // The independent 2D truss check with the found lengths lands on those heights too, to
    // round-off (build() itself only refuses beyond MAX_HEIGHT_ERROR = 1 mm).
    assert!(
        cat.statics.max_height_error < 1e-9,
        "{}",
        cat.statics.max_height_error
    );
    // Spread of the draws: 140 droppers, sample mean within 3 σ/√n of 0 and sample σ within
    // 15 % of the asked one (≈ 2.5 standard errors of σ̂ for n = 140).
    let n = errors.len() as f64;
    let mean = errors.iter().sum::<f64>() / n;
    let sd = (errors.iter().map(|e| (e - mean).powi(2)).sum::<f64>() / (n - 1.0)).sqrt();
    assert!(n >= 100.0, "{n} droppers");
    assert!(mean.abs() < 3.0 * std / n.sqrt(), "mean {mean}");
    assert!((sd / std - 1.0).abs() < 0.15, "sd {sd}");
}

#[test]
fn out_of_range_spreads_are_named() {
    for bad in [-1e-3, 0.06, f64::NAN] {
        let err = with_errors(bad, 1).validate().unwrap_err();
        assert_eq!(err.field(), "catenary.height_errors.std_m", "{bad}: {err}");
    }
}
