//! The `dpcs` binary: exit codes (0 ok, 1 run failed, 2 bad input), the JSON report, the run
//! log it writes, the presets listing.

mod common;

use std::path::PathBuf;
use std::process::Command;

fn dpcs() -> Command {
    Command::new(env!("CARGO_BIN_EXE_dpcs"))
}

fn temp_dir(tag: &str) -> PathBuf {
    let dir = std::env::temp_dir().join(format!("dpcs-cli-{tag}-{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    dir
}

/// One pantograph on 4 spans with 1 m elements: 1.3 s simulated.
const SMALL: &str = "speed_kmh = 360\n[catenary]\nn_spans = 4\nelement_length_m = 1.0\n[[pantographs]]\n[passage]\nanalysed_spans = 2\n";

#[test]
fn run_prints_json_metrics_and_writes_the_log() {
    let dir = temp_dir("run");
    let file = dir.join("small.toml");
    std::fs::write(&file, SMALL).unwrap();
    let mcap = dir.join("out.mcap");
    let out = dpcs()
        .arg("run")
        .arg(&file)
        .arg("--mcap")
        .arg(&mcap)
        .arg("--json")
        .output()
        .unwrap();
    assert_eq!(
        out.status.code(),
        Some(0),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
    let v: serde_json::Value = serde_json::from_slice(&out.stdout).unwrap();
    assert_eq!(v["steps"], 1300);
    assert_eq!(v["pantographs"].as_array().unwrap().len(), 1);
    assert_eq!(v["pantographs"][0]["label"], "/lp");
    // Mean contact force near the static lift plus aerodynamic uplift (70 N + DSA380 fit at
    // 360 km/h ≈ 123 N + frame dynamics): a sanity range, not a reference value.
    let mean = v["pantographs"][0]["metrics"]["mean"].as_f64().unwrap();
    assert!((100.0..300.0).contains(&mean), "mean {mean}");
    assert!(mcap.exists());
    let bytes = std::fs::read(&mcap).unwrap();
    let n = mcap::MessageStream::new(&bytes)
        .unwrap()
        .filter(|m| m.as_ref().unwrap().channel.topic == "/lp/contact_force")
        .count();
    assert_eq!(n, 1301);
    // The table form succeeds too and names the pantograph.
    let out = dpcs().arg("run").arg(&file).output().unwrap();
    assert_eq!(out.status.code(), Some(0));
    assert!(String::from_utf8_lossy(&out.stdout).contains("/lp"));
    std::fs::remove_dir_all(&dir).unwrap();
}

#[test]
fn bad_input_exits_with_2_and_names_the_problem() {
    let dir = temp_dir("bad");
    let unknown = dir.join("unknown.toml");
    std::fs::write(&unknown, format!("{SMALL}wibble = 3\n")).unwrap();
    let out = dpcs().arg("run").arg(&unknown).output().unwrap();
    assert_eq!(out.status.code(), Some(2));
    let err = String::from_utf8_lossy(&out.stderr);
    assert!(err.contains("wibble") && err.contains("line 8"), "{err}");

    let range = dir.join("range.toml");
    std::fs::write(&range, SMALL.replace("speed_kmh = 360", "speed_kmh = -5")).unwrap();
    let out = dpcs().arg("run").arg(&range).output().unwrap();
    assert_eq!(out.status.code(), Some(2));
    assert!(String::from_utf8_lossy(&out.stderr).contains("speed_kmh"));

    let out = dpcs()
        .arg("run")
        .arg(dir.join("missing.toml"))
        .output()
        .unwrap();
    assert_eq!(out.status.code(), Some(2));
    let out = dpcs().arg("frobnicate").output().unwrap();
    assert_eq!(out.status.code(), Some(2)); // clap's usage error
    std::fs::remove_dir_all(&dir).unwrap();
}

#[test]
fn diverging_run_exits_with_1_and_leaves_the_partial_log() {
    let dir = temp_dir("div");
    let file = dir.join("div.toml");
    // A 1 µm divergence limit: the static deflection already exceeds it at the first step.
    std::fs::write(
        &file,
        format!("{SMALL}[integrator]\ndivergence_limit_m = 1e-6\n"),
    )
    .unwrap();
    let mcap = dir.join("div.mcap");
    let out = dpcs()
        .arg("run")
        .arg(&file)
        .arg("--mcap")
        .arg(&mcap)
        .output()
        .unwrap();
    assert_eq!(out.status.code(), Some(1));
    let err = String::from_utf8_lossy(&out.stderr);
    assert!(
        err.contains("diverged at step 1") && err.contains("div.partial.mcap"),
        "{err}"
    );
    assert!(!mcap.exists());
    let bytes = std::fs::read(dir.join("div.partial.mcap")).unwrap();
    assert_eq!(mcap::MessageStream::new(&bytes).unwrap().count(), 3); // the initial sample
    std::fs::remove_dir_all(&dir).unwrap();
}

#[test]
fn presets_lists_every_preset_with_provenance() {
    let out = dpcs().arg("presets").output().unwrap();
    assert_eq!(out.status.code(), Some(0));
    let text = String::from_utf8_lossy(&out.stdout);
    for name in dpcs::scenario::CATENARY_PRESETS
        .iter()
        .chain(&dpcs::scenario::PANTOGRAPH_PRESETS)
    {
        let line = text
            .lines()
            .find(|l| l.trim_start().starts_with(name))
            .unwrap();
        assert!(line.contains('['), "no provenance tag for {name}: {line}");
    }
}

#[test]
fn controlled_run_reports_the_loop_and_bad_control_values_exit_2() {
    let dir = temp_dir("control");
    let file = dir.join("controlled.toml");
    let controlled =
        format!("{SMALL}[control]\ncontroller = \"I\"\n[control.delay]\nkind = \"none\"\n");
    std::fs::write(&file, &controlled).unwrap();
    let mcap = dir.join("out.mcap");
    let out = dpcs()
        .args(["run", file.to_str().unwrap(), "--json", "--mcap"])
        .arg(&mcap)
        .output()
        .unwrap();
    assert_eq!(
        out.status.code(),
        Some(0),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
    let v: serde_json::Value = serde_json::from_slice(&out.stdout).unwrap();
    let c = &v["control"]["pantographs"][0];
    assert_eq!(c["label"], "/lp");
    assert_eq!(c["design"]["gain"].as_array().unwrap().len(), 7);
    assert_eq!(c["commands"], 1300);
    let bytes = std::fs::read(&mcap).unwrap();
    let n = mcap::MessageStream::new(&bytes)
        .unwrap()
        .filter(|m| m.as_ref().unwrap().channel.topic == "/lp/control")
        .count();
    assert_eq!(n, 1300);

    let bad = dir.join("bad.toml");
    std::fs::write(&bad, format!("{controlled}ms = -1\n")).unwrap();
    let out = dpcs().arg("run").arg(&bad).output().unwrap();
    assert_eq!(out.status.code(), Some(2));
    let err = String::from_utf8_lossy(&out.stderr);
    assert!(err.contains("control.delay.ms"), "{err}");
    std::fs::remove_dir_all(&dir).unwrap();
}

#[test]
fn sigint_and_sigterm_stop_the_run_with_128_plus_the_signal_and_a_partial_log() {
    for (signal, code) in [("TERM", 143), ("INT", 130)] {
        let dir = temp_dir(&format!("sig{signal}"));
        // The default run at 40 km/h: 239 chunks of 256 steps, one progress line (≈ 28 bytes)
        // each. The child's stderr is a pipe shrunk to one page, so the child blocks after
        // about 146 lines until this test reads on, which it does only after signalling: the
        // run cannot reach its end before the signal, however fast the machine.
        let file = dir.join("slow.toml");
        std::fs::write(&file, "speed_kmh = 40.0\n").unwrap();
        let mcap = dir.join("run.mcap");
        let partial = dir.join("run.partial.mcap");
        let mut child = dpcs()
            .arg("run")
            .arg(&file)
            .arg("--mcap")
            .arg(&mcap)
            .args(["--progress", "lines"])
            .stdout(std::process::Stdio::piped())
            .stderr(std::process::Stdio::piped())
            .spawn()
            .unwrap();
        let stderr_pipe = child.stderr.take().unwrap();
        {
            use std::os::fd::AsRawFd;
            // SAFETY: fcntl on a pipe descriptor this process owns; F_SETPIPE_SZ takes an int.
            let set = unsafe { libc::fcntl(stderr_pipe.as_raw_fd(), libc::F_SETPIPE_SZ, 4096) };
            assert_eq!(
                set,
                4096,
                "F_SETPIPE_SZ: {}",
                std::io::Error::last_os_error()
            );
        }
        let mut stderr_lines = std::io::BufReader::new(stderr_pipe);
        // Signal once the child reports its first chunk: the log is open and stepping runs.
        let mut first = String::new();
        std::io::BufRead::read_line(&mut stderr_lines, &mut first).unwrap();
        assert!(first.starts_with("step 256/61200 "), "{first}");
        let sent = Command::new("kill")
            .arg(format!("-{signal}"))
            .arg(child.id().to_string())
            .status()
            .unwrap();
        assert!(sent.success());
        let mut stderr = String::new();
        std::io::Read::read_to_string(&mut stderr_lines, &mut stderr).unwrap();
        let status = child.wait().unwrap();
        assert_eq!(status.code(), Some(code), "SIG{signal}: {stderr}");
        // It stopped at a chunk boundary after the first report, before the end.
        let stopped: u64 = stderr
            .split("interrupted at step ")
            .nth(1)
            .and_then(|rest| rest.split_whitespace().next())
            .and_then(|k| k.parse().ok())
            .unwrap_or_else(|| panic!("no 'interrupted at step K' in {stderr}"));
        assert!(
            stopped >= 256 && stopped.is_multiple_of(256) && stopped < 61200,
            "{stderr}"
        );
        assert!(stderr.contains(&partial.display().to_string()), "{stderr}");
        assert!(
            !mcap.exists(),
            "an interrupted run must not get the final name"
        );
        let log = common::read_log(&partial);
        assert_eq!(log.metadata["dpcs.status"]["status"], "aborted");
        assert!(log.metadata["dpcs.status"]["reason"].starts_with("interrupted at step"));
        assert!(!log.messages["/lp/contact_force"].is_empty());
        std::fs::remove_dir_all(&dir).unwrap();
    }
}

#[test]
#[ignore = "mounts a 16 KiB tmpfs, which needs root: scripts/test.sh runs it as root with --include-ignored"]
fn a_full_disk_fails_the_run_with_exit_1_and_leaves_no_file() {
    let dir = temp_dir("full");
    let file = dir.join("small.toml");
    std::fs::write(&file, SMALL).unwrap();
    let mnt = dir.join("mnt");
    std::fs::create_dir_all(&mnt).unwrap();
    let mounted = Command::new("mount")
        .args(["-t", "tmpfs", "-o", "size=16k", "tmpfs"])
        .arg(&mnt)
        .stderr(std::process::Stdio::null())
        .status()
        .is_ok_and(|s| s.success());
    assert!(
        mounted,
        "cannot mount a 16 KiB tmpfs on {} (this test needs root)",
        mnt.display()
    );
    let out = dpcs()
        .arg("run")
        .arg(&file)
        .arg("--mcap")
        .arg(mnt.join("run.mcap"))
        .output()
        .unwrap();
    let listing: Vec<_> = std::fs::read_dir(&mnt)
        .unwrap()
        .map(|e| e.unwrap().file_name())
        .collect();
    let unmounted = Command::new("umount")
        .arg(&mnt)
        .status()
        .is_ok_and(|s| s.success());
    let stderr = String::from_utf8_lossy(&out.stderr);
    assert_eq!(out.status.code(), Some(1), "{stderr}");
    assert!(stderr.contains("No space left"), "{stderr}");
    assert!(listing.is_empty(), "left on the full disk: {listing:?}");
    assert!(unmounted);
    std::fs::remove_dir_all(&dir).unwrap();
}

#[test]
fn report_prints_the_static_design_figures_of_the_scenario_catenary() {
    let file = concat!(
        env!("CARGO_MANIFEST_DIR"),
        "/examples/scenarios/en50318.toml"
    );
    let out = dpcs()
        .arg("report")
        .arg(file)
        .arg("--json")
        .output()
        .unwrap();
    assert_eq!(
        out.status.code(),
        Some(0),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
    let v: serde_json::Value = serde_json::from_slice(&out.stdout).unwrap();
    // The formulas of docs/design-report.md from the preset's raw wire data at 300 km/h.
    let p = dpcs::scenario::catenary_preset("en50318_2002").unwrap();
    let (tc, rc) = (p.contact_wire.tension, p.contact_wire.density);
    let (tm, rm) = (p.messenger_wire.tension, p.messenger_wire.density);
    let c = (tc / rc).sqrt();
    let speed = 300.0 / 3.6;
    let alpha = (c - speed) / (c + speed);
    let r = (tc * rc).sqrt() / ((tc * rc).sqrt() + (tm * rm).sqrt());
    let w = &v["waves"];
    let get = |x: &serde_json::Value| x.as_f64().unwrap();
    assert!((get(&w["contact_wire"]["wave_speed_m_s"]) - c).abs() < 1e-9);
    assert!((get(&w["doppler_factor"]) - alpha).abs() < 1e-12);
    assert!((get(&w["reflection_coefficient"]) - r).abs() < 1e-12);
    assert!((get(&w["amplification_coefficient"]) - r / alpha).abs() < 1e-12);
    // 300 km/h against c = 121.7 m/s: v/c = 0.68, under the 0.7 guideline.
    assert!(w["warnings"].as_array().unwrap().is_empty());
    let e = &v["elasticity"];
    let eps = get(&e["non_uniformity"]);
    let (emax, emin) = (get(&e["max_m_per_n"]), get(&e["min_m_per_n"]));
    assert!((eps - (emax - emin) / (emax + emin)).abs() < 1e-15 && eps > 0.0);
    assert_eq!(e["x_m"].as_array().unwrap().len(), 201);
    // The table form names the figures; a bad scenario exits with 2.
    let out = dpcs().arg("report").arg(file).output().unwrap();
    let text = String::from_utf8_lossy(&out.stdout);
    assert!(
        text.contains("Doppler") && text.contains("non-uniformity"),
        "{text}"
    );
    let dir = temp_dir("report");
    let bad = dir.join("bad.toml");
    std::fs::write(
        &bad,
        "speed_kmh = 500\n[catenary]\npreset = \"en50318_2002\"\n",
    )
    .unwrap();
    let out = dpcs().arg("report").arg(&bad).output().unwrap();
    assert_eq!(out.status.code(), Some(2));
    assert!(String::from_utf8_lossy(&out.stderr).contains("speed_kmh"));
}
