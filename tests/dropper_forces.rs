//! `[output] droppers = true`: each dropper's force extremes, slack counts and rainflow cycles in
//! the run report,
//! checked against the recorded force series and against the statics (a passing pantograph
//! lifts the contact wire and unloads the droppers it passes below their pre-tension).

mod common;

use dpcs::run::run_quiet;

#[test]
fn dropper_figures_match_the_recorded_forces_and_the_pretension() {
    let mut s = common::small_scenario();
    let plain = run_quiet(&s, None).unwrap();
    assert!(plain.droppers.is_none());
    assert!(!serde_json::to_string(&plain)
        .unwrap()
        .contains("\"droppers\""));

    s.output.droppers = true;
    let r = run_quiet(&s, None).unwrap();
    let built = s.build().unwrap();
    let mesh = &built.catenary.mesh;
    let d = r.droppers.as_ref().unwrap();
    assert_eq!(d.len(), mesh.droppers.len());
    assert_eq!(r.result.dropper_force.len(), mesh.droppers.len());
    // Recording droppers changes nothing else.
    for (a, b) in r.pantographs.iter().zip(&plain.pantographs) {
        assert_eq!(a.metrics, b.metrics);
    }
    let (x0, x1) = built.plan.section;
    let mut unloaded = 0;
    for (i, (st, dm)) in d.iter().zip(&mesh.droppers).enumerate() {
        let f = &r.result.dropper_force[i];
        assert_eq!(st.x_m, dm.x);
        assert_eq!(st.min_n, f.iter().cloned().fold(f64::INFINITY, f64::min));
        assert_eq!(
            st.max_n,
            f.iter().cloned().fold(f64::NEG_INFINITY, f64::max)
        );
        assert_eq!(st.slack_samples, f.iter().filter(|&&v| v <= 0.0).count());
        assert!(st.slack_events <= st.slack_samples);
        assert!(st.min_n >= 0.0, "a dropper carries no compression: {st:?}");
        // Rainflow always pairs the record's global maximum with its global minimum, so the
        // largest range is max − min; the histogram holds every cycle.
        assert_eq!(st.max_range_n, st.max_n - st.min_n, "{st:?}");
        let binned: f64 = st.range_histogram.counts.iter().sum();
        assert!((binned - st.rainflow_cycles).abs() < 1e-9, "{st:?}");
        // Droppers of the analysed section are passed by both pantographs.
        if dm.x > x0 && dm.x < x1 {
            assert!(
                st.min_n < dm.pretension - 1.0 && st.max_n > dm.pretension,
                "{st:?}, pre-tension {} N",
                dm.pretension
            );
            unloaded += 1;
        }
    }
    assert!(unloaded >= 7, "{unloaded} droppers in the section");
    let json = serde_json::to_value(&r).unwrap();
    assert_eq!(json["droppers"].as_array().unwrap().len(), d.len());
}
