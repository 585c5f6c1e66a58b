//! The contact identification measures as a train can: its input is the force sensor's channel
//! (noise, lost packets), so a noisier or lossier sensor degrades what it reads, and the passive
//! part is removed by averaging its own passages, not by a rerun only a simulator has.

use dpcs::core::catenary::CatenaryParams;
use dpcs::core::pantograph::PantographParams;
use dpcs::design::identify::{identify_contact, ProbeMeasurement, ProbeSettings, ProbeTrain};

fn mean_coherence(measurement: ProbeMeasurement) -> (f64, f64) {
    let mut params = CatenaryParams::wuhan_guangzhou();
    params.n_spans = 16;
    let cat = params.build().unwrap();
    let settings = ProbeSettings {
        measurement,
        k_spring: 3000.0,
        segment_s: 1.0,
        min_coherence: 0.0,
        ..ProbeSettings::default()
    };
    let train = ProbeTrain::nominal(&PantographParams::sss400plus());
    let id = identify_contact(&cat, &train, 300.0, 6, &settings).unwrap();
    let g = &id.frf[0].coherence;
    (g.iter().sum::<f64>() / g.len() as f64, id.fits[0].c_w)
}

#[test]
fn the_identification_reads_the_sensor_channel() {
    let sensor = |noise_std_n, arrival_probability| ProbeMeasurement::Sensor {
        noise_std_n,
        arrival_probability,
        passages: 3,
    };
    let (clean, c_clean) = mean_coherence(sensor(0.5, 1.0));
    let (noisy, c_noisy) = mean_coherence(sensor(100.0, 1.0));
    let (lossy, _) = mean_coherence(sensor(0.5, 0.02));
    println!("mean coherence: clean {clean:.3}, noisy {noisy:.3}, lossy {lossy:.3}");
    assert!(
        noisy < clean - 0.05,
        "100 N of sensor noise must show: {noisy} vs {clean}"
    );
    // 98 % of the packets lost: the interpolation spans ~50 ms gaps, wider than the band's
    // shortest period (lighter losses interpolate away at 1 kHz).
    assert!(
        lossy < clean - 0.05,
        "98 % lost must show: {lossy} vs {clean}"
    );
    assert!(c_noisy != c_clean);
    // The rerun reference sees no sensor at all.
    let (exact, _) = mean_coherence(ProbeMeasurement::ExactRerun);
    assert!(exact > clean, "exact {exact} vs sensed {clean}");
}
