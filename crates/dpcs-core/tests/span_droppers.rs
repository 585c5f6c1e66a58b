//! Per-span dropper lists and design height offsets (`CatenaryParams::span_droppers`,
//! `height_offsets`): lists equal to the shared layout and zero offsets build the same catenary
//! bit for bit; each span's list is laid where it says, its clamps at design height + offset;
//! lists and offsets of the wrong shape or out of their bounds are named by span and index.

use dpcs_core::catenary::{build, CatenaryParams};

fn six_spans() -> CatenaryParams {
    let mut p = CatenaryParams::wuhan_guangzhou();
    p.n_spans = 6;
    p
}

#[test]
fn the_shared_layout_as_lists_and_zero_offsets_build_the_same_catenary() {
    let p = six_spans();
    let mut q = p.clone();
    q.span_droppers = Some(vec![p.droppers.positions.clone(); 6]);
    q.height_offsets = Some(vec![vec![0.0; 7]; 6]);
    q.validate().unwrap();
    let (a, b) = (build(&p).unwrap(), build(&q).unwrap());
    assert_eq!(a.mesh, b.mesh);
    assert_eq!(a.statics, b.statics);
    assert!(!q.is_span_periodic() && p.is_span_periodic());
}

#[test]
fn each_span_has_its_own_droppers_at_their_offset_heights() {
    let mut p = six_spans();
    let lists = vec![
        vec![4.5, 25.0, 45.5],
        vec![4.5, 12.0, 20.0, 30.0, 38.0, 45.5],
        vec![4.5, 11.0, 18.0, 25.0, 32.0, 39.0, 45.5],
        vec![4.5, 15.0, 25.0, 35.0, 45.5],
        vec![4.5, 25.0, 45.5],
        vec![4.5, 20.0, 30.0, 45.5],
    ];
    let offsets: Vec<Vec<f64>> = lists
        .iter()
        .enumerate()
        .map(|(k, l)| (0..l.len()).map(|i| 1e-3 * ((k + i) % 3) as f64).collect())
        .collect();
    p.span_droppers = Some(lists.clone());
    p.height_offsets = Some(offsets.clone());
    p.validate().unwrap();
    assert_eq!(p.dropper_count(), 28);
    let cat = build(&p).unwrap();
    // To round-off (build() itself only refuses beyond MAX_HEIGHT_ERROR = 1 mm).
    assert!(
        cat.statics.max_height_error < 1e-9,
        "{}",
        cat.statics.max_height_error
    );
    let ds = &cat.statics.droppers;
    assert_eq!(ds.len(), 28);
    for d in ds {
        let xi = lists[d.span][d.index_in_span];
        assert!((d.x - (50.0 * d.span as f64 + xi)).abs() < 1e-9);
        let target = p.design_height(xi) + offsets[d.span][d.index_in_span];
        assert!((d.lower_z - target).abs() < 1e-9, "span {} x {xi}", d.span);
    }
}

#[test]
fn bad_lists_and_offsets_are_named() {
    let field = |p: &CatenaryParams| p.validate().unwrap_err().field().to_string();
    let mut p = six_spans();
    p.span_droppers = Some(vec![vec![4.5, 25.0]; 5]);
    assert_eq!(field(&p), "catenary.span_droppers");
    let mut lists = vec![vec![4.5, 25.0, 45.5]; 6];
    lists[2][1] = 50.0;
    p.span_droppers = Some(lists.clone());
    assert_eq!(field(&p), "catenary.span_droppers[2][1]");
    lists[2] = vec![4.5, 30.0, 20.0];
    p.span_droppers = Some(lists.clone());
    assert_eq!(field(&p), "catenary.span_droppers[2][2]");
    lists[2] = vec![];
    p.span_droppers = Some(lists.clone());
    assert_eq!(field(&p), "catenary.span_droppers[2]");
    lists[2] = vec![4.5, 41.0]; // on the stitch clamp 9 m before the support
    p.span_droppers = Some(lists.clone());
    assert_eq!(field(&p), "catenary.span_droppers[2][1]");
    lists[2] = vec![4.5, 25.0, 45.5];
    p.span_droppers = Some(lists);
    p.height_offsets = Some(vec![vec![0.0; 3]; 5]);
    assert_eq!(field(&p), "catenary.height_offsets");
    let mut o = vec![vec![0.0; 3]; 6];
    o[4] = vec![0.0; 2];
    p.height_offsets = Some(o.clone());
    assert_eq!(field(&p), "catenary.height_offsets[4]");
    o[4] = vec![0.0, 2.0, 0.0]; // ≥ the 1.6 m encumbrance
    p.height_offsets = Some(o.clone());
    assert_eq!(field(&p), "catenary.height_offsets[4][1]");
    o[4] = vec![0.0, f64::NAN, 0.0];
    p.height_offsets = Some(o);
    assert_eq!(field(&p), "catenary.height_offsets[4][1]");
}
