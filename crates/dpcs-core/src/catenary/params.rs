//! Catenary parameters: layout, wires, droppers, supports, damping and mesh settings, with their
//! validation. The presets live in `catenary::presets`.
//!
//! Every length is in metres measured along the track (`x`) or vertically (`z`, up positive);
//! forces in newtons, masses in kilograms, linear densities in kg/m (per unstretched length).

use serde::{Deserialize, Serialize};

use crate::error::{require_finite, require_non_negative, require_positive, ConfigError};

/// Gravitational acceleration used by the statics [m/s²].
pub const GRAVITY: f64 = 9.81;

/// A wire's section and installation tension.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct WireParams {
    /// Linear density per unstretched length [kg/m]; > 0.
    pub density: f64,
    /// Tension set by the balance weights (the horizontal tension at equilibrium) \[N\]; > 0.
    pub tension: f64,
    /// Axial stiffness EA \[N\]; > 0.
    pub ea: f64,
    /// Bending stiffness EI [N·m²]; ≥ 0.
    pub ei: f64,
}

/// A stitch wire hanging from the messenger symmetrically about each interior support.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct StitchParams {
    /// Section and tension; the tension must stay below the messenger's (the messenger between
    /// the stitch clamps carries the difference).
    pub wire: WireParams,
    /// Total length along the track, centred on the support \[m\]; in (0, span length).
    pub length: f64,
}

/// How stiff a taut dropper is.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case", deny_unknown_fields)]
pub enum DropperStiffness {
    /// The same spring for every dropper [N/m] (the EN 50318 convention).
    Spring(f64),
    /// Axial stiffness EA \[N\]: each dropper's spring is EA / (its unstretched length).
    Axial(f64),
}

impl DropperStiffness {
    /// Spring constant [N/m] of a taut dropper of unstretched length `length`.
    pub fn spring(&self, length: f64) -> f64 {
        match *self {
            Self::Spring(k) => k,
            Self::Axial(ea) => ea / length,
        }
    }
}

/// The droppers of one span (every span has the same layout, scaled to its length when the
/// spans differ: see [`CatenaryParams::span_lengths`]; or each span its own list:
/// [`CatenaryParams::span_droppers`]).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct DropperParams {
    /// Positions from the span's left support \[m\], strictly increasing, inside (0, span length).
    /// Droppers within half a stitch length of an interior support hang from its stitch wire.
    pub positions: Vec<f64>,
    /// Linear density [kg/m]; ≥ 0. Half of each dropper's mass is lumped at each clamp.
    pub density: f64,
    /// Stiffness when taut; a dropper carries no compression.
    pub stiffness: DropperStiffness,
    /// Clamp mass on the messenger (or stitch) wire \[kg\]; ≥ 0.
    pub clamp_mass_upper: f64,
    /// Clamp mass on the contact wire \[kg\]; ≥ 0.
    pub clamp_mass_lower: f64,
}

/// The steady (registration) arm at each support: a lumped mass on the contact wire.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct SteadyArmParams {
    /// Mass lumped at the contact wire \[kg\]; ≥ 0.
    pub mass: f64,
    /// Optional vertical spring to ground [N/m]; > 0 when present. It is installed at the
    /// equilibrium height, so it carries no static load and acts only in the dynamics.
    pub stiffness: Option<f64>,
}

/// Rayleigh damping `C = α M + β K`.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct RayleighParams {
    /// Mass-proportional coefficient α [1/s]; ≥ 0.
    pub alpha: f64,
    /// Stiffness-proportional coefficient β \[s\]; ≥ 0.
    pub beta: f64,
}

/// Finite-element mesh settings.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct MeshParams {
    /// Largest element length \[m\]; in (0, span length]. Each interval between layout points
    /// (supports, droppers, stitch clamps) is divided into the fewest equal elements no longer
    /// than this.
    pub element_length: f64,
}

impl Default for MeshParams {
    fn default() -> Self {
        Self {
            element_length: 0.5,
        }
    }
}

/// Largest standard deviation of the dropper height errors \[m\] (a line this irregular is far
/// outside any installation tolerance; beyond it shape-finding is not meaningful).
pub const MAX_HEIGHT_ERROR_STD: f64 = 0.05;

/// Random errors of the contact-wire height at the droppers (installation tolerances): each
/// dropper's design height gets an independent Gaussian error of standard deviation `std_m`,
/// drawn from `seed` in dropper order (span by span, along the track). Shape-finding then cuts
/// the dropper lengths that put the contact wire at the erroneous heights, so the error is a
/// dropper-length error seen as a height error.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct HeightErrors {
    /// Standard deviation \[m\]; in [0, 0.05]; 0 gives the design heights exactly.
    pub std_m: f64,
    /// Seed of the draws (the same seed, the same line).
    pub seed: u64,
}

/// A stitched (or simple) catenary of equal spans (or of the lengths `span_lengths` gives),
/// anchored at both ends with constant tension.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct CatenaryParams {
    /// Preset or user name, for reports.
    pub name: String,
    /// Span length (distance between supports) \[m\]; > 0.
    pub span_length: f64,
    /// Number of spans; ≥ 1. Supports sit at `x = k · span_length`, `k = 0..=n_spans` (at the
    /// running sums of `span_lengths` when given).
    pub n_spans: usize,
    /// Length of each span, first span first \[m\]: `n_spans` values, each > 0; `None` (the
    /// default, absent from the JSON) is `n_spans` spans of `span_length`. With unequal spans,
    /// `span_length` is the reference span: the dropper layout (`droppers.positions`) is written
    /// for it and span `k` has its droppers at `positions · span_lengths[k] / span_length`; the
    /// pre-sag `presag` at mid-span and the stitch-wire length are the same in every span.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub span_lengths: Option<Vec<f64>>,
    /// Height of the messenger above the contact wire at the supports \[m\]; > 0.
    pub encumbrance: f64,
    /// Contact-wire design height at the droppers (before pre-sag) \[m\]; > 0. It sets the datum
    /// only: the dynamics do not depend on it. The height at the steady arms is not imposed: it
    /// follows from the statics (a few millimetres below the neighbouring droppers' for the
    /// presets) and is reported in [`super::StaticReport::support_contact_heights`].
    pub contact_height: f64,
    /// Contact-wire pre-sag at mid-span \[m\]; ≥ 0 and < encumbrance. The design height at a
    /// dropper at `ξ` from the support of a span of length `L` is
    /// `contact_height − 4·presag·ξ(L − ξ)/L²`.
    pub presag: f64,
    /// Contact wire.
    pub contact_wire: WireParams,
    /// Messenger wire.
    pub messenger_wire: WireParams,
    /// Stitch wire at every interior support, or `None` for a simple catenary.
    pub stitch_wire: Option<StitchParams>,
    /// Dropper layout and properties.
    pub droppers: DropperParams,
    /// Steady arms.
    pub steady_arm: SteadyArmParams,
    /// Vertical spring of the messenger at the interior supports [N/m] (> 0), or `None` for a
    /// fixed support. Like the steady-arm spring it is installed at the equilibrium height. The
    /// wire ends (first and last support) are always held vertically.
    pub messenger_support_stiffness: Option<f64>,
    /// Rayleigh damping of the catenary.
    pub rayleigh: RayleighParams,
    /// Mesh settings.
    pub mesh: MeshParams,
    /// Random dropper height errors; `None` (the default, absent from the JSON): the design
    /// heights.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub height_errors: Option<HeightErrors>,
    /// Each span's own dropper positions, first span first \[m\]: `n_spans` lists, each from its
    /// span's left support, strictly increasing and inside (0, that span's length) (a catenary
    /// engineer's line table, e.g. a surveyed line). `None` (the default, absent from the JSON):
    /// every span has the layout `droppers.positions`, scaled to its length. The droppers'
    /// properties (`density`, `stiffness`, clamp masses) stay those of `droppers`.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub span_droppers: Option<Vec<Vec<f64>>>,
    /// Design contact-wire height deviation at each dropper \[m\], span by span, one list per span
    /// with one entry per dropper of that span (up positive, added to the pre-sag design height
    /// and to any `height_errors` draw; shape-finding cuts the dropper lengths that hold it).
    /// Each |offset| < `encumbrance`. `None` (the default, absent from the JSON): no offset.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub height_offsets: Option<Vec<Vec<f64>>>,
}

fn require_wire(path: &str, w: &WireParams) -> Result<(), ConfigError> {
    require_positive(&format!("{path}.density"), w.density)?;
    require_positive(&format!("{path}.tension"), w.tension)?;
    require_positive(&format!("{path}.ea"), w.ea)?;
    require_non_negative(&format!("{path}.ei"), w.ei)
}

/// Most elements one wire of a model may have: 5·10⁴ (25× the Wuhan–Guangzhou default of 20
/// spans at 0.5 m).
pub const MAX_WIRE_ELEMENTS: f64 = 5.0e4;

impl CatenaryParams {
    /// The middle `spans` spans `[x_a, x_b]` \[m\] (the first of them is span `(n_spans − spans)/2`,
    /// rounded down): the analysed section of a passage, the sampled stretch of a stiffness
    /// model. Errors name `field` when `spans` is not in `[1, n_spans]`.
    pub fn central_spans(&self, field: &str, spans: usize) -> Result<(f64, f64), ConfigError> {
        let n = self.n_spans;
        if spans == 0 || spans > n {
            return Err(ConfigError::out_of_range(
                field,
                spans as f64,
                format!("in [1, {n}] (spans of the catenary)"),
            ));
        }
        let first = (n - spans) / 2;
        match &self.span_lengths {
            // O(1) for equal spans: no station list of a line that may not have passed its
            // size check yet.
            None => {
                let l = self.span_length;
                Ok((first as f64 * l, (first + spans) as f64 * l))
            }
            Some(_) => {
                let supports = self.support_positions();
                Ok((supports[first], supports[first + spans]))
            }
        }
    }

    /// Whether every span has the reference length `span_length` (`span_lengths` absent, or
    /// every entry equal to it).
    pub fn has_equal_spans(&self) -> bool {
        self.span_lengths
            .as_ref()
            .is_none_or(|ls| ls.iter().all(|&l| l == self.span_length))
    }

    /// Length of span `k` \[m\] (`k < n_spans`).
    pub fn span_length_of(&self, k: usize) -> f64 {
        match &self.span_lengths {
            Some(ls) => ls[k],
            None => self.span_length,
        }
    }

    /// Stations of the `n_spans + 1` supports \[m\]: `k · span_length`, or the running sums of
    /// `span_lengths`.
    pub fn support_positions(&self) -> Vec<f64> {
        match &self.span_lengths {
            None => (0..=self.n_spans)
                .map(|k| k as f64 * self.span_length)
                .collect(),
            Some(ls) => std::iter::once(0.0)
                .chain(ls.iter().scan(0.0, |x, l| {
                    *x += l;
                    Some(*x)
                }))
                .collect(),
        }
    }

    /// Dropper positions from the left support of span `k` \[m\]: `span_droppers[k]` when given,
    /// else `droppers.positions` scaled by `span_lengths[k] / span_length` (unchanged for a
    /// span of the reference length).
    pub fn dropper_positions_in(&self, k: usize) -> Vec<f64> {
        if let Some(lists) = &self.span_droppers {
            return lists[k].clone();
        }
        let scale = self.span_length_of(k) / self.span_length;
        if scale == 1.0 {
            return self.droppers.positions.clone();
        }
        self.droppers.positions.iter().map(|d| d * scale).collect()
    }

    /// Number of droppers in span `k`.
    pub fn droppers_in(&self, k: usize) -> usize {
        match &self.span_droppers {
            Some(lists) => lists[k].len(),
            None => self.droppers.positions.len(),
        }
    }

    /// Number of droppers on the whole line.
    pub fn dropper_count(&self) -> usize {
        match &self.span_droppers {
            Some(lists) => lists.iter().map(Vec::len).sum(),
            None => self.n_spans * self.droppers.positions.len(),
        }
    }

    /// Whether every span has the same dropper layout as `droppers.positions` (no
    /// `span_droppers`) and the reference length: a line periodic in the span (height offsets
    /// and errors aside).
    pub fn is_span_periodic(&self) -> bool {
        self.has_equal_spans() && self.span_droppers.is_none()
    }

    /// The shortest span \[m\].
    pub fn shortest_span(&self) -> f64 {
        match &self.span_lengths {
            Some(ls) => ls.iter().copied().fold(f64::INFINITY, f64::min),
            None => self.span_length,
        }
    }

    /// Checks every field; errors name the field as `catenary.<path>`.
    pub fn validate(&self) -> Result<(), ConfigError> {
        require_positive("catenary.span_length", self.span_length)?;
        if self.n_spans == 0 {
            return Err(ConfigError::out_of_range("catenary.n_spans", 0.0, ">= 1"));
        }
        self.validate_span_lengths()?;
        // Every rule below that bounds a length by "the span" bounds it by the shortest one.
        let l = self.shortest_span();
        let shortest = if self.span_lengths.is_some() {
            "the shortest span"
        } else {
            "span_length"
        };
        require_positive("catenary.encumbrance", self.encumbrance)?;
        require_positive("catenary.contact_height", self.contact_height)?;
        require_non_negative("catenary.presag", self.presag)?;
        if self.presag >= self.encumbrance {
            return Err(ConfigError::out_of_range(
                "catenary.presag",
                self.presag,
                format!("< encumbrance ({} m)", self.encumbrance),
            ));
        }
        require_wire("catenary.contact_wire", &self.contact_wire)?;
        require_wire("catenary.messenger_wire", &self.messenger_wire)?;
        if let Some(s) = &self.stitch_wire {
            require_wire("catenary.stitch_wire.wire", &s.wire)?;
            if s.wire.tension >= self.messenger_wire.tension {
                return Err(ConfigError::out_of_range(
                    "catenary.stitch_wire.wire.tension",
                    s.wire.tension,
                    format!(
                        "< messenger tension ({} N): the messenger between the stitch clamps carries the difference",
                        self.messenger_wire.tension
                    ),
                ));
            }
            require_positive("catenary.stitch_wire.length", s.length)?;
            if s.length >= l {
                return Err(ConfigError::out_of_range(
                    "catenary.stitch_wire.length",
                    s.length,
                    format!("< {shortest} ({l} m)"),
                ));
            }
        }
        self.validate_droppers()?;
        self.validate_span_droppers()?;
        self.validate_height_offsets()?;
        require_non_negative("catenary.steady_arm.mass", self.steady_arm.mass)?;
        if let Some(k) = self.steady_arm.stiffness {
            require_positive("catenary.steady_arm.stiffness", k)?;
        }
        if let Some(k) = self.messenger_support_stiffness {
            require_positive("catenary.messenger_support_stiffness", k)?;
        }
        if let Some(h) = &self.height_errors {
            require_non_negative("catenary.height_errors.std_m", h.std_m)?;
            if h.std_m > MAX_HEIGHT_ERROR_STD {
                return Err(ConfigError::out_of_range(
                    "catenary.height_errors.std_m",
                    h.std_m,
                    format!("<= {MAX_HEIGHT_ERROR_STD} m"),
                ));
            }
        }
        require_non_negative("catenary.rayleigh.alpha", self.rayleigh.alpha)?;
        require_non_negative("catenary.rayleigh.beta", self.rayleigh.beta)?;
        require_positive("catenary.mesh.element_length", self.mesh.element_length)?;
        if self.mesh.element_length > l {
            return Err(ConfigError::out_of_range(
                "catenary.mesh.element_length",
                self.mesh.element_length,
                format!("<= {shortest} ({l} m)"),
            ));
        }
        self.validate_mesh_size()
    }

    /// Length of the shortest contact-wire element the mesh of these parameters has \[m\] (the
    /// bound of the step size: [`crate::Model::build`] refuses `speed · dt` beyond it). Meaningful
    /// for parameters that pass [`validate`](Self::validate).
    pub fn shortest_element(&self) -> f64 {
        shortest_interval(self)
    }

    /// Elements along one wire: the layout points (supports, droppers, stitch clamps) cut the
    /// wire into intervals, each into the fewest equal elements no longer than the element
    /// length; at most one more element per interval than the length alone needs.
    pub fn wire_elements(&self) -> f64 {
        let stitch = if self.stitch_wire.is_some() { 2 } else { 0 };
        let intervals = (self.dropper_count() + self.n_spans * (1 + stitch)) as f64;
        self.total_length() / self.mesh.element_length + intervals
    }

    /// The model size against [`MAX_WIRE_ELEMENTS`]: a size guard (memory and build time grow
    /// with the element count), not an accuracy statement.
    fn validate_mesh_size(&self) -> Result<(), ConfigError> {
        let stitch = if self.stitch_wire.is_some() { 2 } else { 0 };
        // The most layout intervals any span has (n_spans may be huge here: with span_droppers
        // its list count has been checked against n_spans already).
        let most_droppers = match &self.span_droppers {
            Some(lists) => lists.iter().map(Vec::len).max().unwrap_or(0),
            None => self.droppers.positions.len(),
        };
        let per_span = (most_droppers + 1 + stitch) as f64;
        let max_spans = (MAX_WIRE_ELEMENTS / (per_span + 1.0)).floor();
        if self.n_spans as f64 > max_spans {
            return Err(ConfigError::out_of_range(
                "catenary.n_spans",
                self.n_spans as f64,
                format!(
                    "<= {max_spans}: at most {MAX_WIRE_ELEMENTS:e} elements along a wire, and each span has {per_span} layout intervals"
                ),
            ));
        }
        if self.wire_elements() > MAX_WIRE_ELEMENTS {
            let intervals = self.wire_elements() - self.total_length() / self.mesh.element_length;
            let h_min = self.total_length() / (MAX_WIRE_ELEMENTS - intervals);
            return Err(ConfigError::out_of_range(
                "catenary.mesh.element_length",
                self.mesh.element_length,
                format!(
                    ">= {h_min:.4e} m: at most {MAX_WIRE_ELEMENTS:e} elements along the {} m wire",
                    self.total_length()
                ),
            ));
        }
        Ok(())
    }

    fn validate_span_lengths(&self) -> Result<(), ConfigError> {
        let Some(ls) = &self.span_lengths else {
            return Ok(());
        };
        if ls.len() != self.n_spans {
            return Err(ConfigError::invalid(
                "catenary.span_lengths",
                format!(
                    "{} lengths given for n_spans = {}: one per span",
                    ls.len(),
                    self.n_spans
                ),
            ));
        }
        for (k, &l) in ls.iter().enumerate() {
            require_positive(&format!("catenary.span_lengths[{k}]"), l)?;
        }
        Ok(())
    }

    fn validate_droppers(&self) -> Result<(), ConfigError> {
        let d = &self.droppers;
        let l = self.span_length;
        if d.positions.is_empty() {
            return Err(ConfigError::invalid(
                "catenary.droppers.positions",
                "a span needs at least one dropper",
            ));
        }
        for (i, &p) in d.positions.iter().enumerate() {
            let field = format!("catenary.droppers.positions[{i}]");
            require_finite(&field, p)?;
            if !(p > 0.0 && p < l) {
                return Err(ConfigError::out_of_range(
                    field,
                    p,
                    format!("in (0, span_length = {l} m): inside its span"),
                ));
            }
            if i > 0 && p <= d.positions[i - 1] {
                return Err(ConfigError::invalid(
                    field,
                    format!(
                        "positions must be strictly increasing ({p} m follows {} m)",
                        d.positions[i - 1]
                    ),
                ));
            }
        }
        if let Some(s) = &self.stitch_wire {
            let half = 0.5 * s.length;
            // Equal spans share one layout: check it once (n_spans may be huge here, before
            // the mesh-size check); with span_lengths, one per entry given.
            let distinct = if self.span_droppers.is_some() {
                // Checked per span in validate_span_droppers.
                0
            } else {
                self.span_lengths.as_ref().map_or(1, Vec::len)
            };
            for k in 0..distinct {
                let lk = self.span_length_of(k);
                for (i, &p) in self.dropper_positions_in(k).iter().enumerate() {
                    if (p - half).abs() < 1e-6 || (lk - p - half).abs() < 1e-6 {
                        let place = if self.has_equal_spans() {
                            String::new()
                        } else {
                            format!(" in span {k} (scaled to {lk} m)")
                        };
                        return Err(ConfigError::invalid(
                            format!("catenary.droppers.positions[{i}]"),
                            format!(
                                "a dropper at {p} m{place} coincides with a stitch-wire clamp ({half} m from a support); move it onto the stitch or the messenger"
                            ),
                        ));
                    }
                }
            }
        }
        require_non_negative("catenary.droppers.density", d.density)?;
        match d.stiffness {
            DropperStiffness::Spring(k) => {
                require_positive("catenary.droppers.stiffness.spring", k)?
            }
            DropperStiffness::Axial(ea) => {
                require_positive("catenary.droppers.stiffness.axial", ea)?
            }
        }
        require_non_negative("catenary.droppers.clamp_mass_upper", d.clamp_mass_upper)?;
        require_non_negative("catenary.droppers.clamp_mass_lower", d.clamp_mass_lower)
    }

    fn validate_span_droppers(&self) -> Result<(), ConfigError> {
        let Some(lists) = &self.span_droppers else {
            return Ok(());
        };
        if lists.len() != self.n_spans {
            return Err(ConfigError::invalid(
                "catenary.span_droppers",
                format!(
                    "{} dropper lists given for n_spans = {}: one per span",
                    lists.len(),
                    self.n_spans
                ),
            ));
        }
        let half_stitch = self.stitch_wire.map(|s| 0.5 * s.length);
        for (k, list) in lists.iter().enumerate() {
            let lk = self.span_length_of(k);
            if list.is_empty() {
                return Err(ConfigError::invalid(
                    format!("catenary.span_droppers[{k}]"),
                    "a span needs at least one dropper",
                ));
            }
            for (i, &p) in list.iter().enumerate() {
                let field = format!("catenary.span_droppers[{k}][{i}]");
                require_finite(&field, p)?;
                if !(p > 0.0 && p < lk) {
                    return Err(ConfigError::out_of_range(
                        field,
                        p,
                        format!("in (0, {lk} m): inside span {k}"),
                    ));
                }
                if i > 0 && p <= list[i - 1] {
                    return Err(ConfigError::invalid(
                        field,
                        format!(
                            "positions must be strictly increasing ({p} m follows {} m)",
                            list[i - 1]
                        ),
                    ));
                }
                if let Some(half) = half_stitch {
                    if (p - half).abs() < 1e-6 || (lk - p - half).abs() < 1e-6 {
                        return Err(ConfigError::invalid(
                            field,
                            format!(
                                "a dropper at {p} m in span {k} coincides with a stitch-wire clamp ({half} m from a support); move it onto the stitch or the messenger"
                            ),
                        ));
                    }
                }
            }
        }
        Ok(())
    }

    fn validate_height_offsets(&self) -> Result<(), ConfigError> {
        let Some(lists) = &self.height_offsets else {
            return Ok(());
        };
        if lists.len() != self.n_spans {
            return Err(ConfigError::invalid(
                "catenary.height_offsets",
                format!(
                    "{} offset lists given for n_spans = {}: one per span",
                    lists.len(),
                    self.n_spans
                ),
            ));
        }
        for (k, list) in lists.iter().enumerate() {
            let n = self.droppers_in(k);
            if list.len() != n {
                return Err(ConfigError::invalid(
                    format!("catenary.height_offsets[{k}]"),
                    format!(
                        "{} offsets given for the {n} droppers of span {k}: one per dropper",
                        list.len()
                    ),
                ));
            }
            for (i, &o) in list.iter().enumerate() {
                let field = format!("catenary.height_offsets[{k}][{i}]");
                require_finite(&field, o)?;
                if o.abs() >= self.encumbrance {
                    return Err(ConfigError::out_of_range(
                        field,
                        o,
                        format!(
                            "|offset| < encumbrance ({} m): the contact wire stays below the messenger",
                            self.encumbrance
                        ),
                    ));
                }
            }
        }
        Ok(())
    }

    /// Design height of the contact wire at `xi` from the left support of a span of the
    /// reference length `span_length` \[m\] (parabolic pre-sag).
    pub fn design_height(&self, xi: f64) -> f64 {
        self.design_height_in_span(self.span_length, xi)
    }

    /// Design height of the contact wire at `xi` from the left support of a span of length `l`
    /// \[m\].
    pub fn design_height_in_span(&self, l: f64, xi: f64) -> f64 {
        self.contact_height - 4.0 * self.presag * xi * (l - xi) / (l * l)
    }

    /// The height error of every dropper \[m\], span by span in layout order (all 0 without
    /// `height_errors` or with `std_m = 0`).
    pub fn dropper_height_errors(&self) -> Vec<f64> {
        let n = self.dropper_count();
        match self.height_errors {
            Some(h) if h.std_m > 0.0 => {
                use rand::{Rng, SeedableRng};
                let mut rng = rand_chacha::ChaCha12Rng::seed_from_u64(h.seed);
                (0..n)
                    .map(|_| h.std_m * rng.sample::<f64, _>(rand_distr::StandardNormal))
                    .collect()
            }
            _ => vec![0.0; n],
        }
    }

    /// The design height offset of dropper `i` of span `k` \[m\] (0 without `height_offsets`).
    pub fn height_offset(&self, k: usize, i: usize) -> f64 {
        self.height_offsets.as_ref().map_or(0.0, |o| o[k][i])
    }

    /// Total model length \[m\].
    pub fn total_length(&self) -> f64 {
        match &self.span_lengths {
            Some(ls) => ls.iter().sum(),
            None => self.span_length * self.n_spans as f64,
        }
    }
}

/// Length of the shortest interval of the station grid: the shortest contact-wire element (the
/// contact wire has a node at every station) [m].
fn shortest_interval(p: &CatenaryParams) -> f64 {
    station_grid(p)
        .windows(2)
        .map(|w| w[1] - w[0])
        .fold(f64::INFINITY, f64::min)
}

/// Stations (sorted, merged within 1e-9 m) with the element cuts between them.
pub(crate) fn station_grid(p: &CatenaryParams) -> Vec<f64> {
    let supports = p.support_positions();
    let mut marks: Vec<f64> = supports.clone();
    for k in 0..p.n_spans {
        for d in p.dropper_positions_in(k) {
            marks.push(supports[k] + d);
        }
    }
    if let Some(s) = &p.stitch_wire {
        for &c in &supports[1..p.n_spans] {
            marks.push(c - 0.5 * s.length);
            marks.push(c + 0.5 * s.length);
        }
    }
    marks.sort_by(f64::total_cmp);
    marks.dedup_by(|a, b| (*a - *b).abs() < 1e-9);
    let mut grid = vec![marks[0]];
    for w in marks.windows(2) {
        let n = ((w[1] - w[0]) / p.mesh.element_length - 1e-9)
            .ceil()
            .max(1.0) as usize;
        for i in 1..=n {
            grid.push(w[0] + (w[1] - w[0]) * i as f64 / n as f64);
        }
    }
    grid
}
