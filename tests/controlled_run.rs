//! Controlled scenario runs and their MCAP run logs: the closed loop a `[control]` section builds
//! ([`closed_loop_for`]), the loop topics read back with the `mcap` crate (channel set, message
//! counts, values equal to the in-memory result and consistent with the sensor model), and a
//! diverging controlled run leaving a readable partial log and an error.

mod common;

use std::collections::BTreeMap;
use std::path::{Path, PathBuf};

use dpcs::run::control_setup::{closed_loop_for, nominal_pantograph};
use dpcs::run::{build_model, run_quiet, RunError};
use dpcs::scenario::control::{ControlSection, ControllerKind, DelayKind};
use dpcs::scenario::Scenario;
use dpcs_core::record::{ContactForce, Control, Estimate, Measurement, PantographState};
use serde_json::Value;

/// Two pantographs 50 m apart on 6 spans with 1 m elements (about 1.8 s), Controller I (a
/// design of about a second) against an undelayed actuator.
fn controlled(recording_decimation: usize) -> Scenario {
    let mut s = Scenario::default();
    s.catenary.n_spans = Some(6);
    s.catenary.element_length_m = Some(1.0);
    s.passage.analysed_spans = 2;
    s.pantographs[1].offset_m = 50.0;
    s.recording.decimation = recording_decimation;
    let mut c = ControlSection {
        controller: ControllerKind::I,
        ..ControlSection::default()
    };
    c.delay.kind = DelayKind::None;
    s.control = Some(c);
    s
}

fn temp_dir(tag: &str) -> PathBuf {
    let dir = std::env::temp_dir().join(format!("dpcs-ctl-{tag}-{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    dir
}

type Messages = BTreeMap<String, Vec<(u64, Value)>>;

fn read_messages(path: &Path) -> Messages {
    let bytes = std::fs::read(path).unwrap();
    let mut out: Messages = BTreeMap::new();
    for m in mcap::MessageStream::new(&bytes).unwrap() {
        let m = m.unwrap();
        assert_eq!(m.channel.message_encoding, "json");
        let schema = m.channel.schema.as_ref().unwrap();
        assert_eq!(schema.encoding, "jsonschema");
        // Every schema is JSON naming the message type.
        let s: Value = serde_json::from_slice(&schema.data).unwrap();
        assert_eq!(s["title"], schema.name.as_str());
        out.entry(m.channel.topic.clone())
            .or_default()
            .push((m.log_time, serde_json::from_slice(&m.data).unwrap()));
    }
    out
}

fn parse<T: serde::de::DeserializeOwned>(v: &Value) -> T {
    serde_json::from_value(v.clone()).unwrap()
}

/// Sample standard deviation.
fn std(x: &[f64]) -> f64 {
    let n = x.len() as f64;
    let m = x.iter().sum::<f64>() / n;
    (x.iter().map(|v| (v - m).powi(2)).sum::<f64>() / (n - 1.0)).sqrt()
}

#[test]
fn closed_loop_for_builds_one_loop_per_pantograph_or_none() {
    let s = controlled(1);
    let model = build_model(&s.build().unwrap()).unwrap();
    let l = closed_loop_for(&s, &model).unwrap().unwrap();
    assert_eq!(l.closed_loop.n_pantographs(), 2);
    assert_eq!(l.designs.len(), 2);
    // Identical pantographs share one design; it is certified (finite γ) for Controller I.
    assert_eq!(l.designs[0].design.gain, l.designs[1].design.gain);
    assert!(l.designs[0].design.gamma.is_finite());
    // F_r = F_l + F_aero(360 km/h) of the SSS400+.
    let p = dpcs_core::pantograph::PantographParams::sss400plus();
    assert_eq!(l.reference_force[0], p.static_lift + p.aero.force(360.0));
    // The estimator assumes the control-oriented model's mean stiffness (a few kN/m).
    assert!(
        (1000.0..20_000.0).contains(&l.settings.model_stiffness),
        "{}",
        l.settings.model_stiffness
    );
    let mut passive = s.clone();
    passive.control = None;
    assert!(closed_loop_for(&passive, &model).unwrap().is_none());
}

#[test]
fn controlled_run_log_holds_the_loop_topics() {
    let dir = temp_dir("ok");
    let path = dir.join("run.mcap");
    let scenario = controlled(1);
    let report = run_quiet(&scenario, Some(&path)).unwrap();
    let control = report.control.as_ref().unwrap();
    let msgs = read_messages(&path);

    let topics: Vec<&str> = msgs.keys().map(String::as_str).collect();
    assert_eq!(
        topics,
        [
            "/catenary/uplift",
            "/lp/contact_force",
            "/lp/control",
            "/lp/estimate",
            "/lp/measurement",
            "/lp/state",
            "/run/metrics",
            "/tp/contact_force",
            "/tp/control",
            "/tp/estimate",
            "/tp/measurement",
            "/tp/state"
        ]
    );
    let n = report.steps as usize;
    let res = &report.result;
    let c = scenario.control.as_ref().unwrap();
    for (p, prefix) in ["/lp", "/tp"].iter().enumerate() {
        let topic = |t: &str| &msgs[&format!("{prefix}/{t}")];
        // The loop acts before each of the n steps; the state is also logged after the last.
        for t in ["estimate", "measurement", "control"] {
            assert_eq!(topic(t).len(), n, "{prefix}/{t}");
        }
        assert_eq!(topic("state").len(), n + 1);
        let tr = &res.pantographs[p];
        let x0: PantographState = parse(&topic("state")[0].1);
        let fr = {
            let params = scenario.pantograph_params(p).unwrap();
            params.static_lift + params.aero.force(scenario.speed_kmh)
        };
        let gain = control.pantographs[p].design.gain;
        let (mut noise, mut force_noise) = (vec![Vec::new(); 6], Vec::new());
        let (mut arrived, mut force_arrived) = (0usize, 0usize);
        let (mut sum_sq, mut in_window) = ([0.0; 6], 0usize);
        let window = report_window(&scenario, p);
        for k in 0..n {
            let (t_ns, ref ctl) = topic("control")[k];
            assert_eq!(t_ns, (res.time[k] * 1e9).round() as u64);
            assert_eq!(topic("estimate")[k].0, t_ns);
            assert_eq!(topic("measurement")[k].0, t_ns);
            let ctl: Control = parse(ctl);
            let est: Estimate = parse(&topic("estimate")[k].1);
            let y: Measurement = parse(&topic("measurement")[k].1);
            let state: PantographState = parse(&topic("state")[k].1);
            // The force applied over step k is what the in-memory result holds after it.
            assert_eq!(ctl.applied_n, tr.actuator[k + 1], "{prefix} step {k}");
            // No delay: the command issued at t_k acts over the step from t_k.
            assert_eq!(ctl.applied_n, ctl.saturated_n);
            assert_eq!(ctl.delay_s, 0.0);
            assert_eq!(ctl.saturated_n, ctl.command_n.clamp(-c.u_max_n, c.u_max_n));
            // u = K [x̂; ξ] with the reported gain.
            assert_eq!(est.state.len(), 7);
            let u: f64 = gain.iter().zip(&est.state).map(|(g, x)| g * x).sum();
            assert!(
                (u - ctl.command_n).abs() <= 1e-9 * (1.0 + u.abs()),
                "{prefix} step {k}: K·x = {u}, command {}",
                ctl.command_n
            );
            // The measurement is η·(true deviation from the static start) + noise.
            for s in 0..3 {
                let eta = y.arrived[2 * s] as u8 as f64;
                noise[2 * s]
                    .push(y.y[2 * s] - eta * (state.displacement_m[s] - x0.displacement_m[s]));
                noise[2 * s + 1]
                    .push(y.y[2 * s + 1] - eta * (state.velocity_m_s[s] - x0.velocity_m_s[s]));
            }
            let f: ContactForce = parse(&topic("contact_force")[k].1);
            let eta = y.force_arrived as u8 as f64;
            force_noise.push(y.force_n - fr - eta * (f.force_n - fr));
            // One arrival draw per packet: the six state channels arrive together.
            assert!(y.arrived.iter().all(|a| *a == y.arrived[0]));
            arrived += y.arrived[0] as usize;
            force_arrived += y.force_arrived as usize;
            // The estimation error over the analysed window, recomputed from the log.
            if res.time[k] >= window.0 && res.time[k] <= window.1 {
                for s in 0..3 {
                    let truth = [
                        state.displacement_m[s] - x0.displacement_m[s],
                        state.velocity_m_s[s] - x0.velocity_m_s[s],
                    ];
                    for (j, tru) in truth.iter().enumerate() {
                        sum_sq[2 * s + j] += (est.state[2 * s + j] - tru).powi(2);
                    }
                }
                in_window += 1;
            }
        }
        // Noise std within 4 standard errors of the configured value (the relative standard
        // error of a sample std is 1/√(2n): ≈ 1.7 % for the n ≈ 1800 samples here).
        let d = c.sensors.displacement_noise_m;
        let v = c.sensors.velocity_noise_m_s;
        let expected = [d[0], v[0], d[1], v[1], d[2], v[2]];
        let within = |x: &[f64], e: f64| {
            let tol = 4.0 / (2.0 * x.len() as f64).sqrt();
            ((std(x) / e - 1.0).abs(), tol)
        };
        for (ch, (e, x)) in expected.iter().zip(&noise).enumerate() {
            let (off, tol) = within(x, *e);
            assert!(
                off < tol,
                "{prefix} channel {ch}: noise std {} vs {e} (off {off:.4}, bound {tol:.4})",
                std(x)
            );
        }
        let (off, tol) = within(&force_noise, c.sensors.force_noise_n);
        assert!(
            off < tol,
            "{prefix} force noise std off by {off:.4} (bound {tol:.4})"
        );
        // Zero mean within 4 standard errors σ/√n.
        let m = force_noise.len() as f64;
        let mean = force_noise.iter().sum::<f64>() / m;
        assert!(
            mean.abs() < 4.0 * c.sensors.force_noise_n / m.sqrt(),
            "{prefix} force noise mean {mean}"
        );
        // Arrival fractions within 5 binomial σ of γ̄ = 0.9.
        let gb = c.sensors.arrival_probability;
        let tol = 5.0 * (gb * (1.0 - gb) / n as f64).sqrt();
        for (what, count) in [("states", arrived), ("force", force_arrived)] {
            let frac = count as f64 / n as f64;
            assert!((frac - gb).abs() < tol, "{prefix} {what} arrival {frac}");
        }
        // The RMSE recomputed from the log equals the in-memory one.
        let rmse = control.pantographs[p].estimation_rmse;
        for j in 0..6 {
            let r = (sum_sq[j] / in_window as f64).sqrt();
            assert!(
                (r - rmse[j]).abs() <= 1e-9 * rmse[j],
                "{prefix} state {j}: log RMSE {r} vs {}",
                rmse[j]
            );
        }
    }
    // The loop did something: the actuator force is not identically zero.
    assert!(res.pantographs[0].actuator.iter().any(|u| u.abs() > 1.0));

    // A decimated log of the same run holds every third message, and recording does not
    // perturb the run.
    let dec = 3;
    let path3 = dir.join("run3.mcap");
    let report3 = run_quiet(&controlled(dec), Some(&path3)).unwrap();
    assert_eq!(report3.result.pantographs, report.result.pantographs);
    let msgs3 = read_messages(&path3);
    for t in ["/lp/estimate", "/tp/measurement", "/tp/control"] {
        assert_eq!(msgs3[t].len(), n.div_ceil(dec), "{t}");
        for (k, m) in msgs3[t].iter().enumerate() {
            assert_eq!(m, &msgs[t][k * dec], "{t} sample {k}");
        }
    }
    assert_eq!(msgs3["/lp/state"].len(), n / dec + 1);
    let plain = run_quiet(&controlled(1), None).unwrap();
    assert_eq!(plain.result.pantographs, report.result.pantographs);
    std::fs::remove_dir_all(&dir).unwrap();
}

/// Pantograph `p`'s analysed window [s].
fn report_window(s: &Scenario, p: usize) -> (f64, f64) {
    s.build().unwrap().plan.windows[p]
}

#[test]
fn random_delays_are_logged_within_their_range() {
    let mut s = controlled(1);
    let c = s.control.as_mut().unwrap();
    c.controller = ControllerKind::III;
    // An explicit gain (Controller I's order of magnitude, scaled down) skips the minute-long
    // III design; the delay check still uses the III range it states.
    c.gain = Some([-900.0, -50.0, -800.0, -25.0, -850.0, -10.0, -15.0]);
    c.delay.kind = DelayKind::Networked;
    c.delay.min_ms = Some(5.0);
    c.delay.max_ms = Some(25.0);
    let dir = temp_dir("random");
    let path = dir.join("run.mcap");
    let report = run_quiet(&s, Some(&path)).unwrap();
    let ctl = report.control.as_ref().unwrap();
    assert!(ctl.warnings.is_empty(), "{:?}", ctl.warnings);
    assert!(ctl.pantographs[0].design.gamma.is_nan());
    let msgs = read_messages(&path);
    let delays: Vec<f64> = msgs["/lp/control"]
        .iter()
        .map(|(_, v)| parse::<Control>(v).delay_s)
        .collect();
    assert!(delays.iter().all(|d| (0.005..=0.025).contains(d)));
    // Uniform on [5, 25] ms: mean 15 ms, σ = 20/√12 ms; 5 σ of the mean of n draws.
    let n = delays.len() as f64;
    let mean = delays.iter().sum::<f64>() / n;
    assert!(
        (mean - 0.015).abs() < 5.0 * 0.020 / 12f64.sqrt() / n.sqrt(),
        "mean delay {mean}"
    );
    std::fs::remove_dir_all(&dir).unwrap();
}

#[test]
fn a_delay_outside_the_design_range_is_rejected_on_request() {
    let mut s = controlled(1);
    let c = s.control.as_mut().unwrap();
    c.delay.kind = DelayKind::Fixed;
    c.delay.ms = Some(30.0);
    c.gain = Some([0.0; 7]);
    // Controller I (no delay) against a 30 ms actuator: a warning by default …
    let report = run_quiet(&s, None).unwrap();
    let w = &report.control.unwrap().warnings;
    assert_eq!(w.len(), 2);
    assert!(w[0].contains("outside controller I"), "{}", w[0]);
    // … bad input with delay_policy = "reject".
    s.control.as_mut().unwrap().delay_policy = dpcs::scenario::control::DelayPolicySetting::Reject;
    let err = run_quiet(&s, None).unwrap_err();
    assert!(err.is_bad_input(), "{err}");
    assert!(err.to_string().contains("outside controller I"), "{err}");
}

#[test]
fn diverging_controlled_run_leaves_a_readable_partial_log_and_an_error() {
    let dir = temp_dir("div");
    let path = dir.join("run.mcap");
    let mut scenario = controlled(1);
    common::diverge_part_way(&mut scenario);
    let err = run_quiet(&scenario, Some(&path)).unwrap_err();
    let (step, log) = common::divergence(err);
    assert!(step > 10, "diverged at step {step}");
    assert!(!path.exists());
    let partial = log.unwrap();
    let msgs = read_messages(&partial);
    // The loop acted on states 0..step−1 (then step `step` failed); so did the observer.
    for t in [
        "/lp/control",
        "/tp/estimate",
        "/tp/measurement",
        "/lp/contact_force",
    ] {
        assert_eq!(msgs[t].len() as u64, step, "{t}");
    }
    assert!(!msgs.contains_key("/run/metrics"));
    std::fs::remove_dir_all(&dir).unwrap();
}

#[test]
fn a_nominal_override_is_what_the_loop_assumes() {
    // The plant's head 10 % heavier than the SSS400+ the controller and estimator assume.
    let mut s = controlled(1);
    let mut plant = dpcs_core::pantograph::PantographParams::sss400plus();
    plant.stages[0].mass *= 1.1;
    for p in &mut s.pantographs {
        p.params = Some(plant.clone());
    }
    let c = s.control.as_mut().unwrap();
    c.nominal_preset = Some("sss400plus".into());
    c.gain = Some([0.0; 7]);
    let model = build_model(&s.build().unwrap()).unwrap();
    assert_eq!(
        model.config().pantographs[0].params.stages[0].mass,
        plant.stages[0].mass
    );
    let c = s.control.as_ref().unwrap();
    assert_eq!(
        nominal_pantograph(c, &s, 1).unwrap(),
        dpcs_core::pantograph::PantographParams::sss400plus()
    );
    closed_loop_for(&s, &model).unwrap().unwrap();
    // Both overrides at once, or an unknown preset, are bad input naming the key.
    let field = |e: RunError| match e {
        RunError::Config(dpcs_core::ConfigError::Invalid { field, .. }) => field,
        other => panic!("{other}"),
    };
    let mut both = s.clone();
    both.control.as_mut().unwrap().nominal_params = Some(plant);
    assert_eq!(
        field(closed_loop_for(&both, &model).unwrap_err()),
        "control.nominal_params"
    );
    let mut unknown = s.clone();
    unknown.control.as_mut().unwrap().nominal_preset = Some("sss500".into());
    assert_eq!(
        field(closed_loop_for(&unknown, &model).unwrap_err()),
        "control.nominal_preset"
    );
    // A perturbed plant with neither override is refused: the loop would otherwise be handed
    // the simulated collector itself. The message names both keys.
    let mut silent = s.clone();
    silent.control.as_mut().unwrap().nominal_preset = None;
    let e = closed_loop_for(&silent, &model).unwrap_err();
    let text = e.to_string();
    assert!(e.is_bad_input(), "{text}");
    assert!(
        text.contains("control.nominal_preset is invalid: pantographs[0] gives explicit params")
            && text.contains("control.nominal_params"),
        "{text}"
    );
    // Saying that the controller knows the plant as it is (the same params) is accepted.
    let mut known = silent.clone();
    known.control.as_mut().unwrap().nominal_params = Some(s.pantograph_params(0).unwrap());
    assert_eq!(
        nominal_pantograph(known.control.as_ref().unwrap(), &known, 0).unwrap(),
        s.pantograph_params(0).unwrap()
    );
}
