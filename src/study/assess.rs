//! Assessment against user-set criteria (`dpcs assess FILE`): a base scenario run at a list of
//! speeds (and optionally of second-pantograph spacings), every pantograph's statistics over the
//! analysed section checked against the criteria the file gives, each check with its value,
//! limit, margin and verdict, and the uplift envelope at the section's supports.
//!
//! The criteria are the user's data: none is built in. `docs/assess.md` says where limits of
//! each kind come from (EN 50367, EN 50119, a project's own values) and how each is computed.
//!
//! An assessment file (TOML):
//!
//! ```toml
//! base = "default.toml"     # relative to this file; omitted: the default scenario
//! speeds_kmh = [250, 300, 350]
//! spacings_m = [150, 200]   # pantograph 1's offset behind pantograph 0; omitted: the base's
//! workers = 2               # threads; default: the machine's cores
//!
//! [criteria]                # each optional, at least one
//! mean_force_lower_n = [60.0, 0.0, 0.00047]  # F_m ≥ c0 + c1·v + c2·v² [N], v in km/h
//! mean_force_upper_n = [70.0, 0.0, 0.00097]  # F_m ≤ c0 + c1·v + c2·v² [N]
//! std_ratio_max = 0.3       # σ ≤ k·F_m
//! stat_min_above_n = 0.0    # F_m − 3σ > this [N]
//! max_force_n = 350.0       # actual maximum ≤ this [N]
//! uplift_max_mm = 120.0     # uplift at the section's supports ≤ this [mm]
//! loss_pct_max = 0.2        # contact loss ≤ this [% of samples]
//! ```
//!
//! Margins are positive when a check passes: `limit − value` for upper limits, `value − limit`
//! for lower ones. `F_m − 3σ > limit` is strict (a zero margin fails); the others are not.

use std::path::{Path, PathBuf};

use dpcs_core::analysis::passage::window_indices;
use dpcs_core::metrics::{En50318Metrics, UpliftEnvelope};
use serde::{Deserialize, Serialize};
use serde_json::Value;

use crate::run::RunReport;
use crate::scenario::Scenario;
use crate::study::sweep::{csv_cell, run_sweep_keeping, Point, SweepError};

/// Highest speed an assessment accepts [km/h] (the scenario refuses faster runs anyway).
const MAX_SPEED_KMH: f64 = 1000.0;

/// An assessment file: base scenario, speeds, spacings, workers and criteria.
#[derive(Debug, Clone, PartialEq, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct AssessFile {
    /// Base scenario file (.toml or .json), relative to the assessment file; none: the default
    /// run.
    pub base: Option<PathBuf>,
    /// Speeds to run [km/h], at least one.
    pub speeds_kmh: Vec<f64>,
    /// Offsets of pantograph 1 behind pantograph 0 \[m\]; empty: the base scenario's.
    #[serde(default)]
    pub spacings_m: Vec<f64>,
    /// Threads; default: the machine's cores; ≥ 1.
    pub workers: Option<usize>,
    /// What each pantograph's statistics must meet.
    pub criteria: Criteria,
}

/// The user's criteria; each is optional, at least one must be given.
#[derive(Debug, Clone, Default, PartialEq, Deserialize, Serialize)]
#[serde(deny_unknown_fields)]
pub struct Criteria {
    /// Lower limit of the mean force, `c0 + c1·v + c2·v² + …` \[N\] with `v` in km/h.
    pub mean_force_lower_n: Option<Vec<f64>>,
    /// Upper limit of the mean force, same form.
    pub mean_force_upper_n: Option<Vec<f64>>,
    /// Largest σ / F_m.
    pub std_ratio_max: Option<f64>,
    /// F_m − 3σ must exceed this \[N\].
    pub stat_min_above_n: Option<f64>,
    /// Largest actual (filtered) maximum force \[N\].
    pub max_force_n: Option<f64>,
    /// Largest uplift at the supports of the analysed section while the pantograph is over it
    /// \[mm\].
    pub uplift_max_mm: Option<f64>,
    /// Largest contact loss [% of samples with F ≤ 0, unfiltered].
    pub loss_pct_max: Option<f64>,
}

/// What a check compares.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize)]
#[serde(rename_all = "snake_case")]
pub enum Criterion {
    /// F_m against the lower curve.
    MeanForceLower,
    /// F_m against the upper curve.
    MeanForceUpper,
    /// σ / F_m against its maximum.
    StdRatio,
    /// F_m − 3σ against its (strict) lower limit.
    StatMin,
    /// The actual maximum force against its limit.
    MaxForce,
    /// The uplift at the supports against its limit.
    UpliftMax,
    /// The contact loss against its limit.
    LossPct,
}

impl Criterion {
    /// The snake-case name used in the tables.
    pub fn name(self) -> &'static str {
        match self {
            Criterion::MeanForceLower => "mean_force_lower",
            Criterion::MeanForceUpper => "mean_force_upper",
            Criterion::StdRatio => "std_ratio",
            Criterion::StatMin => "stat_min",
            Criterion::MaxForce => "max_force",
            Criterion::UpliftMax => "uplift_max",
            Criterion::LossPct => "loss_pct",
        }
    }

    /// Unit of the value, the limit and the margin.
    pub fn unit(self) -> &'static str {
        match self {
            Criterion::MeanForceLower
            | Criterion::MeanForceUpper
            | Criterion::StatMin
            | Criterion::MaxForce => "N",
            Criterion::StdRatio => "1",
            Criterion::UpliftMax => "mm",
            Criterion::LossPct => "%",
        }
    }
}

/// One criterion checked on one pantograph at one point.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct Check {
    /// Train speed [km/h].
    pub speed_kmh: f64,
    /// Pantograph 1's offset \[m\], when the file lists spacings.
    pub spacing_m: Option<f64>,
    /// Pantograph index (0 leads).
    pub pantograph: usize,
    /// What was checked.
    pub criterion: Criterion,
    /// The statistic (unit of the criterion).
    pub value: f64,
    /// The limit at this speed.
    pub limit: f64,
    /// Positive when the check passes.
    pub margin: f64,
    /// Whether it passes.
    pub pass: bool,
}

/// One run of the assessment.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct AssessPoint {
    /// Train speed [km/h].
    pub speed_kmh: f64,
    /// Pantograph 1's offset \[m\], when the file lists spacings.
    pub spacing_m: Option<f64>,
    /// Whether the run finished.
    pub ok: bool,
    /// Why not, when it did not.
    pub error: Option<String>,
    /// Each pantograph's statistics over its passage of the section (empty when the run failed).
    pub metrics: Vec<En50318Metrics>,
    /// The uplift at the section's supports while any pantograph is over the section.
    pub uplift_envelope: Option<UpliftEnvelope>,
}

/// The whole assessment.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct Assessment {
    /// The criteria applied.
    pub criteria: Criteria,
    /// Every run, spacing by spacing, speeds in file order.
    pub points: Vec<AssessPoint>,
    /// Every check, in point order, pantograph by pantograph.
    pub checks: Vec<Check>,
    /// Every run finished and every check passed.
    pub pass: bool,
}

/// Why an assessment file cannot be used: the errors of a sweep file (unreadable file, base
/// scenario, a value out of its bound naming its key).
pub type AssessError = SweepError;

fn invalid(field: impl Into<String>, reason: impl Into<String>) -> AssessError {
    AssessError::Invalid {
        field: field.into(),
        reason: reason.into(),
    }
}

/// `c0 + c1·v + c2·v² + …`.
pub(crate) fn polynomial(coefficients: &[f64], v: f64) -> f64 {
    coefficients.iter().rev().fold(0.0, |acc, c| acc * v + c)
}

impl Criteria {
    /// Refuses a criterion that is not a finite number in its range, an empty polynomial, or no
    /// criterion at all; errors name the key (`criteria.…`).
    pub fn validate(&self) -> Result<(), AssessError> {
        let mut any = false;
        for (key, poly) in [
            ("mean_force_lower_n", &self.mean_force_lower_n),
            ("mean_force_upper_n", &self.mean_force_upper_n),
        ] {
            if let Some(c) = poly {
                any = true;
                let field = format!("criteria.{key}");
                if c.is_empty() {
                    return Err(invalid(field, "needs at least one coefficient (c0)"));
                }
                if let Some((i, x)) = c.iter().enumerate().find(|(_, x)| !x.is_finite()) {
                    return Err(invalid(
                        format!("{field}[{i}]"),
                        format!("{x} is not finite"),
                    ));
                }
            }
        }
        for (key, value, lower) in [
            ("std_ratio_max", self.std_ratio_max, Some(0.0)),
            ("stat_min_above_n", self.stat_min_above_n, None),
            ("max_force_n", self.max_force_n, Some(0.0)),
            ("uplift_max_mm", self.uplift_max_mm, Some(0.0)),
            ("loss_pct_max", self.loss_pct_max, Some(0.0)),
        ] {
            let Some(x) = value else { continue };
            any = true;
            let field = format!("criteria.{key}");
            if !x.is_finite() {
                return Err(invalid(field, format!("{x} is not finite")));
            }
            if lower.is_some_and(|l| x <= l) {
                return Err(invalid(field, format!("{x} must be > 0")));
            }
        }
        if self.loss_pct_max.is_some_and(|x| x > 100.0) {
            return Err(invalid(
                "criteria.loss_pct_max",
                "must be ≤ 100 (% of samples)",
            ));
        }
        if !any {
            return Err(invalid(
                "criteria",
                "gives no criterion (mean_force_lower_n, mean_force_upper_n, std_ratio_max, \
                 stat_min_above_n, max_force_n, uplift_max_mm, loss_pct_max)",
            ));
        }
        Ok(())
    }

    /// Every criterion given, checked on one pantograph's statistics at `speed_kmh`:
    /// `(criterion, value, limit, margin, pass)`. An uplift criterion on statistics without
    /// uplift (no support in the section) is a failed check with a NaN value.
    pub fn check(
        &self,
        speed_kmh: f64,
        m: &En50318Metrics,
    ) -> Vec<(Criterion, f64, f64, f64, bool)> {
        let mut out = Vec::new();
        let mut upper = |c: Criterion, value: f64, limit: f64| {
            let margin = limit - value;
            out.push((c, value, limit, margin, margin >= 0.0));
        };
        if let Some(p) = &self.mean_force_upper_n {
            upper(Criterion::MeanForceUpper, m.mean, polynomial(p, speed_kmh));
        }
        if let Some(k) = self.std_ratio_max {
            upper(Criterion::StdRatio, m.std / m.mean, k);
        }
        if let Some(f) = self.max_force_n {
            upper(Criterion::MaxForce, m.max, f);
        }
        if let Some(u) = self.uplift_max_mm {
            upper(Criterion::UpliftMax, m.uplift_max_mm.unwrap_or(f64::NAN), u);
        }
        if let Some(l) = self.loss_pct_max {
            upper(Criterion::LossPct, m.loss_pct, l);
        }
        if let Some(p) = &self.mean_force_lower_n {
            let limit = polynomial(p, speed_kmh);
            let margin = m.mean - limit;
            out.push((
                Criterion::MeanForceLower,
                m.mean,
                limit,
                margin,
                margin >= 0.0,
            ));
        }
        if let Some(l) = self.stat_min_above_n {
            let margin = m.stat_min - l;
            out.push((Criterion::StatMin, m.stat_min, l, margin, margin > 0.0));
        }
        // NaN margins (a NaN statistic) fail: `>=` and `>` are false on NaN.
        out.sort_by_key(|(c, ..)| *c as u8);
        out
    }
}

impl AssessFile {
    /// Reads an assessment file (TOML) and checks its values.
    pub fn from_file(path: &Path) -> Result<Self, AssessError> {
        let file = |message: String| AssessError::File {
            path: path.to_path_buf(),
            message,
        };
        let text = std::fs::read_to_string(path).map_err(|e| file(e.to_string()))?;
        let parsed: Self =
            toml::from_str(&text).map_err(|e| file(e.to_string().trim_end().to_string()))?;
        parsed.validate()?;
        Ok(parsed)
    }

    /// Speeds in (0, 1000] km/h, at least one; spacings finite and > 0; workers ≥ 1; the
    /// criteria.
    pub fn validate(&self) -> Result<(), AssessError> {
        if self.speeds_kmh.is_empty() {
            return Err(invalid("speeds_kmh", "needs at least one speed"));
        }
        for (i, v) in self.speeds_kmh.iter().enumerate() {
            if !(v.is_finite() && *v > 0.0 && *v <= MAX_SPEED_KMH) {
                return Err(invalid(
                    format!("speeds_kmh[{i}]"),
                    format!("{v} km/h is not in (0, {MAX_SPEED_KMH}]"),
                ));
            }
        }
        for (i, s) in self.spacings_m.iter().enumerate() {
            if !(s.is_finite() && *s > 0.0) {
                return Err(invalid(
                    format!("spacings_m[{i}]"),
                    format!("{s} m must be finite and > 0"),
                ));
            }
        }
        if self.workers == Some(0) {
            return Err(invalid("workers", "0: at least 1 thread"));
        }
        self.criteria.validate()
    }

    /// The base scenario (its path resolved against `dir`, the assessment file's directory);
    /// refuses spacings on a scenario with fewer than two pantographs.
    pub fn base_scenario(&self, dir: &Path) -> Result<Scenario, AssessError> {
        let base = match &self.base {
            None => Scenario::default(),
            Some(p) => Scenario::from_file(dir.join(p))?,
        };
        if !self.spacings_m.is_empty() && base.pantographs.len() < 2 {
            return Err(invalid(
                "spacings_m",
                format!(
                    "needs two pantographs in the base scenario, which has {}",
                    base.pantographs.len()
                ),
            ));
        }
        Ok(base)
    }

    /// Threads to run on: `workers`, else the machine's cores.
    pub fn threads(&self) -> usize {
        self.workers
            .unwrap_or_else(|| std::thread::available_parallelism().map_or(1, usize::from))
    }

    /// The runs: spacing by spacing (none: the base's), each at every speed in file order.
    pub fn points(&self) -> Vec<(f64, Option<f64>)> {
        let spacings: Vec<Option<f64>> = if self.spacings_m.is_empty() {
            vec![None]
        } else {
            self.spacings_m.iter().copied().map(Some).collect()
        };
        spacings
            .iter()
            .flat_map(|s| self.speeds_kmh.iter().map(move |v| (*v, *s)))
            .collect()
    }
}

/// The uplift envelope of a report: the section's supports, while any pantograph is over it.
fn envelope(report: &RunReport) -> Option<UpliftEnvelope> {
    let r = &report.result;
    if r.support_uplift.is_empty() || report.windows_s.is_empty() {
        return None;
    }
    let ta = report
        .windows_s
        .iter()
        .map(|w| w.0)
        .fold(f64::INFINITY, f64::min);
    let tb = report
        .windows_s
        .iter()
        .map(|w| w.1)
        .fold(f64::NEG_INFINITY, f64::max);
    let samples = window_indices(&r.field_time, (ta, tb));
    UpliftEnvelope::over_section(&r.support_x, &r.support_uplift, report.section_m, samples).ok()
}

/// Runs `base` at every point of `file` on `file.threads()` threads and checks the criteria.
/// `progress(done, total)` is called as runs finish. A run that fails is a point with its
/// error (and no checks); the assessment then does not pass.
pub fn assess(
    file: &AssessFile,
    base: &Scenario,
    progress: &(dyn Fn(usize, usize) + Sync),
) -> Assessment {
    let runs = file.points();
    let points: Vec<Point> = runs
        .iter()
        .map(|(v, s)| {
            let mut p = vec![("speed_kmh".to_string(), Value::from(*v))];
            if let Some(s) = s {
                p.push(("pantographs.1.offset_m".to_string(), Value::from(*s)));
            }
            p
        })
        .collect();
    let keep = |r: &RunReport| -> (Vec<En50318Metrics>, Option<UpliftEnvelope>) {
        (
            r.pantographs.iter().map(|p| p.metrics).collect(),
            envelope(r),
        )
    };
    let rows = run_sweep_keeping(base, &points, file.threads(), false, progress, &keep);
    let mut out = Vec::new();
    let mut checks = Vec::new();
    for ((speed_kmh, spacing_m), (row, kept)) in runs.into_iter().zip(rows) {
        let cell = |key: &str| row.iter().find(|(k, _)| k == key).map(|(_, v)| v);
        let point = match kept {
            Some((metrics, uplift_envelope)) => {
                for (p, m) in metrics.iter().enumerate() {
                    for (criterion, value, limit, margin, pass) in file.criteria.check(speed_kmh, m)
                    {
                        checks.push(Check {
                            speed_kmh,
                            spacing_m,
                            pantograph: p,
                            criterion,
                            value,
                            limit,
                            margin,
                            pass,
                        });
                    }
                }
                AssessPoint {
                    speed_kmh,
                    spacing_m,
                    ok: true,
                    error: None,
                    metrics,
                    uplift_envelope,
                }
            }
            None => AssessPoint {
                speed_kmh,
                spacing_m,
                ok: false,
                error: Some(
                    cell("error")
                        .and_then(Value::as_str)
                        .unwrap_or("the run failed")
                        .to_string(),
                ),
                metrics: Vec::new(),
                uplift_envelope: None,
            },
        };
        out.push(point);
    }
    let pass = out.iter().all(|p| p.ok) && checks.iter().all(|c| c.pass);
    Assessment {
        criteria: file.criteria.clone(),
        points: out,
        checks,
        pass,
    }
}

impl Assessment {
    /// The checks as CSV, one row per check and one per failed run (criterion `run`, with its
    /// error): `speed_kmh, spacing_m, pantograph, criterion, value, limit, margin, unit, pass,
    /// error` (RFC 4180 quoting).
    pub fn to_csv(&self) -> String {
        let quote = csv_cell;
        let opt = |x: Option<f64>| x.map_or(String::new(), |x| x.to_string());
        let mut out = String::from(
            "speed_kmh,spacing_m,pantograph,criterion,value,limit,margin,unit,pass,error\n",
        );
        for p in &self.points {
            if let Some(e) = &p.error {
                out.push_str(&format!(
                    "{},{},,run,,,,,False,{}\n",
                    p.speed_kmh,
                    opt(p.spacing_m),
                    quote(e)
                ));
            }
        }
        for c in &self.checks {
            out.push_str(&format!(
                "{},{},{},{},{},{},{},{},{},\n",
                c.speed_kmh,
                opt(c.spacing_m),
                c.pantograph,
                c.criterion.name(),
                c.value,
                c.limit,
                c.margin,
                c.criterion.unit(),
                if c.pass { "True" } else { "False" },
            ));
        }
        out
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn metrics(mean: f64, std: f64, max: f64, uplift: Option<f64>, loss: f64) -> En50318Metrics {
        En50318Metrics {
            mean,
            std,
            stat_max: mean + 3.0 * std,
            stat_min: mean - 3.0 * std,
            max,
            min: 0.0,
            uplift_max_mm: uplift,
            loss_pct: loss,
        }
    }

    fn all_criteria() -> Criteria {
        Criteria {
            mean_force_lower_n: Some(vec![60.0, 0.0, 0.00047]),
            mean_force_upper_n: Some(vec![70.0, 0.0, 0.00097]),
            std_ratio_max: Some(0.3),
            stat_min_above_n: Some(0.0),
            max_force_n: Some(350.0),
            uplift_max_mm: Some(120.0),
            loss_pct_max: Some(0.2),
        }
    }

    fn find(checks: &[(Criterion, f64, f64, f64, bool)], c: Criterion) -> (f64, f64, f64, bool) {
        let (_, v, l, m, p) = *checks.iter().find(|x| x.0 == c).expect("checked");
        (v, l, m, p)
    }

    /// Every criterion on a case built to pass and one built to fail, with the limit and the
    /// margin worked out by hand (at 300 km/h: lower 60 + 0.00047·300² = 102.3 N, upper
    /// 70 + 0.00097·300² = 157.3 N).
    #[test]
    fn each_criterion_passes_and_fails_where_it_should() {
        let c = all_criteria();
        let good = c.check(300.0, &metrics(130.0, 30.0, 250.0, Some(80.0), 0.0));
        assert_eq!(good.len(), 7);
        assert!(good.iter().all(|x| x.4), "{good:?}");
        let (v, l, m, _) = find(&good, Criterion::MeanForceLower);
        assert!((v - 130.0).abs() < 1e-12 && (l - 102.3).abs() < 1e-9 && (m - 27.7).abs() < 1e-9);
        let (_, l, m, _) = find(&good, Criterion::MeanForceUpper);
        assert!((l - 157.3).abs() < 1e-9 && (m - 27.3).abs() < 1e-9);
        let (v, _, m, _) = find(&good, Criterion::StdRatio);
        assert!((v - 30.0 / 130.0).abs() < 1e-15 && (m - (0.3 - 30.0 / 130.0)).abs() < 1e-15);
        let (v, _, m, _) = find(&good, Criterion::StatMin);
        assert!((v - 40.0).abs() < 1e-12 && (m - 40.0).abs() < 1e-12);
        assert!((find(&good, Criterion::MaxForce).2 - 100.0).abs() < 1e-12);
        assert!((find(&good, Criterion::UpliftMax).2 - 40.0).abs() < 1e-12);
        assert!((find(&good, Criterion::LossPct).2 - 0.2).abs() < 1e-12);

        // Each failing on its own.
        let fails = |m: En50318Metrics, which: Criterion| {
            let out = c.check(300.0, &m);
            let failed: Vec<Criterion> = out.iter().filter(|x| !x.4).map(|x| x.0).collect();
            assert_eq!(failed, vec![which], "{out:?}");
            assert!(find(&out, which).2 < 0.0, "{out:?}");
        };
        fails(
            metrics(100.0, 20.0, 250.0, Some(80.0), 0.0),
            Criterion::MeanForceLower,
        );
        fails(
            metrics(160.0, 30.0, 250.0, Some(80.0), 0.0),
            Criterion::MeanForceUpper,
        );
        fails(
            metrics(130.0, 40.0, 250.0, Some(80.0), 0.0),
            Criterion::StdRatio,
        );
        fails(
            metrics(130.0, 30.0, 351.0, Some(80.0), 0.0),
            Criterion::MaxForce,
        );
        fails(
            metrics(130.0, 30.0, 250.0, Some(120.5), 0.0),
            Criterion::UpliftMax,
        );
        fails(
            metrics(130.0, 30.0, 250.0, Some(80.0), 0.25),
            Criterion::LossPct,
        );
        // F_m − 3σ > 0 is strict: exactly zero fails (σ = F_m/3 also breaks σ ≤ 0.3 F_m, so
        // check it alone).
        let only_stat = Criteria {
            stat_min_above_n: Some(0.0),
            ..Criteria::default()
        };
        let zero = only_stat.check(300.0, &metrics(120.0, 40.0, 250.0, None, 0.0));
        assert_eq!(zero.len(), 1);
        assert!(!zero[0].4 && zero[0].3 == 0.0, "{zero:?}");
        // No uplift recorded: the uplift check fails with a NaN value, never passes.
        let no_uplift = c.check(300.0, &metrics(130.0, 30.0, 250.0, None, 0.0));
        let (v, _, _, p) = find(&no_uplift, Criterion::UpliftMax);
        assert!(v.is_nan() && !p);
    }

    #[test]
    fn bad_criteria_name_their_key() {
        let err = Criteria::default().validate().unwrap_err();
        assert!(err.to_string().starts_with("criteria:"), "{err}");
        let cases = [
            (
                Criteria {
                    std_ratio_max: Some(0.0),
                    ..Criteria::default()
                },
                "criteria.std_ratio_max",
            ),
            (
                Criteria {
                    mean_force_upper_n: Some(vec![]),
                    ..Criteria::default()
                },
                "criteria.mean_force_upper_n",
            ),
            (
                Criteria {
                    mean_force_lower_n: Some(vec![60.0, f64::NAN]),
                    ..Criteria::default()
                },
                "criteria.mean_force_lower_n[1]",
            ),
            (
                Criteria {
                    loss_pct_max: Some(150.0),
                    ..Criteria::default()
                },
                "criteria.loss_pct_max",
            ),
            (
                Criteria {
                    stat_min_above_n: Some(f64::INFINITY),
                    ..Criteria::default()
                },
                "criteria.stat_min_above_n",
            ),
        ];
        for (c, field) in cases {
            let err = c.validate().unwrap_err();
            assert!(err.to_string().starts_with(&format!("{field}:")), "{err}");
        }
    }

    #[test]
    fn polynomial_is_ascending_powers() {
        assert_eq!(polynomial(&[70.0, 0.0, 0.00097], 0.0), 70.0);
        assert!((polynomial(&[70.0, 0.0, 0.00097], 300.0) - 157.3).abs() < 1e-9);
        assert!((polynomial(&[1.0, 2.0, 3.0], 2.0) - 17.0).abs() < 1e-12);
    }
}
