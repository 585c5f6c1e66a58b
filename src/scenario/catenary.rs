//! The `[catenary]` section of a scenario: a preset with overrides of its most-varied values, or
//! a catenary of the user's own given whole — inline (`params = {…}`, a full
//! [`CatenaryParams`]) or in a file (`file = "line.json"` or `.toml`, the same document).
//! Over either, two CSV tables can give a real line's geometry (`docs/line-files.md`):
//! `line = "line.csv"` (one row per dropper: the spans and per-span dropper lists, optional
//! design height offsets; [`crate::scenario::line_file`]) and `height_profile = "profile.csv"` (a
//! measured height deviation added at the droppers; [`crate::scenario::height_profile`]).
//!
//! ```
//! use dpcs::scenario::Scenario;
//! let text = "[catenary]\nfile = \"line.json\"\nn_spans = 4\n";
//! let err = Scenario::from_toml_str(text).unwrap().catenary_params().unwrap_err();
//! assert_eq!(err.field(), "catenary.file");
//! assert!(err.to_string().contains("catenary.n_spans"));
//! ```

use std::path::{Path, PathBuf};

use dpcs_core::catenary::{CatenaryParams, HeightErrors};
use dpcs_core::ConfigError;
use serde::{Deserialize, Serialize};

use crate::scenario::presets::catenary_preset;

/// The preset of a `[catenary]` section that names none and gives no catenary of its own.
pub const DEFAULT_CATENARY_PRESET: &str = "wuhan_guangzhou";

/// Catenary: a preset and overrides, or a full parameter set (`params` or `file`).
///
/// `params` and `file` exclude each other and the preset keys (`preset` and the eight
/// overrides): a catenary of one's own is given whole. A section with neither is the preset
/// `preset` (default [`DEFAULT_CATENARY_PRESET`], filled in when the section is read).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(from = "RawCatenarySection")]
pub struct CatenarySection {
    /// Preset name: `wuhan_guangzhou` (default), `en50318_2002` or `benchmark_55m`
    /// (`dpcs presets` lists them with their provenance); none with `params` or `file`.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub preset: Option<String>,
    /// A full catenary of one's own (the fields of [`CatenaryParams`]); excludes `preset`, the
    /// overrides and `file`.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub params: Option<CatenaryParams>,
    /// A `.json` or `.toml` file holding a full [`CatenaryParams`]; a relative path is taken
    /// from the scenario file's directory (from the working directory for a scenario given as
    /// text). Excludes `preset`, the overrides and `params`.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub file: Option<PathBuf>,
    /// Number of spans; default: the preset's (20 / 10 / 10); ≥ 1.
    pub n_spans: Option<usize>,
    /// Largest finite-element length \[m\]; default: the preset's (0.5); in (0, span length].
    pub element_length_m: Option<f64>,
    /// Contact-wire tension \[N\]; default: the preset's (30 000 / 20 000 / 22 000); > 0.
    pub contact_tension_n: Option<f64>,
    /// Messenger-wire tension \[N\]; default: the preset's (21 000 / 16 000 / 16 000); > 0.
    pub messenger_tension_n: Option<f64>,
    /// Contact-wire pre-sag at mid-span \[m\]; default: the preset's; ≥ 0, < encumbrance.
    pub presag_m: Option<f64>,
    /// Rayleigh mass coefficient α [1/s]; default: the preset's (0.0125); ≥ 0.
    pub rayleigh_alpha: Option<f64>,
    /// Rayleigh stiffness coefficient β \[s\]; default: the preset's (1e-4); ≥ 0.
    pub rayleigh_beta: Option<f64>,
    /// Random contact-wire height errors at the droppers, `{ std_m, seed }` (std in [0, 0.05] m);
    /// default none (the design heights).
    #[serde(skip_serializing_if = "Option::is_none")]
    pub height_errors: Option<HeightErrors>,
    /// A CSV line table, one row per dropper (`span`, `span_length_m`, `dropper_x_m`, optional
    /// `height_offset_m`; [`crate::scenario::line_file`]), laid over the preset's or the given catenary's
    /// wire data: it replaces the layout (spans and droppers). A relative path is taken from
    /// the scenario file's directory. Excludes `n_spans`.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub line: Option<PathBuf>,
    /// A CSV contact-wire height profile (`x_m`, `z_m`; [`crate::scenario::height_profile`]),
    /// interpolated linearly to the droppers and added to their design height offsets (with a
    /// line file's and with `height_errors`). A relative path is taken from the scenario
    /// file's directory.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub height_profile: Option<PathBuf>,
}

impl Default for CatenarySection {
    fn default() -> Self {
        Self::preset(DEFAULT_CATENARY_PRESET)
    }
}

/// The section as written: every key optional, so a preset given next to `params` or `file`
/// can be told from the default one.
#[derive(Deserialize)]
#[serde(deny_unknown_fields)]
struct RawCatenarySection {
    preset: Option<String>,
    params: Option<CatenaryParams>,
    file: Option<PathBuf>,
    n_spans: Option<usize>,
    element_length_m: Option<f64>,
    contact_tension_n: Option<f64>,
    messenger_tension_n: Option<f64>,
    presag_m: Option<f64>,
    rayleigh_alpha: Option<f64>,
    rayleigh_beta: Option<f64>,
    height_errors: Option<HeightErrors>,
    line: Option<PathBuf>,
    height_profile: Option<PathBuf>,
}

impl From<RawCatenarySection> for CatenarySection {
    fn from(r: RawCatenarySection) -> Self {
        let own = r.params.is_some() || r.file.is_some();
        Self {
            preset: r
                .preset
                .or_else(|| (!own).then(|| DEFAULT_CATENARY_PRESET.to_string())),
            params: r.params,
            file: r.file,
            n_spans: r.n_spans,
            element_length_m: r.element_length_m,
            contact_tension_n: r.contact_tension_n,
            messenger_tension_n: r.messenger_tension_n,
            presag_m: r.presag_m,
            rayleigh_alpha: r.rayleigh_alpha,
            rayleigh_beta: r.rayleigh_beta,
            height_errors: r.height_errors,
            line: r.line,
            height_profile: r.height_profile,
        }
    }
}

impl CatenarySection {
    /// The preset `name` without overrides.
    pub fn preset(name: &str) -> Self {
        Self {
            preset: Some(name.to_string()),
            ..Self::own(None, None)
        }
    }

    /// A catenary of one's own given inline.
    pub fn with_params(params: CatenaryParams) -> Self {
        Self::own(Some(params), None)
    }

    /// A catenary of one's own read from `file` (`.json` or `.toml`).
    pub fn with_file(file: impl Into<PathBuf>) -> Self {
        Self::own(None, Some(file.into()))
    }

    fn own(params: Option<CatenaryParams>, file: Option<PathBuf>) -> Self {
        Self {
            preset: None,
            params,
            file,
            n_spans: None,
            element_length_m: None,
            contact_tension_n: None,
            messenger_tension_n: None,
            presag_m: None,
            rayleigh_alpha: None,
            rayleigh_beta: None,
            height_errors: None,
            line: None,
            height_profile: None,
        }
    }

    /// The preset keys this section sets (`catenary.preset` and the overrides given).
    fn preset_keys(&self) -> Vec<&'static str> {
        [
            ("catenary.preset", self.preset.is_some()),
            ("catenary.n_spans", self.n_spans.is_some()),
            ("catenary.element_length_m", self.element_length_m.is_some()),
            (
                "catenary.contact_tension_n",
                self.contact_tension_n.is_some(),
            ),
            (
                "catenary.messenger_tension_n",
                self.messenger_tension_n.is_some(),
            ),
            ("catenary.presag_m", self.presag_m.is_some()),
            ("catenary.rayleigh_alpha", self.rayleigh_alpha.is_some()),
            ("catenary.rayleigh_beta", self.rayleigh_beta.is_some()),
            ("catenary.height_errors", self.height_errors.is_some()),
        ]
        .into_iter()
        .filter_map(|(k, given)| given.then_some(k))
        .collect()
    }

    /// The catenary parameters (not yet validated): the file's, the inline ones, or the preset
    /// with the overrides applied. Errors: `params` and `file` both given, either of them next
    /// to a preset key (naming the keys), an unreadable or malformed file.
    pub fn resolve(&self) -> Result<CatenaryParams, ConfigError> {
        let own_key = match (&self.params, &self.file) {
            (Some(_), Some(_)) => {
                return Err(ConfigError::invalid(
                    "catenary.params",
                    "give catenary.params or catenary.file, not both",
                ))
            }
            (Some(_), None) => Some("catenary.params"),
            (None, Some(_)) => Some("catenary.file"),
            (None, None) => None,
        };
        if let Some(key) = own_key {
            let clash = self.preset_keys();
            if !clash.is_empty() {
                return Err(ConfigError::invalid(
                    key,
                    format!(
                        "cannot be combined with {}: a catenary of one's own is given whole (set those values inside it)",
                        clash.join(", ")
                    ),
                ));
            }
        }
        if self.line.is_some() && self.n_spans.is_some() {
            return Err(ConfigError::invalid(
                "catenary.line",
                "cannot be combined with catenary.n_spans: the line file gives the spans",
            ));
        }
        let mut p = self.wire_data()?;
        if let Some(f) = &self.line {
            crate::scenario::line_file::apply_line_file(&mut p, f)?;
        }
        if let Some(f) = &self.height_profile {
            crate::scenario::height_profile::apply_height_profile(&mut p, f)?;
        }
        Ok(p)
    }

    /// The parameters before a line file and a height profile: the file's, the inline ones,
    /// or the preset with the overrides applied.
    fn wire_data(&self) -> Result<CatenaryParams, ConfigError> {
        if let Some(p) = &self.params {
            return Ok(p.clone());
        }
        if let Some(f) = &self.file {
            return read_params_file(f);
        }
        let mut p = catenary_preset(self.preset.as_deref().unwrap_or(DEFAULT_CATENARY_PRESET))?;
        if let Some(n) = self.n_spans {
            p.n_spans = n;
        }
        if let Some(h) = self.element_length_m {
            p.mesh.element_length = h;
        }
        if let Some(t) = self.contact_tension_n {
            p.contact_wire.tension = t;
        }
        if let Some(t) = self.messenger_tension_n {
            p.messenger_wire.tension = t;
        }
        if let Some(s) = self.presag_m {
            p.presag = s;
        }
        if let Some(a) = self.rayleigh_alpha {
            p.rayleigh.alpha = a;
        }
        if let Some(b) = self.rayleigh_beta {
            p.rayleigh.beta = b;
        }
        if let Some(h) = self.height_errors {
            p.height_errors = Some(h);
        }
        Ok(p)
    }

    /// Renames a catenary-parameter field (`catenary.<path>`, as [`CatenaryParams::validate`]
    /// and the shape-finding name them) to the scenario key the user wrote: the override for a
    /// preset (`catenary.contact_tension_n`), `catenary.params.<path>` or `catenary.file.<path>`
    /// for a catenary of one's own. With a line file, the layout's fields (spans, dropper
    /// positions, offsets — a dropper shape-finding cannot hold names its station and span in
    /// the message) become `catenary.line`; with a height profile alone, the offsets become
    /// `catenary.height_profile`.
    pub fn scenario_field(&self, e: ConfigError) -> ConfigError {
        let from_line = |f: &str| {
            [
                "droppers.positions",
                "span_droppers",
                "height_offsets",
                "span_lengths",
            ]
            .iter()
            .any(|k| f.starts_with(k))
                || f == "span_length"
                || f == "n_spans"
        };
        let moved = e.field().strip_prefix("catenary.").and_then(|f| {
            if self.line.is_some() && from_line(f) {
                Some("catenary.line")
            } else if self.height_profile.is_some() && f.starts_with("height_offsets") {
                Some("catenary.height_profile")
            } else {
                None
            }
        });
        if let Some(key) = moved {
            return e.map_field(|_| key.to_string());
        }
        let own = if self.params.is_some() {
            Some("params")
        } else if self.file.is_some() {
            Some("file")
        } else {
            None
        };
        e.map_field(|field| {
            let f = field.strip_prefix("catenary.").unwrap_or(field);
            if let Some(own) = own {
                return format!("catenary.{own}.{f}");
            }
            let key = match f {
                "mesh.element_length" => "element_length_m",
                "contact_wire.tension" => "contact_tension_n",
                "messenger_wire.tension" => "messenger_tension_n",
                "presag" => "presag_m",
                "rayleigh.alpha" => "rayleigh_alpha",
                "rayleigh.beta" => "rayleigh_beta",
                other => other,
            };
            format!("catenary.{key}")
        })
    }

    /// Takes a relative `file`, `line` and `height_profile` from `dir` (the scenario file's
    /// directory).
    pub(crate) fn resolve_file_against(&mut self, dir: &Path) {
        for f in [&mut self.file, &mut self.line, &mut self.height_profile]
            .into_iter()
            .flatten()
        {
            if f.is_relative() {
                *f = dir.join(&*f);
            }
        }
    }
}

/// Reads a full [`CatenaryParams`] from a `.json` or `.toml` file; errors name `catenary.file`,
/// the path and, for a malformed document, the line and column.
fn read_params_file(path: &Path) -> Result<CatenaryParams, ConfigError> {
    let bad = |reason: String| ConfigError::invalid("catenary.file", reason);
    let text = std::fs::read_to_string(path)
        .map_err(|e| bad(format!("cannot read {}: {e}", path.display())))?;
    match path.extension().and_then(|e| e.to_str()) {
        Some("json") => serde_json::from_str(&text).map_err(|e| {
            bad(format!(
                "{}: line {}, column {}: {}",
                path.display(),
                e.line(),
                e.column(),
                strip_position(&e.to_string())
            ))
        }),
        Some("toml") => toml::from_str(&text).map_err(|e| {
            let (line, column) = e.span().map_or((0, 0), |s| {
                crate::scenario::text_position::line_column(&text, s.start)
            });
            bad(format!(
                "{}: line {line}, column {column}: {}",
                path.display(),
                e.message()
            ))
        }),
        _ => Err(bad(format!(
            "{}: unknown catenary file format (expected a .json or .toml file)",
            path.display()
        ))),
    }
}

/// A serde_json message without the " at line L column C" it appends.
fn strip_position(message: &str) -> &str {
    message.rsplit_once(" at line ").map_or(message, |(m, _)| m)
}
