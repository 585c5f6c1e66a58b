//! Numeric CSV input tables (a line file, a height profile, a measured force trace) and the
//! linear interpolation of the curves read from them: a header
//! naming the columns, then one row of numbers per line; `#` starts a comment line, cells are
//! trimmed. Every error is a [`ConfigError`] naming the scenario key (`field`), and in its
//! message the file, the 1-based data row (with its line in the file), the column and what is
//! wrong, e.g. `catenary.line is invalid: line.csv: row 4 (line 5), column dropper_x_m: 52 is
//! outside span 1 (0, 50) m`.

use std::path::{Path, PathBuf};

use dpcs_core::ConfigError;

/// A table read from a CSV file: its columns and rows of cells (not yet numbers).
#[derive(Debug, Clone)]
pub struct CsvTable {
    field: String,
    path: PathBuf,
    columns: Vec<String>,
    rows: Vec<(u64, csv::StringRecord)>,
}

/// Where a cell sits: the 1-based data row and the column's name.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct Cell<'a> {
    /// 1-based data row (the header is not a row).
    pub row: usize,
    /// Column name.
    pub column: &'a str,
}

impl CsvTable {
    /// Reads `path`; the header must hold every column of `required` and may hold those of
    /// `optional`, nothing else, each once; at least one data row. Errors name `field`.
    pub fn read(
        field: &str,
        path: &Path,
        required: &[&str],
        optional: &[&str],
    ) -> Result<Self, ConfigError> {
        let bad =
            |reason: String| ConfigError::invalid(field, format!("{}: {reason}", path.display()));
        let mut reader = csv::ReaderBuilder::new()
            .has_headers(true)
            .trim(csv::Trim::All)
            .comment(Some(b'#'))
            .from_path(path)
            .map_err(|e| bad(format!("cannot read: {e}")))?;
        let header = reader
            .headers()
            .map_err(|e| bad(format!("header: {}", reason_of(&e))))?
            .clone();
        let columns: Vec<String> = header.iter().map(str::to_string).collect();
        for (i, c) in columns.iter().enumerate() {
            if !required.contains(&c.as_str()) && !optional.contains(&c.as_str()) {
                return Err(bad(format!(
                    "header: unknown column '{c}' (columns: {}{}{})",
                    required.join(", "),
                    if optional.is_empty() {
                        ""
                    } else {
                        ", optional "
                    },
                    optional.join(", ")
                )));
            }
            if columns[..i].contains(c) {
                return Err(bad(format!("header: column '{c}' given twice")));
            }
        }
        for r in required {
            if !columns.iter().any(|c| c == r) {
                return Err(bad(format!("header: missing column '{r}'")));
            }
        }
        let mut rows = Vec::new();
        for (i, rec) in reader.records().enumerate() {
            let rec = rec.map_err(|e| {
                let line = e
                    .position()
                    .map_or(String::new(), |p| format!(" (line {})", p.line()));
                bad(format!("row {}{line}: {}", i + 1, reason_of(&e)))
            })?;
            let line = rec.position().map_or(0, |p| p.line());
            rows.push((line, rec));
        }
        if rows.is_empty() {
            return Err(bad("no data row after the header".into()));
        }
        Ok(Self {
            field: field.to_string(),
            path: path.to_path_buf(),
            columns,
            rows,
        })
    }

    /// Number of data rows.
    pub fn len(&self) -> usize {
        self.rows.len()
    }

    /// Whether the table has no data row (never, once read).
    pub fn is_empty(&self) -> bool {
        self.rows.is_empty()
    }

    /// Whether the header has `column`.
    pub fn has(&self, column: &str) -> bool {
        self.columns.iter().any(|c| c == column)
    }

    /// The number in data row `row` (0-based here), `column`: `Ok(None)` when the header has no
    /// such column; an error when the cell is empty or not a finite number.
    pub fn number(&self, row: usize, column: &str) -> Result<Option<f64>, ConfigError> {
        let Some(j) = self.columns.iter().position(|c| c == column) else {
            return Ok(None);
        };
        let cell = Cell {
            row: row + 1,
            column,
        };
        let text = self.rows[row].1.get(j).unwrap_or("");
        if text.is_empty() {
            return Err(self.error(cell, "empty cell: a number is needed"));
        }
        match text.parse::<f64>() {
            Ok(v) if v.is_finite() => Ok(Some(v)),
            Ok(v) => Err(self.error(cell, format!("{v} is not finite"))),
            Err(_) => Err(self.error(cell, format!("'{text}' is not a number"))),
        }
    }

    /// The number in a column the header must have (checked by [`read`](Self::read)).
    pub fn required(&self, row: usize, column: &str) -> Result<f64, ConfigError> {
        self.number(row, column)?.ok_or_else(|| {
            self.error(
                Cell {
                    row: row + 1,
                    column,
                },
                "no such column",
            )
        })
    }

    /// Columns `x` and `y` as a sampled curve, `x` strictly increasing from row to row (`what`
    /// names its values in the error, e.g. "stations").
    pub fn increasing_pair(
        &self,
        x: &str,
        y: &str,
        what: &str,
    ) -> Result<(Vec<f64>, Vec<f64>), ConfigError> {
        let (mut xs, mut ys) = (
            Vec::with_capacity(self.len()),
            Vec::with_capacity(self.len()),
        );
        for r in 0..self.len() {
            let v = self.required(r, x)?;
            if let Some(&prev) = xs.last() {
                if v <= prev {
                    return Err(self.error(
                        Cell {
                            row: r + 1,
                            column: x,
                        },
                        format!("{v} does not follow {prev} m: {what} are strictly increasing"),
                    ));
                }
            }
            xs.push(v);
            ys.push(self.required(r, y)?);
        }
        Ok((xs, ys))
    }

    /// An error at `cell`, naming the file, the row (and its line) and the column.
    pub fn error(&self, cell: Cell<'_>, reason: impl std::fmt::Display) -> ConfigError {
        let line = self
            .rows
            .get(cell.row.wrapping_sub(1))
            .map_or(String::new(), |(l, _)| format!(" (line {l})"));
        ConfigError::invalid(
            &self.field,
            format!(
                "{}: row {}{line}, column {}: {reason}",
                self.path.display(),
                cell.row,
                cell.column
            ),
        )
    }
}

/// The curve `(xs, ys)` (`xs` strictly increasing) at `x` by linear interpolation; `None`
/// outside `[xs[0], xs[last]]` (nothing is extrapolated) or for an empty curve.
pub fn interpolate(xs: &[f64], ys: &[f64], x: f64) -> Option<f64> {
    let (&a, &b) = (xs.first()?, xs.last()?);
    if !(a..=b).contains(&x) {
        return None;
    }
    let i = xs.partition_point(|&s| s <= x);
    if i == xs.len() {
        return ys.last().copied();
    }
    let (x0, x1, y0, y1) = (xs[i - 1], xs[i], ys[i - 1], ys[i]);
    Some(y0 + (y1 - y0) * (x - x0) / (x1 - x0))
}

/// A csv error's reason without the position the crate prefixes (the caller names the row).
fn reason_of(e: &csv::Error) -> String {
    match e.kind() {
        csv::ErrorKind::UnequalLengths {
            expected_len, len, ..
        } => format!("{len} cells where the header has {expected_len} columns"),
        csv::ErrorKind::Utf8 { err, .. } => format!("not UTF-8 text (field {})", err.field() + 1),
        _ => e.to_string(),
    }
}
