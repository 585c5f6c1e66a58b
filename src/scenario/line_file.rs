//! A catenary engineer's line table (`[catenary] line = "line.csv"`): the geometry of a line,
//! one row per dropper, laid over the wire data of a preset (or of `params` / `file`).
//!
//! Columns (header names; any order):
//!
//! | column | meaning |
//! |---|---|
//! | `span` | span number, 1-based; rows of a span are together and spans follow 1, 2, 3, … |
//! | `span_length_m` | the span's length \[m\], > 0, the same on every row of the span |
//! | `dropper_x_m` | the dropper's distance from the span's first support \[m\], inside (0, span length), strictly increasing inside the span |
//! | `height_offset_m` | optional: the design contact-wire height deviation at the dropper \[m\] (up positive, added to the pre-sag design height), \|offset\| < encumbrance; default 0 |
//!
//! The table replaces the parameters' layout: `n_spans`, `span_length` (the first span's),
//! `span_lengths` (only when the spans differ), `droppers.positions` (the first span's list, the
//! reference layout), `span_droppers` and `height_offsets` (only with the optional column).

use std::path::Path;

use dpcs_core::catenary::CatenaryParams;
use dpcs_core::ConfigError;

use crate::scenario::csv_table::{Cell, CsvTable};

/// The scenario key every line-file error names.
pub const LINE_FIELD: &str = "catenary.line";

/// The layout a line file gives: per span its length, its dropper positions and (with the
/// optional column) their height offsets.
#[derive(Debug, Clone, PartialEq)]
pub struct LineTable {
    /// Length of each span \[m\].
    pub span_lengths: Vec<f64>,
    /// Dropper positions of each span from its first support \[m\].
    pub droppers: Vec<Vec<f64>>,
    /// Design height offsets at the droppers \[m\], when the file has `height_offset_m`.
    pub height_offsets: Option<Vec<Vec<f64>>>,
}

impl LineTable {
    /// Reads and checks a line file. `stitch_half` (half the stitch-wire length \[m\], if the
    /// catenary has one) and `encumbrance` \[m\] bound the droppers and the offsets; every error
    /// names the file, the row and the column.
    pub fn read(
        path: &Path,
        stitch_half: Option<f64>,
        encumbrance: f64,
    ) -> Result<Self, ConfigError> {
        let t = CsvTable::read(
            LINE_FIELD,
            path,
            &["span", "span_length_m", "dropper_x_m"],
            &["height_offset_m"],
        )?;
        let with_offsets = t.has("height_offset_m");
        let mut line = Self {
            span_lengths: Vec::new(),
            droppers: Vec::new(),
            height_offsets: with_offsets.then(Vec::new),
        };
        // The row where the current span's length was first given.
        let mut span_first_row = 0;
        for r in 0..t.len() {
            let at = |column| Cell { row: r + 1, column };
            let span = t.required(r, "span")?;
            let expected = line.span_lengths.len();
            let new_span = if span == expected as f64 {
                false
            } else if span == (expected + 1) as f64 {
                true
            } else {
                let reason = if expected == 0 {
                    format!("{span}: the first span is 1")
                } else {
                    format!(
                        "{span} after span {expected}: spans are whole numbers in order, the rows of a span together (next is {expected} or {})",
                        expected + 1
                    )
                };
                return Err(t.error(at("span"), reason));
            };
            let length = t.required(r, "span_length_m")?;
            if new_span {
                if length <= 0.0 {
                    return Err(t.error(at("span_length_m"), format!("{length}: must be > 0")));
                }
                line.span_lengths.push(length);
                line.droppers.push(Vec::new());
                if let Some(o) = &mut line.height_offsets {
                    o.push(Vec::new());
                }
                span_first_row = r + 1;
            } else {
                let given = line.span_lengths[expected - 1];
                if length != given {
                    return Err(t.error(
                        at("span_length_m"),
                        format!(
                            "{length} differs from span {expected}'s length {given} m (row {span_first_row}): one length per span"
                        ),
                    ));
                }
            }
            let k = line.span_lengths.len() - 1;
            let x = t.required(r, "dropper_x_m")?;
            if !(x > 0.0 && x < length) {
                return Err(t.error(
                    at("dropper_x_m"),
                    format!("{x} is outside span {} (0, {length}) m", k + 1),
                ));
            }
            if let Some(&prev) = line.droppers[k].last() {
                if x <= prev {
                    return Err(t.error(
                        at("dropper_x_m"),
                        format!(
                            "{x} does not follow {prev} m: positions inside a span are strictly increasing"
                        ),
                    ));
                }
            }
            if let Some(half) = stitch_half {
                if (x - half).abs() < 1e-6 || (length - x - half).abs() < 1e-6 {
                    return Err(t.error(
                        at("dropper_x_m"),
                        format!(
                            "{x} coincides with a stitch-wire clamp ({half} m from a support); move it onto the stitch or the messenger"
                        ),
                    ));
                }
            }
            line.droppers[k].push(x);
            if let Some(o) = &mut line.height_offsets {
                let dz = t.required(r, "height_offset_m")?;
                if dz.abs() >= encumbrance {
                    return Err(t.error(
                        at("height_offset_m"),
                        format!(
                            "{dz}: |offset| must be < the encumbrance ({encumbrance} m): the contact wire stays below the messenger"
                        ),
                    ));
                }
                o[k].push(dz);
            }
        }
        Ok(line)
    }

    /// Lays the table over `p`: its spans, droppers and offsets replace `p`'s layout. Errors
    /// (naming [`LINE_FIELD`]) when `p` already has a per-span layout of its own.
    pub fn apply_to(self, p: &mut CatenaryParams) -> Result<(), ConfigError> {
        for (given, key) in [
            (p.span_lengths.is_some(), "span_lengths"),
            (p.span_droppers.is_some(), "span_droppers"),
            (p.height_offsets.is_some(), "height_offsets"),
        ] {
            if given {
                return Err(ConfigError::invalid(
                    LINE_FIELD,
                    format!(
                        "the catenary's parameters already give {key}: the line file gives the layout (remove one)"
                    ),
                ));
            }
        }
        let first = self.span_lengths[0];
        p.n_spans = self.span_lengths.len();
        p.span_length = first;
        p.span_lengths = if self.span_lengths.iter().all(|&l| l == first) {
            None
        } else {
            Some(self.span_lengths)
        };
        p.droppers.positions = self.droppers[0].clone();
        p.span_droppers = Some(self.droppers);
        p.height_offsets = self.height_offsets;
        Ok(())
    }
}

/// Reads the line file at `path` and lays it over `p` (see [`LineTable`]).
pub fn apply_line_file(p: &mut CatenaryParams, path: &Path) -> Result<(), ConfigError> {
    let stitch_half = p.stitch_wire.map(|s| 0.5 * s.length);
    LineTable::read(path, stitch_half, p.encumbrance)?.apply_to(p)
}
