//! A run stopped by a signal: SIGINT or SIGTERM halfway through `demo` leaves a finished MCAP log
//! (read back by the `mcap` crate, summary and all), the telemetry and the report, and a
//! non-zero exit; SIGKILL leaves a log whose chunks up to the last flush (once a second) read
//! back to the torn tail.
#![allow(clippy::unwrap_used, clippy::print_stdout)] // tests, benches and examples may

use std::collections::BTreeMap;
use std::path::Path;
use std::process::{Child, Command, Stdio};
use std::time::{Duration, Instant};

fn start_demo(out: &Path) -> Child {
    Command::new(env!("CARGO_BIN_EXE_seagrasp"))
        .args(["demo", "--json", "--out"])
        .arg(out)
        .stdout(Stdio::piped())
        .stderr(Stdio::piped())
        .spawn()
        .unwrap()
}

/// Waits until the demo has written a few chunks of its log (so it is mid-mission), at most
/// 60 s.
fn wait_for_log(out: &Path, bytes: u64) {
    let t0 = Instant::now();
    while t0.elapsed() < Duration::from_secs(60) {
        if std::fs::metadata(out.join("run.mcap")).is_ok_and(|m| m.len() > bytes) {
            return;
        }
        std::thread::sleep(Duration::from_millis(50));
    }
    panic!("the demo wrote no log in 60 s");
}

fn signal(child: &Child, sig: libc::c_int) {
    let pid = libc::pid_t::try_from(child.id()).unwrap();
    // SAFETY: kill(2) on our own child's pid; no memory is shared.
    assert_eq!(unsafe { libc::kill(pid, sig) }, 0);
}

/// Messages per topic of an MCAP file read linearly; with `torn`, up to where it breaks.
fn topics(bytes: &[u8], torn: bool) -> (BTreeMap<String, usize>, u64) {
    let opts = if torn {
        enumset::EnumSet::only(mcap::read::Options::IgnoreEndMagic)
    } else {
        enumset::EnumSet::empty()
    };
    let mut counts = BTreeMap::new();
    let mut last_ns = 0u64;
    for m in mcap::MessageStream::new_with_options(bytes, opts).unwrap() {
        match m {
            Ok(m) => {
                *counts.entry(m.channel.topic.clone()).or_insert(0) += 1;
                last_ns = last_ns.max(m.log_time);
            }
            Err(e) if torn => {
                println!("torn tail: {e}");
                break;
            }
            Err(e) => panic!("unreadable MCAP: {e}"),
        }
    }
    (counts, last_ns)
}

#[test]
fn sigint_and_sigterm_finish_the_files() {
    for sig in [libc::SIGINT, libc::SIGTERM] {
        let dir =
            std::env::temp_dir().join(format!("seagrasp-interrupt-{}-{sig}", std::process::id()));
        let _ = std::fs::remove_dir_all(&dir);
        let child = start_demo(&dir);
        wait_for_log(&dir, 4 << 20);
        signal(&child, sig);
        let out = child.wait_with_output().unwrap();
        let stderr = String::from_utf8_lossy(&out.stderr);
        assert_eq!(out.status.code(), Some(130), "{stderr}");
        assert!(stderr.contains("interrupted by a signal"), "{stderr}");
        // The report, on disk and on stdout, says what happened.
        let report: serde_json::Value =
            serde_json::from_str(&std::fs::read_to_string(dir.join("report.json")).unwrap())
                .unwrap();
        assert_eq!(report["ok"], false);
        assert!(report["error"].as_str().unwrap().contains("interrupted"));
        let stdout: serde_json::Value = serde_json::from_slice(&out.stdout).unwrap();
        assert_eq!(stdout["sim_time_s"], report["sim_time_s"]);
        let sim_s = report["sim_time_s"].as_f64().unwrap();
        assert!(sim_s > 0.5, "stopped at {sim_s} s");
        // The telemetry holds every tick up to the stop (50 Hz).
        let telemetry = std::fs::read_to_string(dir.join("telemetry.csv")).unwrap();
        let rows = telemetry.lines().count() - 1;
        assert!(
            (rows as f64 - 50.0 * sim_s).abs() < 3.0,
            "{rows} rows for {sim_s} s"
        );
        // The log is a complete MCAP file: a summary, and messages up to the stop.
        let bytes = std::fs::read(dir.join("run.mcap")).unwrap();
        assert!(mcap::Summary::read(&bytes).unwrap().is_some());
        let (counts, last_ns) = topics(&bytes, false);
        println!("signal {sig}: stopped at {sim_s:.1} s; {counts:?}");
        assert!(counts.len() >= 3, "{counts:?}");
        assert!((last_ns as f64 * 1e-9 - sim_s).abs() < 0.2);
        std::fs::remove_dir_all(&dir).unwrap();
    }
}

#[test]
fn sigkill_leaves_a_log_readable_to_its_last_flush() {
    let dir = std::env::temp_dir().join(format!("seagrasp-kill-{}", std::process::id()));
    let _ = std::fs::remove_dir_all(&dir);
    let child = start_demo(&dir);
    wait_for_log(&dir, 4 << 20);
    // Let it run 2 s more: at least one flush after the first chunks.
    std::thread::sleep(Duration::from_secs(2));
    let before = std::fs::metadata(dir.join("run.mcap")).unwrap().len();
    signal(&child, libc::SIGKILL);
    let out = child.wait_with_output().unwrap();
    assert_eq!(out.status.code(), None, "killed by a signal");
    let bytes = std::fs::read(dir.join("run.mcap")).unwrap();
    assert!(bytes.len() as u64 >= before);
    let (counts, last_ns) = topics(&bytes, true);
    println!(
        "killed: {} bytes, recovered {counts:?} up to {:.1} s",
        bytes.len(),
        last_ns as f64 * 1e-9
    );
    assert!(counts.len() >= 3, "{counts:?}");
    assert!(counts.values().sum::<usize>() > 100);
    std::fs::remove_dir_all(&dir).unwrap();
}
