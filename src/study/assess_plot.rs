//! The plots of an assessment as SVG text: F_m and σ against speed with the criteria's curves,
//! and the uplift envelope at the section's supports with its limit.

use plotters::prelude::*;

use crate::study::assess::{polynomial, AssessPoint, Assessment};

/// Plot size [px].
const SIZE: (u32, u32) = (900, 560);

/// Series colours (one per pantograph and spacing, or per run).
const COLOURS: [RGBColor; 8] = [
    RGBColor(31, 119, 180),
    RGBColor(214, 39, 40),
    RGBColor(44, 160, 44),
    RGBColor(148, 103, 189),
    RGBColor(255, 127, 14),
    RGBColor(23, 190, 207),
    RGBColor(140, 86, 75),
    RGBColor(127, 127, 127),
];

fn colour(i: usize) -> RGBColor {
    COLOURS[i % COLOURS.len()]
}

/// A plot could not be drawn (plotters' message).
#[derive(Debug, thiserror::Error)]
#[error("plot {plot}: {message}")]
pub struct PlotError {
    /// Which plot.
    pub plot: &'static str,
    /// What went wrong.
    pub message: String,
}

fn label(p: &AssessPoint) -> String {
    match p.spacing_m {
        Some(s) => format!(", spacing {s} m"),
        None => String::new(),
    }
}

/// `[lo, hi]` widened by 5 % (and to a unit width when empty).
fn padded(lo: f64, hi: f64) -> std::ops::Range<f64> {
    let w = if hi > lo { hi - lo } else { 1.0 };
    (lo - 0.05 * w)..(hi + 0.05 * w)
}

/// Two panels against speed, one colour per pantograph and spacing: F_m with the criteria's
/// mean-force curves (black) above, σ with its limit `k·F_m` (the series' colour, faint) below.
/// `None` when no run finished.
pub fn force_vs_speed_svg(a: &Assessment) -> Result<Option<String>, PlotError> {
    let err = |e: &dyn std::fmt::Display| PlotError {
        plot: "force_vs_speed",
        message: e.to_string(),
    };
    let ok: Vec<&AssessPoint> = a.points.iter().filter(|p| p.ok).collect();
    if ok.is_empty() {
        return Ok(None);
    }
    // Series: (spacing, pantograph, name, [(v, F_m, σ)]).
    type Series = (Option<f64>, usize, String, Vec<(f64, f64, f64)>);
    let mut series: Vec<Series> = Vec::new();
    for p in &ok {
        for (i, m) in p.metrics.iter().enumerate() {
            let j = match series
                .iter()
                .position(|(s, k, ..)| *s == p.spacing_m && *k == i)
            {
                Some(j) => j,
                None => {
                    let name = format!("pantograph {i}{}", label(p));
                    series.push((p.spacing_m, i, name, Vec::new()));
                    series.len() - 1
                }
            };
            series[j].3.push((p.speed_kmh, m.mean, m.std));
        }
    }
    for s in &mut series {
        s.3.sort_by(|x, y| x.0.total_cmp(&y.0));
    }
    let (v_lo, v_hi) = ok
        .iter()
        .fold((f64::INFINITY, f64::NEG_INFINITY), |(a, b), p| {
            (a.min(p.speed_kmh), b.max(p.speed_kmh))
        });
    let curve = |c: &[f64]| -> Vec<(f64, f64)> {
        (0..=40)
            .map(|k| {
                let v = v_lo + (v_hi - v_lo) * f64::from(k) / 40.0;
                (v, polynomial(c, v))
            })
            .collect()
    };
    let bands: Vec<(&str, Vec<(f64, f64)>)> = [
        ("mean force lower limit", &a.criteria.mean_force_lower_n),
        ("mean force upper limit", &a.criteria.mean_force_upper_n),
    ]
    .into_iter()
    .filter_map(|(n, c)| c.as_ref().map(|c| (n, curve(c))))
    .collect();
    let k = a.criteria.std_ratio_max;
    let (mut f_hi, mut s_hi) = (0.0f64, 0.0f64);
    for s in &series {
        for &(_, m, sd) in &s.3 {
            f_hi = f_hi.max(m);
            s_hi = s_hi.max(sd).max(k.map_or(0.0, |k| k * m));
        }
    }
    for (_, c) in &bands {
        for &(_, y) in c {
            f_hi = f_hi.max(y);
        }
    }
    let mut svg = String::new();
    {
        let root = SVGBackend::with_string(&mut svg, (SIZE.0, SIZE.1 * 3 / 2)).into_drawing_area();
        root.fill(&WHITE).map_err(|e| err(&e))?;
        let panels = root.split_evenly((2, 1));
        // Headroom above the data for the legend.
        let heights = [f_hi * 1.1, s_hi * 1.8];
        let titles = [
            "Mean contact force F_m against speed",
            "Standard deviation σ of the contact force against speed",
        ];
        for (panel, ((area, title), y_hi)) in panels.iter().zip(titles).zip(heights).enumerate() {
            let mut chart = ChartBuilder::on(area)
                .caption(title, ("sans-serif", 20))
                .margin(12)
                .x_label_area_size(45)
                .y_label_area_size(60)
                .build_cartesian_2d(padded(v_lo, v_hi), 0.0..y_hi)
                .map_err(|e| err(&e))?;
            chart
                .configure_mesh()
                .x_desc("speed [km/h]")
                .y_desc(if panel == 0 { "F_m [N]" } else { "σ [N]" })
                .draw()
                .map_err(|e| err(&e))?;
            if panel == 0 {
                for (name, c) in &bands {
                    chart
                        .draw_series(LineSeries::new(c.clone(), BLACK.stroke_width(2)))
                        .map_err(|e| err(&e))?
                        .label(*name)
                        .legend(|(x, y)| PathElement::new(vec![(x, y), (x + 20, y)], BLACK));
                }
            }
            for (j, (_, _, name, pts)) in series.iter().enumerate() {
                let c = colour(j);
                let values: Vec<(f64, f64)> = pts
                    .iter()
                    .map(|p| (p.0, if panel == 0 { p.1 } else { p.2 }))
                    .collect();
                chart
                    .draw_series(LineSeries::new(values.clone(), c.stroke_width(2)))
                    .map_err(|e| err(&e))?
                    .label(name.as_str())
                    .legend(move |(x, y)| PathElement::new(vec![(x, y), (x + 20, y)], c));
                chart
                    .draw_series(values.iter().map(|&p| Circle::new(p, 4, c.filled())))
                    .map_err(|e| err(&e))?;
                if let (1, Some(k)) = (panel, k) {
                    let limit: Vec<(f64, f64)> = pts.iter().map(|p| (p.0, k * p.1)).collect();
                    let drawn = chart
                        .draw_series(LineSeries::new(limit, c.mix(0.4).stroke_width(1)))
                        .map_err(|e| err(&e))?;
                    if j == 0 {
                        drawn
                            .label(format!("limit {k}·F_m (faint, each series' colour)"))
                            .legend(move |(x, y)| {
                                PathElement::new(vec![(x, y), (x + 20, y)], c.mix(0.4))
                            });
                    }
                }
            }
            chart
                .configure_series_labels()
                .position(if panel == 0 {
                    SeriesLabelPosition::LowerRight
                } else {
                    SeriesLabelPosition::UpperLeft
                })
                .background_style(WHITE.mix(0.85))
                .border_style(BLACK)
                .draw()
                .map_err(|e| err(&e))?;
        }
        root.present().map_err(|e| err(&e))?;
    }
    Ok(Some(svg))
}

/// The largest uplift at each support of the section, one line per run, and the uplift limit
/// of the criteria (dashed red). `None` when no finished run has an envelope.
pub fn uplift_envelope_svg(a: &Assessment) -> Result<Option<String>, PlotError> {
    let err = |e: &dyn std::fmt::Display| PlotError {
        plot: "uplift_envelope",
        message: e.to_string(),
    };
    let runs: Vec<(&AssessPoint, &dpcs_core::metrics::UpliftEnvelope)> = a
        .points
        .iter()
        .filter_map(|p| p.uplift_envelope.as_ref().map(|e| (p, e)))
        .collect();
    if runs.is_empty() {
        return Ok(None);
    }
    let (mut x_lo, mut x_hi, mut y_hi) = (f64::INFINITY, f64::NEG_INFINITY, 0.0f64);
    for (_, e) in &runs {
        for (&x, &u) in e.x_m.iter().zip(&e.max_mm) {
            x_lo = x_lo.min(x);
            x_hi = x_hi.max(x);
            y_hi = y_hi.max(u);
        }
    }
    let limit = a.criteria.uplift_max_mm;
    if let Some(l) = limit {
        y_hi = y_hi.max(l);
    }
    let mut svg = String::new();
    {
        let root = SVGBackend::with_string(&mut svg, SIZE).into_drawing_area();
        root.fill(&WHITE).map_err(|e| err(&e))?;
        let mut chart = ChartBuilder::on(&root)
            .caption(
                "Largest contact-wire uplift at the supports of the analysed section",
                ("sans-serif", 20),
            )
            .margin(12)
            .x_label_area_size(45)
            .y_label_area_size(60)
            .build_cartesian_2d(padded(x_lo, x_hi), 0.0..y_hi * 1.1)
            .map_err(|e| err(&e))?;
        chart
            .configure_mesh()
            .x_desc("position along the track [m]")
            .y_desc("uplift [mm]")
            .draw()
            .map_err(|e| err(&e))?;
        if let Some(l) = limit {
            chart
                .draw_series(LineSeries::new(
                    vec![(x_lo, l), (x_hi, l)],
                    RED.stroke_width(2),
                ))
                .map_err(|e| err(&e))?
                .label(format!("limit {l} mm"))
                .legend(|(x, y)| PathElement::new(vec![(x, y), (x + 20, y)], RED));
        }
        for (j, (p, e)) in runs.iter().enumerate() {
            let c = colour(j);
            let pts: Vec<(f64, f64)> = e
                .x_m
                .iter()
                .copied()
                .zip(e.max_mm.iter().copied())
                .collect();
            chart
                .draw_series(LineSeries::new(pts.clone(), c.stroke_width(2)))
                .map_err(|e| err(&e))?
                .label(format!("{} km/h{}", p.speed_kmh, label(p)))
                .legend(move |(x, y)| PathElement::new(vec![(x, y), (x + 20, y)], c));
            chart
                .draw_series(pts.iter().map(|&q| Circle::new(q, 3, c.filled())))
                .map_err(|e| err(&e))?;
        }
        chart
            .configure_series_labels()
            .position(SeriesLabelPosition::LowerRight)
            .background_style(WHITE.mix(0.85))
            .border_style(BLACK)
            .draw()
            .map_err(|e| err(&e))?;
        root.present().map_err(|e| err(&e))?;
    }
    Ok(Some(svg))
}
