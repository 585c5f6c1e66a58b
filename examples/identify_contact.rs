//! Identifies the catenary at the contact point from the FEM and prints, per pantograph and per
//! frequency, the FEM's dF/du beside the spring-only model (the control-oriented model's mean
//! static stiffness) and the spring+dashpot fit, with their gain and phase errors.
//!
//! ```text
//! cargo run --release --example identify_contact -- [--speed 360] [--spans N] [--rms 20]
//!     [--passages 8] [--compare] [--json]
//! ```
//!
//! Probe: band-limited Gaussian noise (1–20 Hz, `--rms` N) on both actuators, independent per
//! pantograph and passage, measured as a train can: the force sensor (2 N noise, 10 % of the
//! packets lost and interpolated), the passive part removed by position-synchronised averaging
//! over `--passages` probe passages; Welch (2 s Hann segments, 50 % overlap) over each
//! pantograph's analysed window (8 middle spans). `--compare` prints k and c_w per pantograph
//! for 2, 4, 8 and 16 passages beside the idealised probe (the exact contact force minus a
//! bit-identical passive rerun). Maths: `docs/learning-feedforward.md` §3.

use dpcs::core::catenary::CatenaryParams;
use dpcs::core::control::oriented_model::ControlOrientedModel;
use dpcs::core::pantograph::PantographParams;
use dpcs::design::identify::{identify_contact, ProbeMeasurement, ProbeSettings, ProbeTrain};

fn main() {
    if let Err(e) = run() {
        eprintln!("identify_contact: {e}");
        std::process::exit(1);
    }
}

fn run() -> Result<(), Box<dyn std::error::Error>> {
    let args: Vec<String> = std::env::args().skip(1).collect();
    let value = |name: &str| {
        args.iter()
            .position(|a| a == name)
            .and_then(|i| args.get(i + 1))
            .cloned()
    };
    let speed: f64 = value("--speed")
        .map(|s| s.parse())
        .transpose()?
        .unwrap_or(360.0);
    let mut params = CatenaryParams::wuhan_guangzhou();
    if let Some(n) = value("--spans") {
        params.n_spans = n.parse()?;
    }
    let cat = params.build()?;
    let p = PantographParams::sss400plus();
    let com = ControlOrientedModel::from_catenary(&cat, 2, 0.0)?;
    let mut settings = ProbeSettings {
        k_spring: com.k_mean,
        ..Default::default()
    };
    if let Some(r) = value("--rms") {
        settings.rms_n = r.parse()?;
    }
    let train = ProbeTrain::nominal(&p);
    if args.iter().any(|a| a == "--compare") {
        let fits = |measurement| -> Result<String, Box<dyn std::error::Error>> {
            let s = ProbeSettings {
                measurement,
                ..settings.clone()
            };
            let t0 = std::time::Instant::now();
            let id = identify_contact(&cat, &train, speed, 8, &s)?;
            let text: Vec<String> = id
                .fits
                .iter()
                .zip(["LP", "TP"])
                .map(|(f, name)| format!("{name} k {:.0} N/m c_w {:.0} N·s/m", f.k, f.c_w))
                .collect();
            Ok(format!(
                "{} ({:.1} s)",
                text.join(", "),
                t0.elapsed().as_secs_f64()
            ))
        };
        println!(
            "Contact point at {speed:.0} km/h, probe {:.0} N rms:",
            settings.rms_n
        );
        println!(
            "  idealised (exact force − passive rerun): {}",
            fits(ProbeMeasurement::ExactRerun)?
        );
        for passages in [2, 4, 8, 16] {
            let m = ProbeMeasurement::Sensor {
                noise_std_n: 2.0,
                arrival_probability: 0.9,
                passages,
            };
            println!("  sensor, {passages:>2} passages averaged: {}", fits(m)?);
        }
        return Ok(());
    }
    if let Some(n) = value("--passages") {
        settings.measurement = ProbeMeasurement::Sensor {
            noise_std_n: 2.0,
            arrival_probability: 0.9,
            passages: n.parse()?,
        };
    }
    let t0 = std::time::Instant::now();
    let id = identify_contact(&cat, &train, speed, 8, &settings)?;
    let c_string = 2.0 * (params.contact_wire.tension * params.contact_wire.density).sqrt();
    println!(
        "Contact point at {speed:.0} km/h (probe {:.0} N rms, {:?} Hz); spring-only k = {:.0} N/m (COM mean); 2√(T·ρ) of the contact wire = {c_string:.0} N·s/m; wall {:.1} s",
        settings.rms_n,
        settings.band_hz,
        com.k_mean,
        t0.elapsed().as_secs_f64()
    );
    for (i, fit) in id.fits.iter().enumerate() {
        println!(
            "{}: fit k = {:.0} N/m, c_w = {:.0} N·s/m",
            ["LP", "TP"][i],
            fit.k,
            fit.c_w
        );
        println!("   f Hz    γ²  |FEM|  ∠FEM° | |spring| ∠° err% err° | |fit| ∠° err% err° | FEM Re Z [N/m], Im Z/ω [N·s/m]");
        for (q, z) in fit.points.iter().zip(&fit.impedance) {
            println!(
                "  {:5.1} {:5.2} {:6.3} {:6.0} | {:6.3} {:5.0} {:+5.0} {:+5.0} | {:6.3} {:5.0} {:+5.0} {:+5.0} | {:7.0} {:6.0}",
                q.frequency_hz,
                q.coherence,
                q.fem_gain,
                q.fem_phase_deg,
                q.spring_gain,
                q.spring_phase_deg,
                q.spring_gain_error_pct,
                q.spring_phase_error_deg,
                q.fit_gain,
                q.fit_phase_deg,
                q.fit_gain_error_pct,
                q.fit_phase_error_deg,
                z.re,
                z.im / (2.0 * std::f64::consts::PI * z.frequency_hz)
            );
        }
    }
    if args.iter().any(|a| a == "--json") {
        println!("{}", serde_json::to_string(&id)?);
    }
    Ok(())
}
