//! A run's recorded series as CSV files (`dpcs run FILE --series DIR`), each finished or absent:
//!
//! - `pantographs.csv`: `time_s`, then per pantograph `i` (0 leads) `p{i}_x_m`,
//!   `p{i}_contact_force_n` (unfiltered), `p{i}_actuator_n`, and per stage `k` (0 = head)
//!   `p{i}_stage{k}_displacement_m`, `p{i}_stage{k}_velocity_m_s`;
//! - `supports.csv`: `time_s` (the field rate), then `support{s}_uplift_m` per support;
//! - `droppers.csv` (with `[output] droppers = true`): `time_s`, then `dropper{d}_force_n`;
//! - `positions.csv`: `kind,index,x_m` of every support and recorded dropper.
//!
//! Numbers are written in Rust's shortest round-trip form, so reading them back gives the
//! recorded `f64` exactly.

use std::fmt::Write as _;
use std::path::{Path, PathBuf};

use dpcs_core::SimResult;

/// Writes `bytes` beside `path` and renames it there: the file is finished or absent.
pub fn write_finished(path: &Path, bytes: &[u8]) -> std::io::Result<()> {
    let name = path
        .file_name()
        .map_or("file".into(), |n| n.to_string_lossy().into_owned());
    let tmp = path.with_file_name(format!(".{name}.{}.tmp", std::process::id()));
    let out = std::fs::write(&tmp, bytes).and_then(|()| std::fs::rename(&tmp, path));
    if out.is_err() {
        let _ = std::fs::remove_file(&tmp);
    }
    out
}

/// `v` in its shortest round-trip form: plain decimals in [1e-5, 1e16) (and 0), else with an
/// exponent (Rust's `Display` never uses one, so 1e-300 would take 300 digits).
fn number(out: &mut String, v: f64) {
    let a = v.abs();
    let _ = if a == 0.0 || (1e-5..1e16).contains(&a) || !a.is_finite() {
        write!(out, "{v}")
    } else {
        write!(out, "{v:e}")
    };
}

/// A table of a time column and equally long series.
fn table(time: &[f64], columns: &[(String, &[f64])]) -> String {
    let mut out = String::from("time_s");
    for (name, _) in columns {
        out.push(',');
        out.push_str(name);
    }
    out.push('\n');
    for (k, t) in time.iter().enumerate() {
        number(&mut out, *t);
        for (_, series) in columns {
            out.push(',');
            if let Some(v) = series.get(k) {
                number(&mut out, *v);
            }
        }
        out.push('\n');
    }
    out
}

/// The CSV files of `result` into `dir` (created if absent); `dropper_x[d]` is dropper `d`'s
/// position (needed only when droppers were recorded). Returns the files written.
pub fn write_series(
    dir: &Path,
    result: &SimResult,
    dropper_x: &[f64],
) -> std::io::Result<Vec<PathBuf>> {
    std::fs::create_dir_all(dir)?;
    let mut written = Vec::new();
    let mut put = |name: &str, text: String| -> std::io::Result<()> {
        let path = dir.join(name);
        write_finished(&path, text.as_bytes())?;
        written.push(path);
        Ok(())
    };

    let mut cols: Vec<(String, &[f64])> = Vec::new();
    for (i, p) in result.pantographs.iter().enumerate() {
        cols.push((format!("p{i}_x_m"), &p.x));
        cols.push((format!("p{i}_contact_force_n"), &p.contact_force));
        cols.push((format!("p{i}_actuator_n"), &p.actuator));
        for (k, (d, v)) in p.displacement.iter().zip(&p.velocity).enumerate() {
            cols.push((format!("p{i}_stage{k}_displacement_m"), d));
            cols.push((format!("p{i}_stage{k}_velocity_m_s"), v));
        }
    }
    put("pantographs.csv", table(&result.time, &cols))?;

    let mut positions = String::from("kind,index,x_m\n");
    if !result.support_uplift.is_empty() {
        let cols: Vec<(String, &[f64])> = result
            .support_uplift
            .iter()
            .enumerate()
            .map(|(s, u)| (format!("support{s}_uplift_m"), u.as_slice()))
            .collect();
        put("supports.csv", table(&result.field_time, &cols))?;
        for (s, x) in result.support_x.iter().enumerate() {
            let _ = writeln!(positions, "support,{s},{x}");
        }
    }
    if !result.dropper_force.is_empty() {
        let cols: Vec<(String, &[f64])> = result
            .dropper_force
            .iter()
            .enumerate()
            .map(|(d, f)| (format!("dropper{d}_force_n"), f.as_slice()))
            .collect();
        put("droppers.csv", table(&result.field_time, &cols))?;
        for (d, x) in dropper_x.iter().enumerate() {
            let _ = writeln!(positions, "dropper,{d},{x}");
        }
    }
    put("positions.csv", positions)?;
    Ok(written)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn table_writes_round_trip_numbers_and_pads_short_series() {
        let t = [0.0, 0.001, 0.002];
        let a = [0.1 + 0.2, -1e-300, 3.0];
        let b = [f64::MAX, 2.5];
        let text = table(&t, &[("a".into(), &a), ("b".into(), &b)]);
        let lines: Vec<&str> = text.lines().collect();
        assert_eq!(lines[0], "time_s,a,b");
        let row: Vec<f64> = lines[1].split(',').map(|c| c.parse().unwrap()).collect();
        assert_eq!(row, vec![0.0, 0.1 + 0.2, f64::MAX]);
        assert_eq!(
            lines[2].split(',').nth(1).unwrap().parse::<f64>().unwrap(),
            -1e-300
        );
        assert_eq!(lines[3], "0.002,3,");
    }
}
