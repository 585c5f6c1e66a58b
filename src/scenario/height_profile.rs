//! A measured contact-wire height profile (`[catenary] height_profile = "profile.csv"`): the
//! deviation of the contact wire from its design height along the line, columns `x_m` (station
//! from the line's first support \[m\], strictly increasing) and `z_m` (deviation \[m\], up
//! positive). It is interpolated linearly to every dropper's station and added to the
//! dropper's design height offset — after a line file's `height_offset_m`, before the random
//! `height_errors` (all three add). The profile must cover every dropper: nothing is
//! extrapolated.

use std::path::Path;

use dpcs_core::catenary::CatenaryParams;
use dpcs_core::ConfigError;

use crate::scenario::csv_table::{interpolate, CsvTable};

/// The scenario key every height-profile error names.
pub const PROFILE_FIELD: &str = "catenary.height_profile";

/// A height profile: stations and deviations.
#[derive(Debug, Clone, PartialEq)]
pub struct HeightProfile {
    /// Stations \[m\], strictly increasing.
    pub x: Vec<f64>,
    /// Height deviation at each station \[m\].
    pub z: Vec<f64>,
}

impl HeightProfile {
    /// Reads and checks a profile file; errors name the file, the row and the column.
    pub fn read(path: &Path) -> Result<Self, ConfigError> {
        let t = CsvTable::read(PROFILE_FIELD, path, &["x_m", "z_m"], &[])?;
        let (x, z) = t.increasing_pair("x_m", "z_m", "stations")?;
        Ok(Self { x, z })
    }

    /// The deviation at station `x` by linear interpolation, or `None` outside
    /// `[x_first, x_last]`.
    pub fn at(&self, x: f64) -> Option<f64> {
        interpolate(&self.x, &self.z, x)
    }

    /// Adds the profile at every dropper station of `p` to its height offsets (creating them,
    /// zero, when `p` has none). Errors name [`PROFILE_FIELD`] and the first dropper outside the
    /// profile. Parameters that fail [`CatenaryParams::validate`] are left as they are (their
    /// error comes from the validation).
    pub fn add_to(&self, p: &mut CatenaryParams) -> Result<(), ConfigError> {
        if p.validate().is_err() {
            // Parameters that do not hold together (a huge n_spans, offsets of the wrong
            // shape) get their own error, naming their key, when the scenario validates them;
            // laying a profile over them first would only allocate for or hide it.
            return Ok(());
        }
        let supports = p.support_positions();
        let mut offsets = match p.height_offsets.take() {
            Some(o) => o,
            None => (0..p.n_spans)
                .map(|k| vec![0.0; p.droppers_in(k)])
                .collect(),
        };
        for (k, span) in offsets.iter_mut().enumerate() {
            for (i, (o, d)) in span.iter_mut().zip(p.dropper_positions_in(k)).enumerate() {
                let x = supports[k] + d;
                let dz = self.at(x).ok_or_else(|| {
                    ConfigError::invalid(
                        PROFILE_FIELD,
                        format!(
                            "the profile covers [{}, {}] m; dropper {} of span {} at x = {x} m lies outside it (nothing is extrapolated)",
                            self.x[0],
                            self.x[self.x.len() - 1],
                            i + 1,
                            k + 1
                        ),
                    )
                })?;
                *o += dz;
            }
        }
        p.height_offsets = Some(offsets);
        Ok(())
    }
}

/// Reads the profile at `path` and adds it to `p`'s dropper height offsets.
pub fn apply_height_profile(p: &mut CatenaryParams, path: &Path) -> Result<(), ConfigError> {
    HeightProfile::read(path)?.add_to(p)
}
