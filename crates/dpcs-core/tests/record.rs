//! Round trip of the MCAP recorder through the mcap crate's reader: channel set, message counts,
//! values, metadata, the naming rule (temporary → final or partial) and bad input.

mod common;
use common::{listing, scratch};

use std::collections::BTreeMap;
use std::path::Path;

use dpcs_core::metrics::{ContactForceStats, En50318Metrics};
use dpcs_core::record::{
    CatenaryUplift, ContactForce, Control, Estimate, Measurement, PantographMetrics,
    PantographState, RecordError, RecordMessage, Recorder, RunMetrics, METRICS_TOPIC,
    SCENARIO_METADATA, STATUS_METADATA, UPLIFT_TOPIC,
};
use serde_json::Value;

/// All messages of a file grouped by topic: (log_time, JSON), in file order.
fn read_messages(path: &Path) -> BTreeMap<String, Vec<(u64, Value)>> {
    let bytes = std::fs::read(path).unwrap();
    let mut out: BTreeMap<String, Vec<(u64, Value)>> = BTreeMap::new();
    for m in mcap::MessageStream::new(&bytes).unwrap() {
        let m = m.unwrap();
        assert_eq!(m.channel.message_encoding, "json");
        let schema = m
            .channel
            .schema
            .as_ref()
            .expect("every channel has a schema");
        assert_eq!(schema.encoding, "jsonschema");
        serde_json::from_slice::<Value>(&schema.data).expect("schema is JSON");
        out.entry(m.channel.topic.clone())
            .or_default()
            .push((m.log_time, serde_json::from_slice(&m.data).unwrap()));
    }
    out
}

/// Metadata records by name.
fn read_metadata(path: &Path) -> BTreeMap<String, BTreeMap<String, String>> {
    let bytes = std::fs::read(path).unwrap();
    let summary = mcap::Summary::read(&bytes)
        .unwrap()
        .expect("summary present");
    summary
        .metadata_indexes
        .iter()
        .map(|i| {
            let m = mcap::read::metadata(&bytes, i).unwrap();
            (m.name, m.metadata)
        })
        .collect()
}

const STEPS: usize = 2000;
const DT: f64 = 2e-4;
const STATE_EVERY: usize = 5;

fn force(p: usize, k: usize) -> f64 {
    110.0 + 30.0 * ((k as f64) * 0.013 + p as f64).sin() + 1e-7 * k as f64
}

#[test]
fn a_synthetic_run_reads_back_with_the_mcap_crate() {
    let dir = scratch("record", "roundtrip");
    let path = dir.join("run.mcap");
    let scenario = r#"{"catenary":"wuhan_guangzhou","speed_kmh":360.0,"pantographs":2}"#;
    let mut rec = Recorder::create(&path, scenario).unwrap();
    let pans = [
        rec.pantograph_channels("/lp").unwrap(),
        rec.pantograph_channels("/tp").unwrap(),
    ];
    let uplift = rec.uplift_channel().unwrap();
    for k in 0..STEPS {
        let t = k as f64 * DT;
        for (p, ch) in pans.iter().enumerate() {
            let f = force(p, k);
            rec.write(
                ch.contact_force,
                t,
                &ContactForce {
                    force_n: f,
                    x_m: 100.0 * t,
                },
            )
            .unwrap();
            rec.write(
                ch.control,
                t,
                &Control {
                    command_n: -f / 10.0,
                    saturated_n: -f / 10.0,
                    applied_n: -f / 11.0,
                    delay_s: 0.03,
                    feedforward_n: 0.0,
                },
            )
            .unwrap();
            rec.write(
                ch.measurement,
                t,
                &Measurement {
                    y: vec![f, 0.01 * t],
                    arrived: vec![k % 7 != 0; 2],
                    force_n: f,
                    force_arrived: k % 7 != 0,
                },
            )
            .unwrap();
            if k % STATE_EVERY == 0 {
                rec.write(
                    ch.state,
                    t,
                    &PantographState {
                        displacement_m: vec![1e-3 * t, 2e-3 * t, 3e-3 * t],
                        velocity_m_s: vec![1e-3, 2e-3, 3e-3],
                    },
                )
                .unwrap();
                rec.write(ch.estimate, t, &Estimate { state: vec![t; 7] })
                    .unwrap();
            }
        }
        if k % STATE_EVERY == 0 {
            rec.write(
                uplift,
                t,
                &CatenaryUplift {
                    uplift_m: vec![0.05 * t, -0.01],
                },
            )
            .unwrap();
        }
    }
    let lp_force: Vec<f64> = (0..STEPS).map(|k| force(0, k)).collect();
    let stats = ContactForceStats::compute(&lp_force).unwrap();
    let metrics = RunMetrics {
        sim_s: STEPS as f64 * DT,
        wall_s: 0.5,
        steps: STEPS as u64,
        pantographs: vec![PantographMetrics {
            pantograph: "/lp".into(),
            metrics: En50318Metrics::new(&stats, None),
        }],
    };
    rec.write_run_metrics(STEPS as f64 * DT, &metrics).unwrap();
    assert_eq!(rec.message_count(pans[0].contact_force), STEPS as u64);
    // Nothing carries the final name before the run is finished.
    assert!(!path.exists());
    assert_eq!(rec.finish().unwrap(), path);
    assert_eq!(listing(&dir), ["run.mcap"]);

    let msgs = read_messages(&path);
    let mut topics: Vec<&str> = msgs.keys().map(|s| s.as_str()).collect();
    topics.sort_unstable();
    let mut want = vec![UPLIFT_TOPIC, METRICS_TOPIC];
    for p in ["/lp", "/tp"] {
        for s in [
            "contact_force",
            "state",
            "estimate",
            "measurement",
            "control",
        ] {
            want.push(Box::leak(format!("{p}/{s}").into_boxed_str()));
        }
    }
    want.sort_unstable();
    assert_eq!(topics, want);

    let decimated = STEPS.div_ceil(STATE_EVERY);
    for p in ["/lp", "/tp"] {
        assert_eq!(msgs[&format!("{p}/contact_force")].len(), STEPS);
        assert_eq!(msgs[&format!("{p}/control")].len(), STEPS);
        assert_eq!(msgs[&format!("{p}/measurement")].len(), STEPS);
        assert_eq!(msgs[&format!("{p}/state")].len(), decimated);
        assert_eq!(msgs[&format!("{p}/estimate")].len(), decimated);
    }
    assert_eq!(msgs[UPLIFT_TOPIC].len(), decimated);
    assert_eq!(msgs[METRICS_TOPIC].len(), 1);

    // Values and log times equal what was written (exact: ryu prints round-trip digits).
    for (p, prefix) in ["/lp", "/tp"].iter().enumerate() {
        for (k, (log_time, v)) in msgs[&format!("{prefix}/contact_force")].iter().enumerate() {
            assert_eq!(*log_time, (k as f64 * DT * 1e9).round() as u64);
            assert_eq!(v["force_n"].as_f64().unwrap(), force(p, k));
        }
        for (k, (_, v)) in msgs[&format!("{prefix}/measurement")].iter().enumerate() {
            assert_eq!(v["force_arrived"].as_bool().unwrap(), k % 7 != 0);
            let arrived = v["arrived"].as_array().unwrap();
            assert_eq!(arrived.len(), 2);
            assert!(arrived.iter().all(|a| a.as_bool() == Some(k % 7 != 0)));
        }
    }
    let (t_end, m) = &msgs[METRICS_TOPIC][0];
    assert_eq!(*t_end, (STEPS as f64 * DT * 1e9).round() as u64);
    let back: RunMetrics = serde_json::from_value(m.clone()).unwrap();
    assert_eq!(back, metrics);

    let meta = read_metadata(&path);
    assert_eq!(meta[SCENARIO_METADATA]["json"], scenario);
    assert_eq!(meta[STATUS_METADATA]["status"], "finished");
    std::fs::remove_dir_all(&dir).unwrap();
}

#[test]
fn a_run_dropped_mid_way_leaves_a_readable_partial_file() {
    let dir = scratch("record", "drop");
    let path = dir.join("run.mcap");
    let written = 1234;
    let outcome = std::panic::catch_unwind(|| {
        let mut rec = Recorder::create(&path, "{}").unwrap();
        let lp = rec.pantograph_channels("/lp").unwrap();
        for k in 0..10_000 {
            if k == written {
                panic!("simulated divergence at step {k}");
            }
            let f = force(0, k);
            rec.write(
                lp.contact_force,
                k as f64 * DT,
                &ContactForce {
                    force_n: f,
                    x_m: 0.0,
                },
            )
            .unwrap();
        }
    });
    assert!(outcome.is_err());
    // The requested name is reserved for finished runs; the temporary file is gone.
    assert_eq!(listing(&dir), ["run.partial.mcap"]);
    let partial = dir.join("run.partial.mcap");
    let msgs = read_messages(&partial);
    let forces = &msgs["/lp/contact_force"];
    assert_eq!(forces.len(), written);
    for (k, (_, v)) in forces.iter().enumerate() {
        assert_eq!(v["force_n"].as_f64().unwrap(), force(0, k));
    }
    let meta = read_metadata(&partial);
    assert_eq!(meta[STATUS_METADATA]["status"], "aborted");
    std::fs::remove_dir_all(&dir).unwrap();
}

#[test]
fn abort_records_the_reason_under_the_partial_name() {
    let dir = scratch("record", "abort");
    let path = dir.join("diverged.mcap");
    let mut rec = Recorder::create(&path, "{}").unwrap();
    let ch = rec
        .channel_for::<ContactForce>("/lp/contact_force")
        .unwrap();
    rec.write(
        ch,
        0.0,
        &ContactForce {
            force_n: 1.0,
            x_m: 0.0,
        },
    )
    .unwrap();
    let reason = "diverged at t = 1.234 s, dof 812";
    let out = rec.abort(reason).unwrap();
    assert_eq!(out, dir.join("diverged.partial.mcap"));
    assert_eq!(listing(&dir), ["diverged.partial.mcap"]);
    assert_eq!(read_metadata(&out)[STATUS_METADATA]["reason"], reason);
    assert_eq!(read_messages(&out)["/lp/contact_force"].len(), 1);
    std::fs::remove_dir_all(&dir).unwrap();
}

#[test]
fn finishing_replaces_an_old_file_only_at_the_rename() {
    let dir = scratch("record", "rename");
    let path = dir.join("run.mcap");
    std::fs::write(&path, b"old contents").unwrap();
    let mut rec = Recorder::create(&path, "{}").unwrap();
    let temp = rec.temp_path().to_path_buf();
    assert_eq!(
        temp.parent(),
        path.parent(),
        "temporary file is in the same directory"
    );
    let ch = rec
        .channel_for::<ContactForce>("/lp/contact_force")
        .unwrap();
    for k in 0..100 {
        rec.write(
            ch,
            k as f64 * DT,
            &ContactForce {
                force_n: 5.0,
                x_m: 0.0,
            },
        )
        .unwrap();
    }
    // While recording, readers of the final name still see the old file, untouched.
    assert!(temp.exists());
    assert_eq!(std::fs::read(&path).unwrap(), b"old contents");
    rec.finish().unwrap();
    assert!(!temp.exists());
    assert_eq!(read_messages(&path)["/lp/contact_force"].len(), 100);
    assert_eq!(listing(&dir), ["run.mcap"]);
    std::fs::remove_dir_all(&dir).unwrap();
}

#[test]
fn schemas_describe_the_serialised_messages() {
    fn check<T: RecordMessage>(sample: &T) {
        let schema = T::json_schema();
        let v = serde_json::to_value(sample).unwrap();
        let obj = v.as_object().unwrap();
        let props = schema["properties"].as_object().unwrap();
        let mut keys: Vec<&String> = obj.keys().collect();
        let mut names: Vec<&String> = props.keys().collect();
        keys.sort();
        names.sort();
        assert_eq!(keys, names, "{}", T::SCHEMA_NAME);
        for (k, val) in obj {
            let ty = &props[k]["type"];
            let ok = |t: &str| match t {
                "number" => val.is_number(),
                "integer" => val.is_u64() || val.is_i64(),
                "boolean" => val.is_boolean(),
                "array" => val.is_array(),
                "string" => val.is_string(),
                "null" => val.is_null(),
                _ => false,
            };
            let fits = match ty {
                Value::String(t) => ok(t),
                Value::Array(ts) => ts.iter().any(|t| ok(t.as_str().unwrap())),
                _ => false,
            };
            assert!(fits, "{}.{k} = {val} does not fit {ty}", T::SCHEMA_NAME);
        }
    }
    check(&ContactForce {
        force_n: 1.0,
        x_m: 2.0,
    });
    check(&PantographState {
        displacement_m: vec![0.0],
        velocity_m_s: vec![0.0],
    });
    check(&Estimate { state: vec![1.0] });
    check(&Measurement {
        y: vec![1.0],
        arrived: vec![true],
        force_n: 150.0,
        force_arrived: false,
    });
    check(&Control {
        command_n: 1.0,
        saturated_n: 1.0,
        applied_n: 0.5,
        delay_s: 0.03,
        feedforward_n: 0.0,
    });
    check(&CatenaryUplift {
        uplift_m: vec![0.05],
    });
    check(&RunMetrics {
        sim_s: 1.0,
        wall_s: 0.1,
        steps: 10,
        pantographs: vec![],
    });
}

#[test]
fn bad_input_gives_typed_errors() {
    let dir = scratch("record", "bad");
    let path = dir.join("bad.mcap");
    assert!(matches!(
        Recorder::create(&path, "{not json"),
        Err(RecordError::InvalidJson { ref field, .. }) if field == "scenario_json"
    ));
    assert!(matches!(
        Recorder::create(dir.join("missing-dir").join("x.mcap"), "{}"),
        Err(RecordError::Io { .. })
    ));
    let mut rec = Recorder::create(&path, "{}").unwrap();
    assert!(matches!(
        rec.channel("lp/force", "x", "{}"),
        Err(RecordError::InvalidTopic { .. })
    ));
    let ch = rec.channel("/lp/force", "x", "{}").unwrap();
    assert!(matches!(
        rec.channel("/lp/force", "x", "{}"),
        Err(RecordError::DuplicateTopic { .. })
    ));
    assert!(matches!(
        rec.channel("/lp/other", "x", "{oops"),
        Err(RecordError::InvalidJson { .. })
    ));
    for t in [-1e-9, f64::NAN, f64::INFINITY, 2e10] {
        assert!(matches!(
            rec.write(ch, t, &1.0),
            Err(RecordError::InvalidTime { ref topic, .. }) if topic == "/lp/force"
        ));
    }
    let non_string_keys = BTreeMap::from([((1, 2), 3.0)]);
    assert!(matches!(
        rec.write(ch, 0.0, &non_string_keys),
        Err(RecordError::Serialize { .. })
    ));
    // A handle from a recorder with more channels.
    let mut other = Recorder::create(dir.join("other.mcap"), "{}").unwrap();
    other.channel("/a", "x", "{}").unwrap();
    let foreign = other.channel("/b", "x", "{}").unwrap();
    assert!(matches!(
        rec.write(foreign, 0.0, &1.0),
        Err(RecordError::UnknownChannel { .. })
    ));
    // The bad writes left the file usable.
    rec.write(ch, 0.5, &2.0).unwrap();
    rec.finish().unwrap();
    other.finish().unwrap();
    assert_eq!(
        read_messages(&path)["/lp/force"],
        vec![(500_000_000, Value::from(2.0))]
    );
    std::fs::remove_dir_all(&dir).unwrap();
}
