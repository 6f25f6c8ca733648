//! `demo --live`: a real WebSocket client (`tests/live_client.py`: the `websockets` package and
//! Google's `protobuf`) subscribes to every channel the Foxglove server advertises, on the
//! loopback, and decodes every message of every topic while the run goes; it measures messages
//! per second and latency (arrival minus the wall time stamped in `/live/wall_clock`). Built
//! with the `live` feature (what `.ci/run` tests); without it, `--live` is refused by name.
#![allow(clippy::unwrap_used, clippy::print_stdout)] // tests, benches and examples may

mod common;

/// Runs `seagrasp ARGS --live 127.0.0.1:PORT --live-wait-s 60` (a free port) with the Python
/// client connected; returns the run's stdout and the client's JSON report (`None`: a skip).
#[cfg(feature = "live")]
fn with_client(test: &str, args: &[&str]) -> Option<(Vec<u8>, serde_json::Value)> {
    use std::process::{Command, Stdio};
    let py = common::python_with(test, "websockets, google.protobuf")?;
    let port = std::net::TcpListener::bind("127.0.0.1:0")
        .unwrap()
        .local_addr()
        .unwrap()
        .port();
    let addr = format!("127.0.0.1:{port}");
    let run = Command::new(env!("CARGO_BIN_EXE_seagrasp"))
        .args(args)
        .args(["--live", &addr, "--live-wait-s", "60"])
        .stdout(Stdio::piped())
        .stderr(Stdio::null())
        .spawn()
        .unwrap();
    let script = std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join("tests/live_client.py");
    let client = Command::new(py)
        .arg(script)
        .arg(port.to_string())
        .arg("180")
        .output()
        .unwrap();
    let out = run.wait_with_output().unwrap();
    assert!(out.status.success(), "seagrasp {args:?} failed");
    assert!(
        client.status.success(),
        "client: {}",
        String::from_utf8_lossy(&client.stderr)
    );
    let v: serde_json::Value = serde_json::from_slice(&client.stdout).unwrap();
    assert_eq!(v["subprotocol"], "foxglove.sdk.v1");
    Some((out.stdout, v))
}

#[cfg(feature = "live")]
#[test]
fn a_live_client_decodes_every_topic_while_the_demo_runs() {
    use std::collections::BTreeMap;
    let dir = std::env::temp_dir().join(format!("seagrasp-live-{}", std::process::id()));
    let _ = std::fs::remove_dir_all(&dir);
    let d = dir.to_str().unwrap();
    let Some((_, v)) = with_client(
        "a_live_client_decodes_every_topic_while_the_demo_runs",
        &["demo", "--out", d, "--frame-interval-s", "10"],
    ) else {
        return;
    };
    // What the run wrote to its log, topic by topic (the `mcap` crate reading the file).
    let bytes = std::fs::read(dir.join("run.mcap")).unwrap();
    let summary = mcap::Summary::read(&bytes).unwrap().unwrap();
    let stats = summary.stats.unwrap();
    let mut logged: BTreeMap<String, u64> = BTreeMap::new();
    for (id, n) in &stats.channel_message_counts {
        logged.insert(summary.channels[id].topic.clone(), *n);
    }
    let (mut sent, mut got) = (0, 0);
    for (topic, n) in &logged {
        let received = v["topics"][topic]["count"].as_u64().unwrap_or(0);
        println!("{topic}: {received} of {n} received and decoded");
        assert!(received > 0, "{topic}: nothing received");
        sent += n;
        got += received.min(*n);
    }
    let clock = v["topics"]["/live/wall_clock"]["count"]
        .as_u64()
        .unwrap_or(0);
    assert!(clock > 0, "no /live/wall_clock");
    assert!(
        !logged.contains_key("/live/wall_clock"),
        "live-only topic in the file"
    );
    println!(
        "{got} of {sent} logged messages received ({:.1} %), {:.0} messages/s, latency median {} ms, p95 {} ms",
        100.0 * got as f64 / sent as f64,
        v["messages_per_s"].as_f64().unwrap_or(0.0),
        v["latency_ms"]["median"],
        v["latency_ms"]["p95"]
    );
    assert!(got as f64 >= 0.95 * sent as f64, "{got} of {sent}");
    std::fs::remove_dir_all(&dir).unwrap();
}

#[cfg(feature = "live")]
#[test]
fn a_live_client_receives_every_trial_of_an_experiment() {
    let Some((stdout, v)) = with_client(
        "a_live_client_receives_every_trial_of_an_experiment",
        &[
            "experiment",
            "grasp",
            "--trials",
            "3",
            "--seed",
            "2",
            "--json",
        ],
    ) else {
        return;
    };
    let report: serde_json::Value = serde_json::from_slice(&stdout).unwrap();
    println!("{v}");
    // One message per trial, as many as the report counts.
    assert_eq!(v["topics"]["/experiment/trials"]["count"], 3);
    assert_eq!(report["per_trial"].as_array().map(Vec::len), Some(3));
}

#[cfg(not(feature = "live"))]
#[test]
fn live_without_the_feature_is_refused_by_name() {
    common::fails_cleanly(
        &["demo", "--out", "/tmp/seagrasp-never", "--live"],
        &["--features live"],
    );
}
