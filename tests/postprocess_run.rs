//! The `[postprocess]` section on a real run: the default filter leaves the statistics bit for
//! bit as they were, another cut-off is the one applied, and the added figures agree with the
//! statistics computed independently from the same record.

mod common;

use dpcs::core::analysis::passage::{passage_metrics, window_indices};
use dpcs::core::metrics::{contact_stats_filtered, FrequencyBand, LowPass};
use dpcs::core::ConfigError;
use dpcs::run::{run_quiet, ScenarioRun};
use dpcs::scenario::postprocess::PostprocessSection;
use dpcs::scenario::Scenario;

fn field_of(s: &Scenario) -> String {
    match s.check().unwrap_err() {
        ConfigError::OutOfRange { field, .. } | ConfigError::Invalid { field, .. } => field,
    }
}

#[test]
fn default_filter_leaves_the_statistics_unchanged_bit_for_bit() {
    let plain = common::small_scenario();
    let mut with = plain.clone();
    with.postprocess = Some(PostprocessSection::default());
    let a = run_quiet(&plain, None).unwrap();
    let b = run_quiet(&with, None).unwrap();
    // The old path (passage_metrics with the EN 50318 filter) on the same record.
    let run = ScenarioRun::without_log(plain.clone()).unwrap();
    let reference = passage_metrics(run.run().model(), &run.built().plan, &a.result).unwrap();
    for ((pa, pb), r) in a.pantographs.iter().zip(&b.pantographs).zip(&reference) {
        assert_eq!(pa.metrics, *r);
        assert_eq!(pb.metrics, *r);
        assert!(pa.postprocess.is_none() && pb.postprocess.is_some());
    }
    // Without the section the JSON has no `postprocess` key (earlier readers see no change).
    let json = serde_json::to_value(&a).unwrap();
    assert!(json["pantographs"][0].get("postprocess").is_none());
    assert!(!plain.to_json().contains("postprocess"));
}

#[test]
fn postprocess_figures_agree_with_the_record() {
    let mut s = common::small_scenario();
    let fs = 1000.0;
    s.postprocess = Some(PostprocessSection {
        filter_cutoff_hz: 10.0,
        filter_order: 3,
        bands: vec![
            FrequencyBand {
                low_hz: 0.0,
                high_hz: 5.0,
            },
            FrequencyBand {
                low_hz: 5.0,
                high_hz: 20.0,
            },
            FrequencyBand {
                low_hz: 20.0,
                high_hz: fs / 2.0,
            },
        ],
        psd_segment_s: Some(0.25),
    });
    let report = run_quiet(&s, None).unwrap();
    let run = ScenarioRun::without_log(s.clone()).unwrap();
    let plan = &run.built().plan;
    let res = &report.result;
    let filter = LowPass::butterworth(3, 10.0, fs).unwrap();
    let v = s.speed_kmh / 3.6;
    for (p, pr) in report.pantographs.iter().enumerate() {
        let pp = pr.postprocess.as_ref().unwrap();
        let w = window_indices(&res.time, plan.windows[p]);
        let raw = &res.pantographs[p].contact_force[w.clone()];
        // The 10 Hz, order-3 filter is the one the statistics used.
        let direct =
            contact_stats_filtered(&res.pantographs[p].contact_force, &filter, w.clone()).unwrap();
        assert_eq!(pr.metrics.std, direct.std);
        assert_eq!(pr.metrics.mean, direct.mean);
        assert_eq!((pp.filter_cutoff_hz, pp.filter_order), (10.0, 3));
        // Contact loss: the time share is the EN 50318 loss percentage of the same window.
        assert!(
            (pp.contact_loss.time_share_pct - pr.metrics.loss_pct).abs() < 1e-9,
            "{} vs {}",
            pp.contact_loss.time_share_pct,
            pr.metrics.loss_pct
        );
        let lost = raw.iter().filter(|&&f| f <= 0.0).count();
        let in_events: usize = pp.contact_loss.events.iter().map(|e| e.samples).sum();
        assert_eq!(lost, in_events);
        // Bands tiling [0, f_s/2] add up to the variance of the raw window (N − 1).
        let n = raw.len() as f64;
        let mean = raw.iter().sum::<f64>() / n;
        let var = raw.iter().map(|f| (f - mean).powi(2)).sum::<f64>() / (n - 1.0);
        let sum: f64 = pp.bands.iter().map(|b| b.std * b.std).sum();
        assert!((sum - var).abs() < 1e-9 * var, "{sum} vs {var}");
        // Per span: two spans of 50 m that partition the window's filtered samples, so their
        // sample-weighted mean is the statistics' mean and their extremes its extremes.
        assert_eq!(pp.spans.len(), 2);
        let count: usize = pp.spans.iter().map(|s| s.samples).sum();
        assert_eq!(count, raw.len());
        let weighted: f64 = pp
            .spans
            .iter()
            .map(|s| s.mean * s.samples as f64)
            .sum::<f64>()
            / n;
        assert!(
            (weighted - pr.metrics.mean).abs() < 1e-9,
            "{weighted} vs {}",
            pr.metrics.mean
        );
        let max = pp
            .spans
            .iter()
            .map(|s| s.max)
            .fold(f64::NEG_INFINITY, f64::max);
        let min = pp.spans.iter().map(|s| s.min).fold(f64::INFINITY, f64::min);
        assert_eq!((max, min), (pr.metrics.max, pr.metrics.min));
        // PSD: 0.25 s segments at 1 kHz (4 Hz bins); passing lines at v/L and v/spacing.
        let psd = pp.psd.as_ref().unwrap();
        assert_eq!(psd.frequency.segment_len, 250);
        assert!((psd.span_passing_hz - v / 50.0).abs() < 1e-12);
        assert!((psd.dropper_passing_hz - v / (41.0 / 6.0)).abs() < 1e-9);
        assert_eq!(
            psd.wavelength.wavelength_m.len(),
            psd.frequency.freq_hz.len() - 1
        );
    }
}

#[test]
fn bad_postprocess_values_name_the_key_and_the_bound() {
    let base = common::small_scenario();
    let with = |edit: &dyn Fn(&mut PostprocessSection)| {
        let mut s = base.clone();
        let mut pp = PostprocessSection::default();
        edit(&mut pp);
        s.postprocess = Some(pp);
        s
    };
    assert!(with(&|_| {}).check().is_ok());
    // 1 kHz output: the cut-off must stay below 500 Hz.
    assert_eq!(
        field_of(&with(&|p| p.filter_cutoff_hz = 500.0)),
        "postprocess.filter_cutoff_hz"
    );
    assert_eq!(
        field_of(&with(&|p| p.filter_cutoff_hz = 0.0)),
        "postprocess.filter_cutoff_hz"
    );
    assert_eq!(
        field_of(&with(&|p| p.filter_order = 0)),
        "postprocess.filter_order"
    );
    assert_eq!(
        field_of(&with(&|p| p.filter_order = 11)),
        "postprocess.filter_order"
    );
    let band = |low_hz, high_hz| vec![FrequencyBand { low_hz, high_hz }];
    assert_eq!(
        field_of(&with(&|p| p.bands = band(5.0, 5.0))),
        "postprocess.bands[0].high_hz"
    );
    assert_eq!(
        field_of(&with(&|p| p.bands = band(0.0, 600.0))),
        "postprocess.bands[0].high_hz"
    );
    assert_eq!(
        field_of(&with(&|p| p.bands = band(-2.0, 5.0))),
        "postprocess.bands[0].low_hz"
    );
    // Segments: at least 4 samples, no longer than the shortest analysed window (1 s here).
    assert_eq!(
        field_of(&with(&|p| p.psd_segment_s = Some(0.002))),
        "postprocess.psd_segment_s"
    );
    assert_eq!(
        field_of(&with(&|p| p.psd_segment_s = Some(5.0))),
        "postprocess.psd_segment_s"
    );
    let err = with(&|p| p.bands = band(8.0, 5.0))
        .check()
        .unwrap_err()
        .to_string();
    assert!(
        err.contains("postprocess.bands[0].high_hz") && err.contains("500"),
        "{err}"
    );
    // From a file: unknown keys are named, and the section parses.
    let e = Scenario::from_toml_str("[postprocess]\nfilter_cutof_hz = 10\n").unwrap_err();
    assert!(e.to_string().contains("filter_cutof_hz"), "{e}");
    let s = Scenario::from_toml_str(
        "[postprocess]\nfilter_cutoff_hz = 10\nbands = [{ low_hz = 0, high_hz = 5 }]\npsd_segment_s = 2\n",
    )
    .unwrap();
    let pp = s.postprocess.unwrap();
    assert_eq!(
        (pp.filter_cutoff_hz, pp.filter_order, pp.bands.len()),
        (10.0, 4, 1)
    );
}
