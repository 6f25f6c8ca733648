//! Runs that survive interruption and scale out (issue 16): `experiment grasp --shard k/3` run
//! three times and merged prints the unsharded report field for field (timings aside); a run
//! stopped by SIGINT exits 130 with its finished trials logged, one killed by SIGKILL (and a
//! log torn mid-line) is continued by `--resume` to the same report; logs of another
//! configuration, and merges that miss or repeat trials, are refused naming the file and field.
#![allow(clippy::unwrap_used, clippy::print_stdout)] // tests, benches and examples may

mod common;

use serde_json::Value;
use std::path::{Path, PathBuf};
use std::process::{Command, Stdio};
use std::sync::OnceLock;
use std::time::{Duration, Instant};

const TRIALS: &str = "6";
const SEED: &str = "3";

fn grasp_args(extra: &[&str]) -> Vec<String> {
    let mut v: Vec<String> = [
        "experiment",
        "grasp",
        "--trials",
        TRIALS,
        "--seed",
        SEED,
        "--json",
    ]
    .iter()
    .map(|s| s.to_string())
    .collect();
    v.extend(extra.iter().map(|s| s.to_string()));
    v
}

fn run_json(args: &[String]) -> Value {
    let args: Vec<&str> = args.iter().map(String::as_str).collect();
    common::json(&args)
}

/// The report without its timings (the wall clock and the real-time factor it divides by).
fn without_timings(mut v: Value) -> Value {
    let o = v.as_object_mut().unwrap();
    for k in ["wall_time_s", "realtime_factor"] {
        assert!(o.remove(k).is_some(), "the report has {k}");
    }
    v
}

/// The unsharded run's report, once for all tests of this file.
fn reference() -> &'static Value {
    static REF: OnceLock<Value> = OnceLock::new();
    REF.get_or_init(|| without_timings(run_json(&grasp_args(&[]))))
}

fn scratch(name: &str) -> PathBuf {
    let dir = std::env::temp_dir().join(format!("seagrasp-{name}-{}", std::process::id()));
    let _ = std::fs::remove_dir_all(&dir);
    dir
}

fn trial_lines(path: &Path) -> usize {
    std::fs::read_to_string(path)
        .map(|t| t.lines().count().saturating_sub(1))
        .unwrap_or(0)
}

#[test]
fn three_shards_merge_to_the_unsharded_report() {
    let dir = scratch("shards");
    let d = dir.to_str().unwrap();
    let mut files = Vec::new();
    for k in 0..3 {
        let shard = format!("{k}/3");
        let part = run_json(&grasp_args(&["--shard", &shard, "--out", d]));
        assert_eq!(
            part["trials"],
            2,
            "shard {shard} runs trials {k} and {}",
            k + 3
        );
        files.push(dir.join(format!("trials-{k}-of-3.jsonl")));
        assert!(dir.join(format!("report-{k}-of-3.json")).exists());
    }
    // In any order.
    files.reverse();
    let mut args = vec!["experiment".to_string(), "merge".into(), "--json".into()];
    args.extend(files.iter().map(|p| p.display().to_string()));
    let merged = without_timings(run_json(&args));
    assert_eq!(&merged, reference());
    println!(
        "merged 3 shards = unsharded: {} trials, {} grasped",
        merged["trials"], merged["successes"]
    );

    // A shard missing, a shard twice: refused with the trials listed.
    let f: Vec<&str> = files.iter().map(|p| p.to_str().unwrap()).collect();
    common::fails_cleanly(
        &["experiment", "merge", f[0], f[1]],
        &["exactly once", "missing 2 (0, 3)"],
    );
    common::fails_cleanly(
        &["experiment", "merge", f[0], f[1], f[2], f[2]],
        &["more than once", "trial 0 in"],
    );
    // A log of another configuration: the file and the field named.
    let other = scratch("shards-other");
    let o = other.to_str().unwrap();
    let mut a = grasp_args(&["--shard", "0/3", "--out", o]);
    a[5] = "4".into(); // --seed 4
    run_json(&a);
    let other_log = other.join("trials-0-of-3.jsonl");
    common::fails_cleanly(
        &[
            "experiment",
            "merge",
            f[2],
            f[1],
            other_log.to_str().unwrap(),
        ],
        &[other_log.to_str().unwrap(), "config.seed is 4, but 3 in"],
    );
    // Bad shards name the value.
    common::fails_cleanly(
        &["experiment", "grasp", "--shard", "4/4"],
        &["--shard 4/4: K must be < N"],
    );
    common::fails_cleanly(
        &["experiment", "grasp", "--shard", "two"],
        &["--shard two: expected K/N"],
    );
    // Experiments without independent trials refuse it, saying why.
    common::fails_cleanly(
        &["experiment", "tracking", "--out", d, "--shard", "0/2"],
        &["--shard 0/2: experiment tracking cannot be sharded"],
    );
    common::fails_cleanly(
        &["experiment", "waypoints", "--shard", "1/2"],
        &["experiment waypoints cannot be sharded"],
    );
    std::fs::remove_dir_all(&dir).unwrap();
    std::fs::remove_dir_all(&other).unwrap();
}

#[test]
fn a_log_torn_mid_line_resumes_to_the_same_report() {
    let dir = scratch("torn");
    let d = dir.to_str().unwrap();
    let full = without_timings(run_json(&grasp_args(&["--out", d])));
    assert_eq!(&full, reference());
    let log = dir.join("trials.jsonl");
    // As SIGKILL in the middle of writing trial line 4: three whole lines and half of one.
    let text = std::fs::read_to_string(&log).unwrap();
    let ends: Vec<usize> = text.match_indices('\n').map(|(i, _)| i + 1).collect();
    let cut = ends[3] + (ends[4] - ends[3]) / 2;
    std::fs::write(&log, &text.as_bytes()[..cut]).unwrap();
    // Without --resume the finished trials are not thrown away.
    common::fails_cleanly(
        &[
            "experiment",
            "grasp",
            "--trials",
            TRIALS,
            "--seed",
            SEED,
            "--out",
            d,
        ],
        &["--resume continues it"],
    );
    // Another configuration does not resume it.
    common::fails_cleanly(
        &[
            "experiment",
            "grasp",
            "--trials",
            "7",
            "--seed",
            SEED,
            "--out",
            d,
            "--resume",
        ],
        &["trials.jsonl", "trials is 6, but 7 in the command line"],
    );
    let out = common::seagrasp(
        &grasp_args(&["--out", d, "--resume"])
            .iter()
            .map(String::as_str)
            .collect::<Vec<_>>(),
    );
    let stderr = String::from_utf8_lossy(&out.stderr);
    assert!(out.status.success(), "{stderr}");
    assert!(
        stderr.contains("3 of 6 trials already finished (a torn last line dropped)"),
        "{stderr}"
    );
    let resumed = without_timings(serde_json::from_slice(&out.stdout).unwrap());
    assert_eq!(&resumed, reference());
    assert_eq!(trial_lines(&log), 6);
    // The log alone merges to the report too.
    let merged = without_timings(run_json(&[
        "experiment".into(),
        "merge".into(),
        "--json".into(),
        log.display().to_string(),
    ]));
    assert_eq!(&merged, reference());
    std::fs::remove_dir_all(&dir).unwrap();
}

fn start(args: &[String]) -> std::process::Child {
    Command::new(env!("CARGO_BIN_EXE_seagrasp"))
        .args(args)
        .stdout(Stdio::piped())
        .stderr(Stdio::piped())
        .spawn()
        .unwrap()
}

fn wait_for_lines(log: &Path, n: usize) {
    let t0 = Instant::now();
    while trial_lines(log) < n {
        assert!(
            t0.elapsed() < Duration::from_secs(300),
            "no {n} trials in 300 s"
        );
        std::thread::sleep(Duration::from_millis(20));
    }
}

fn signal(child: &std::process::Child, sig: libc::c_int) {
    let pid = libc::pid_t::try_from(child.id()).unwrap();
    // SAFETY: kill(2) on our own child's pid; no memory is shared.
    assert_eq!(unsafe { libc::kill(pid, sig) }, 0);
}

#[test]
fn sigint_and_sigkill_leave_a_resumable_experiment() {
    let dir = scratch("killed");
    let d = dir.to_str().unwrap();
    let log = dir.join("trials.jsonl");
    // SIGINT after the first trial: the running trials finish and are logged, exit 130.
    let child = start(&grasp_args(&["--out", d]));
    wait_for_lines(&log, 1);
    signal(&child, libc::SIGINT);
    let out = child.wait_with_output().unwrap();
    let stderr = String::from_utf8_lossy(&out.stderr);
    assert_eq!(out.status.code(), Some(130), "{stderr}");
    assert!(
        stderr.contains("interrupted by a signal") && stderr.contains("--resume"),
        "{stderr}"
    );
    let after_int = trial_lines(&log);
    println!("SIGINT: {after_int} trials logged; {stderr}");
    assert!((1..6).contains(&after_int), "{after_int}");
    // Resumed, then SIGKILL once it logged one more.
    let child = start(&grasp_args(&["--out", d, "--resume"]));
    wait_for_lines(&log, after_int + 1);
    signal(&child, libc::SIGKILL);
    let out = child.wait_with_output().unwrap();
    assert_eq!(out.status.code(), None, "killed by a signal");
    let after_kill = trial_lines(&log);
    println!("SIGKILL: {after_kill} trial lines (a torn one included, if any)");
    // Resumed to the end: the unsharded report.
    let resumed = without_timings(run_json(&grasp_args(&["--out", d, "--resume"])));
    assert_eq!(&resumed, reference());
    assert_eq!(trial_lines(&log), 6);
    let report: Value =
        serde_json::from_str(&std::fs::read_to_string(dir.join("report.json")).unwrap()).unwrap();
    assert_eq!(&without_timings(report), reference());
    std::fs::remove_dir_all(&dir).unwrap();
}
