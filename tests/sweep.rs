//! `dpcs::study::sweep` (`dpcs sweep FILE`): the grid's order, rows equal to the same scenarios run
//! directly, failures kept as rows naming the key, the SD reduction against the passive run, the
//! CSV table, and the command line's exit codes.

mod common;

use std::process::Command;

use common::{small_controlled_scenario, small_scenario, temp_dir};
use dpcs::run::run_quiet;
use dpcs::study::sweep::{columns, run_sweep, to_csv, with_fields, Axis, Point, Row, SweepFile};
use serde_json::{json, Value};

fn cell<'a>(row: &'a Row, key: &str) -> Option<&'a Value> {
    row.iter().find(|(k, _)| k == key).map(|(_, v)| v)
}

fn num(row: &Row, key: &str) -> f64 {
    cell(row, key)
        .and_then(Value::as_f64)
        .unwrap_or_else(|| panic!("no number {key} in {row:?}"))
}

fn sweep_of(axes: &[(&str, Vec<Value>)]) -> SweepFile {
    SweepFile {
        base: None,
        workers: Some(2),
        baseline: true,
        axis: axes
            .iter()
            .map(|(k, v)| Axis {
                key: k.to_string(),
                values: v.clone(),
            })
            .collect(),
    }
}

#[test]
fn the_grid_crosses_the_axes_with_the_last_fastest() {
    let s = sweep_of(&[
        ("speed_kmh", vec![json!(250), json!(300)]),
        (
            "pantographs.1.offset_m",
            vec![json!(50.0), json!(60.0), json!(70.0)],
        ),
    ]);
    let points = s.points().unwrap();
    assert_eq!(points.len(), 6);
    let pairs: Vec<(f64, f64)> = points
        .iter()
        .map(|p| (p[0].1.as_f64().unwrap(), p[1].1.as_f64().unwrap()))
        .collect();
    assert_eq!(
        pairs,
        [
            (250., 50.),
            (250., 60.),
            (250., 70.),
            (300., 50.),
            (300., 60.),
            (300., 70.)
        ]
    );
    let empty = sweep_of(&[("speed_kmh", vec![])]);
    let e = empty.points().unwrap_err().to_string();
    assert!(e.contains("axis[0].values"), "{e}");
}

#[test]
fn rows_equal_the_same_scenarios_run_directly_and_failures_stay_as_rows() {
    let base = small_scenario();
    let points: Vec<Point> = vec![
        vec![("speed_kmh".into(), json!(250))],
        vec![("speed_kmh".into(), json!(320.0))],
        // Beyond the contact wire's wave speed: refused before the run.
        vec![("speed_kmh".into(), json!(900))],
        // No such key.
        vec![("catenary.no_such_key".into(), json!(1))],
        // An index past the list's end.
        vec![("pantographs.5.offset_m".into(), json!(10))],
    ];
    let rows = run_sweep(&base, &points, 2, true, &|_, _| {});
    assert_eq!(rows.len(), points.len());
    for (row, point) in rows.iter().zip(&points).take(2) {
        assert_eq!(cell(row, "ok"), Some(&Value::Bool(true)), "{row:?}");
        let direct = run_quiet(&with_fields(&base, point).unwrap(), None).unwrap();
        for (i, p) in direct.pantographs.iter().enumerate() {
            assert_eq!(num(row, &format!("p{i}_std_n")), p.metrics.std);
            assert_eq!(num(row, &format!("p{i}_mean_n")), p.metrics.mean);
            assert_eq!(num(row, &format!("p{i}_stat_max_n")), p.metrics.stat_max);
        }
        // A passive point has no control columns.
        assert!(cell(row, "p0_sd_reduction_pct").is_none());
    }
    let field = |r: &Row| {
        cell(r, "error_field")
            .and_then(Value::as_str)
            .map(str::to_string)
    };
    assert_eq!(cell(&rows[2], "ok"), Some(&Value::Bool(false)));
    assert_eq!(field(&rows[2]).as_deref(), Some("speed_kmh"));
    assert_eq!(cell(&rows[2], "error_type"), Some(&json!("bad input")));
    assert_eq!(field(&rows[3]).as_deref(), Some("catenary.no_such_key"));
    let e3 = cell(&rows[3], "error").and_then(Value::as_str).unwrap();
    assert!(e3.contains("no field catenary.no_such_key"), "{e3}");
    let e4 = cell(&rows[4], "error").and_then(Value::as_str).unwrap();
    assert!(e4.contains("not an index of a 2-entry list"), "{e4}");

    // The CSV holds every row and every column, the point's keys first.
    let csv = to_csv(&rows);
    let lines: Vec<&str> = csv.lines().collect();
    assert_eq!(lines.len(), 1 + rows.len());
    let header: Vec<&str> = lines[0].split(',').collect();
    assert_eq!(header.len(), columns(&rows).len());
    assert_eq!(header[0], "speed_kmh");
    assert!(lines[3].starts_with("900,False,"), "{}", lines[3]);
}

#[test]
fn a_controlled_point_gets_its_sd_reduction_against_the_passive_run() {
    let base = small_controlled_scenario();
    let point: Point = vec![("speed_kmh".into(), json!(300))];
    let rows = run_sweep(&base, std::slice::from_ref(&point), 2, true, &|_, _| {});
    let row = &rows[0];
    let controlled = with_fields(&base, &point).unwrap();
    let mut passive = controlled.clone();
    passive.control = None;
    let c = run_quiet(&controlled, None).unwrap();
    let p = run_quiet(&passive, None).unwrap();
    for i in 0..2 {
        let want = 100.0 * (1.0 - c.pantographs[i].metrics.std / p.pantographs[i].metrics.std);
        assert_eq!(num(row, &format!("p{i}_sd_reduction_pct")), want);
        let u = num(row, &format!("p{i}_u_max_abs_n"));
        assert!(u > 0.0 && u <= 100.0, "{u}");
    }
    // Without the baseline there is no reduction column.
    let rows = run_sweep(&base, &[point], 1, false, &|_, _| {});
    assert!(cell(&rows[0], "p0_sd_reduction_pct").is_none());
}

#[test]
fn the_command_line_writes_the_table_and_exits_1_if_a_point_failed() {
    let dir = temp_dir("sweep-cli");
    std::fs::write(
        dir.join("base.json"),
        serde_json::to_string(&small_scenario()).unwrap(),
    )
    .unwrap();
    let sweep = dir.join("sweep.toml");
    std::fs::write(
        &sweep,
        "base = \"base.json\"\nworkers = 2\n[[axis]]\nkey = \"speed_kmh\"\nvalues = [250, 900]\n",
    )
    .unwrap();
    let csv = dir.join("table.csv");
    let out = Command::new(env!("CARGO_BIN_EXE_dpcs"))
        .args(["sweep", sweep.to_str().unwrap(), "--json", "--csv"])
        .arg(&csv)
        .output()
        .unwrap();
    assert_eq!(out.status.code(), Some(1), "{out:?}");
    assert!(String::from_utf8_lossy(&out.stderr).contains("1 of 2 points failed"));
    let rows: Vec<Value> = serde_json::from_slice(&out.stdout).unwrap();
    assert_eq!(rows.len(), 2);
    assert_eq!(rows[0]["ok"], json!(true));
    assert_eq!(rows[1]["error_field"], json!("speed_kmh"));
    assert_eq!(std::fs::read_to_string(&csv).unwrap().lines().count(), 3);

    // A bad sweep file: exit 2, naming the key.
    std::fs::write(&sweep, "[[axis]]\nkey = \"speed_kmh\"\nvalus = [1]\n").unwrap();
    let out = Command::new(env!("CARGO_BIN_EXE_dpcs"))
        .args(["sweep", sweep.to_str().unwrap()])
        .output()
        .unwrap();
    assert_eq!(out.status.code(), Some(2), "{out:?}");
    assert!(String::from_utf8_lossy(&out.stderr).contains("valus"));
    std::fs::remove_dir_all(&dir).unwrap();
}

#[test]
fn the_example_sweep_file_reads_and_every_point_is_a_valid_scenario() {
    let path =
        std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join("examples/sweeps/speed_delay.toml");
    let sweep = SweepFile::from_file(&path).unwrap();
    let base = sweep.base_scenario(path.parent().unwrap()).unwrap();
    assert!(base.control.is_some());
    let points = sweep.points().unwrap();
    assert_eq!(points.len(), 6);
    for p in &points {
        with_fields(&base, p).unwrap().check().unwrap();
    }
}
