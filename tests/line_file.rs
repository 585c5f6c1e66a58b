//! `[catenary] line = "line.csv"`: a line table of per-span dropper lists over a preset's wire
//! data. A table that copies the preset's geometry reproduces the preset's run; a line of
//! unequal spans with different dropper counts builds, runs and puts every dropper where the
//! file says, with the contact wire shape-found to its design height plus the file's offset;
//! each kind of bad row is refused naming the file, the row and the column.

mod common;

use std::fmt::Write as _;
use std::path::{Path, PathBuf};

use common::{small_scenario, temp_dir};
use dpcs::run::run_quiet;
use dpcs::scenario::Scenario;
use dpcs_core::catenary::CatenaryParams;

/// A line file of `spans`: per span its length and its droppers `(x, offset)`.
fn write_line(dir: &Path, name: &str, spans: &[(f64, Vec<(f64, f64)>)], offsets: bool) -> PathBuf {
    let mut text = String::from(if offsets {
        "span,span_length_m,dropper_x_m,height_offset_m\n"
    } else {
        "span,span_length_m,dropper_x_m\n"
    });
    for (k, (l, droppers)) in spans.iter().enumerate() {
        for (x, dz) in droppers {
            // `{}` is Rust's shortest round-trip form: the file holds the preset's numbers bit
            // for bit.
            if offsets {
                writeln!(text, "{},{l},{x},{dz}", k + 1).unwrap();
            } else {
                writeln!(text, "{},{l},{x}", k + 1).unwrap();
            }
        }
    }
    let path = dir.join(name);
    std::fs::write(&path, text).unwrap();
    path
}

/// [`small_scenario`] (6 spans of the Wuhan–Guangzhou preset, 1 m elements) with its layout
/// from `line` instead of `n_spans`.
fn on_line(line: &Path) -> Scenario {
    let mut s = small_scenario();
    s.catenary.n_spans = None;
    s.catenary.line = Some(line.to_path_buf());
    s
}

#[test]
fn a_line_copying_the_preset_reproduces_its_run() {
    let dir = temp_dir("line-copy");
    let preset = small_scenario();
    let p = preset.catenary_params().unwrap();
    let spans: Vec<(f64, Vec<(f64, f64)>)> = (0..p.n_spans)
        .map(|k| {
            let xs = p.dropper_positions_in(k).into_iter().map(|x| (x, 0.0));
            (p.span_length_of(k), xs.collect())
        })
        .collect();
    let path = write_line(&dir, "copy.csv", &spans, true);
    let line = on_line(&path);
    let q = line.catenary_params().unwrap();
    assert_eq!(q.n_spans, 6);
    assert_eq!(q.span_lengths, None);
    assert_eq!(q.span_droppers.as_ref().map(Vec::len), Some(6));

    let a = run_quiet(&preset, None).unwrap();
    let b = run_quiet(&line, None).unwrap();
    for (x, y) in a.pantographs.iter().zip(&b.pantographs) {
        let (ma, mb) = (&x.metrics, &y.metrics);
        println!(
            "{}: σ {} vs {} (Δ {:e}), uplift {:?} vs {:?}",
            x.label,
            ma.std,
            mb.std,
            mb.std - ma.std,
            ma.uplift_max_mm,
            mb.uplift_max_mm
        );
        assert!((ma.std - mb.std).abs() < 1e-12, "{} vs {}", ma.std, mb.std);
        assert!((ma.mean - mb.mean).abs() < 1e-12);
        let (ua, ub) = (ma.uplift_max_mm.unwrap(), mb.uplift_max_mm.unwrap());
        assert!((ua - ub).abs() < 1e-12, "{ua} vs {ub}");
    }
}

/// Spans of 50, 60, 45, 55, 50 and 50 m with 7, 8, 6, 9, 7 and 5 droppers at irregular places
/// and offsets of a few millimetres.
fn irregular_spans() -> Vec<(f64, Vec<(f64, f64)>)> {
    let layout = |l: f64, n: usize, shift: f64| -> Vec<(f64, f64)> {
        // n droppers from 4.5 m to l − 4.5 m, the interior ones nudged by `shift`·(−1)^i.
        (0..n)
            .map(|i| {
                let t = i as f64 / (n - 1) as f64;
                let nudge = if i == 0 || i == n - 1 {
                    0.0
                } else {
                    shift * if i % 2 == 0 { 1.0 } else { -1.0 }
                };
                let dz = 0.001 * ((i * 7 + n) % 5) as f64 - 0.002;
                (4.5 + t * (l - 9.0) + nudge, dz)
            })
            .collect()
    };
    vec![
        (50.0, layout(50.0, 7, 0.0)),
        (60.0, layout(60.0, 8, 0.7)),
        (45.0, layout(45.0, 6, -0.4)),
        (55.0, layout(55.0, 9, 0.3)),
        (50.0, layout(50.0, 7, 0.5)),
        (50.0, layout(50.0, 5, 0.0)),
    ]
}

#[test]
fn unequal_spans_with_their_own_droppers_run_where_the_file_says() {
    let dir = temp_dir("line-irregular");
    let spans = irregular_spans();
    let path = write_line(&dir, "line.csv", &spans, true);
    let s = on_line(&path);
    let p: CatenaryParams = s.catenary_params().unwrap();
    assert_eq!(p.n_spans, 6);
    assert_eq!(
        p.span_lengths,
        Some(vec![50.0, 60.0, 45.0, 55.0, 50.0, 50.0])
    );
    let cat = p.build().unwrap();
    let st = &cat.statics;
    let expected: usize = spans.iter().map(|(_, d)| d.len()).sum();
    assert_eq!(st.droppers.len(), expected);
    let supports = p.support_positions();
    // Droppers sorted by x are span by span, in file order.
    let rows = spans
        .iter()
        .enumerate()
        .flat_map(|(k, (l, d))| d.iter().map(move |&(x, dz)| (k, *l, x, dz)));
    let mut worst: f64 = 0.0;
    for (d, (k, l, x, dz)) in st.droppers.iter().zip(rows) {
        assert_eq!(d.span, k);
        assert!((d.x - (supports[k] + x)).abs() < 1e-9, "{} vs {}", d.x, x);
        // Shape-finding holds the contact wire at the pre-sag design height plus the offset.
        let target = p.design_height_in_span(l, x) + dz;
        assert!((d.lower_z - target).abs() < 1e-9, "span {k} x {x}");
        worst = worst.max((d.lower_z - target).abs());
        assert!(d.pretension > 0.0 && d.length > 0.0);
    }
    println!(
        "worst clamp height error {worst:e} m, truss check {:e} m",
        st.max_height_error
    );
    assert!(worst < 1e-9, "{worst}");
    // The independent 2D truss with the found lengths lands on those heights too (measured
    // 1e-13 m; build() itself only refuses beyond MAX_HEIGHT_ERROR = 1 mm).
    assert!(st.max_height_error < 1e-9, "{}", st.max_height_error);
    // The offsets matter: without them the droppers are cut differently.
    let flat = write_line(&dir, "flat.csv", &spans, false);
    let q = on_line(&flat).catenary_params().unwrap().build().unwrap();
    assert_ne!(q.statics.droppers, st.droppers);

    let r = run_quiet(&s, None).unwrap();
    for pr in &r.pantographs {
        assert!(pr.metrics.std.is_finite() && pr.metrics.std > 0.0);
        assert!(
            pr.metrics.mean > 100.0 && pr.metrics.mean < 250.0,
            "{}",
            pr.metrics.mean
        );
    }
}

/// The error message of the line file `body` (header included) in a scenario.
fn line_error(tag: &str, body: &str) -> String {
    let dir = temp_dir(&format!("line-bad-{tag}"));
    let path = dir.join("line.csv");
    std::fs::write(&path, body).unwrap();
    let err = on_line(&path).check().unwrap_err();
    assert_eq!(err.field(), "catenary.line", "{err}");
    let msg = err.to_string();
    assert!(msg.contains("line.csv"), "{msg}");
    msg
}

#[test]
fn bad_rows_are_named_by_row_and_column() {
    let head = "span,span_length_m,dropper_x_m\n";
    let ok = "1,50,4.5\n1,50,25\n1,50,45.5\n";
    let cases = [
        (
            "nan",
            format!("{head}{ok}2,50,abc\n"),
            "row 4 (line 5), column dropper_x_m",
        ),
        (
            "empty",
            format!("{head}{ok}2,,4.5\n"),
            "row 4 (line 5), column span_length_m",
        ),
        (
            "outside",
            format!("{head}{ok}2,50,50\n"),
            "row 4 (line 5), column dropper_x_m",
        ),
        (
            "negative",
            format!("{head}1,50,-1\n"),
            "row 1 (line 2), column dropper_x_m",
        ),
        (
            "order",
            format!("{head}1,50,4.5\n1,50,30\n1,50,20\n"),
            "row 3 (line 4), column dropper_x_m",
        ),
        (
            "skip",
            format!("{head}{ok}3,50,4.5\n"),
            "row 4 (line 5), column span",
        ),
        (
            "back",
            format!("{head}{ok}2,50,4.5\n1,50,30\n"),
            "row 5 (line 6), column span",
        ),
        (
            "first",
            format!("{head}2,50,4.5\n"),
            "row 1 (line 2), column span",
        ),
        (
            "length",
            format!("{head}1,50,4.5\n1,55,30\n"),
            "row 2 (line 3), column span_length_m",
        ),
        (
            "stitch",
            format!("{head}1,50,4.5\n1,50,41\n"),
            "row 2 (line 3), column dropper_x_m",
        ),
        (
            "offset",
            "span,span_length_m,dropper_x_m,height_offset_m\n1,50,4.5,0\n1,50,25,2.5\n".to_string(),
            "row 2 (line 3), column height_offset_m",
        ),
        (
            "ragged",
            format!("{head}1,50,4.5\n1,50\n"),
            "row 2 (line 3)",
        ),
    ];
    for (tag, body, place) in cases {
        let msg = line_error(tag, &body);
        println!("{tag}: {msg}");
        assert!(msg.contains(place), "{tag}: {msg}");
    }
    // A missing or unknown column is named in the header.
    let msg = line_error("missing", "span,dropper_x_m\n1,4.5\n");
    assert!(
        msg.contains("header: missing column 'span_length_m'"),
        "{msg}"
    );
    let msg = line_error(
        "unknown",
        "span,span_length_m,dropper_x_m,height_mm\n1,50,4.5,3\n",
    );
    assert!(msg.contains("unknown column 'height_mm'"), "{msg}");
    let msg = line_error("no-rows", head);
    assert!(msg.contains("no data row"), "{msg}");
}

#[test]
fn a_line_file_excludes_n_spans_and_is_taken_from_the_scenario_directory() {
    let dir = temp_dir("line-scenario");
    write_line(&dir, "line.csv", &irregular_spans(), true);
    let scenario = dir.join("scenario.toml");
    std::fs::write(
        &scenario,
        "[catenary]\npreset = \"wuhan_guangzhou\"\nline = \"line.csv\"\nelement_length_m = 1.0\n",
    )
    .unwrap();
    let s = Scenario::from_file(&scenario).unwrap();
    assert_eq!(
        s.catenary.line.as_deref(),
        Some(dir.join("line.csv").as_path())
    );
    assert_eq!(s.catenary_params().unwrap().n_spans, 6);
    let mut t = s.clone();
    t.catenary.n_spans = Some(6);
    let err = t.catenary_params().unwrap_err();
    assert_eq!(err.field(), "catenary.line");
    assert!(err.to_string().contains("catenary.n_spans"), "{err}");
    // Active control fits a stiffness periodic in the span: it refuses per-span layouts.
    let p = s.catenary_params().unwrap();
    assert!(!p.is_span_periodic());
}

#[test]
fn a_dropper_shape_finding_cannot_hold_is_named_as_the_line_file() {
    // A 100 mm design offset at one dropper among level neighbours: holding the wire up there
    // would need its neighbours to push.
    let dir = temp_dir("line-push");
    let xs = [4.5, 11.0, 18.0, 25.0, 32.0, 39.0, 45.5];
    let spans: Vec<(f64, Vec<(f64, f64)>)> = (0..6)
        .map(|k| {
            let d = xs
                .iter()
                .map(|&x| (x, if k == 2 && x == 25.0 { 0.1 } else { 0.0 }))
                .collect();
            (50.0, d)
        })
        .collect();
    let path = write_line(&dir, "push.csv", &spans, true);
    let err = on_line(&path).build().unwrap_err();
    assert_eq!(err.field(), "catenary.line", "{err}");
    assert!(err.to_string().contains("push"), "{err}");
}
