//! The samples CSV reader of `seagrasp estimate`, fuzzed through the binary as a user meets it
//! (the reader lives in the CLI): mutations of a valid file (`seagrasp_experiments::fuzz`) must
//! each end in a result or a clean error, never a panic (exit 101), a signal or a hang over 5 s.
//! The campaign size is `SEAGRASP_FUZZ_INPUTS` (default 300 here: each input is a process).
#![allow(clippy::unwrap_used, clippy::print_stdout)] // tests, benches and examples may

use seagrasp_experiments::fuzz::run_campaign;
use std::process::{Command, Stdio};
use std::time::{Duration, Instant};

#[test]
fn samples_csv_never_panics_or_hangs() {
    let inputs = std::env::var("SEAGRASP_FUZZ_INPUTS")
        .ok()
        .and_then(|v| v.parse().ok())
        .unwrap_or(300usize);
    let dir = std::env::temp_dir().join(format!("seagrasp-fuzz-samples-{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    let cam = dir.join("cam.toml");
    std::fs::write(
        &cam,
        "[intrinsics]\nwidth_px = 640\nheight_px = 480\nfx_px = 500.0\nfy_px = 500.0\ncx_px = 320.0\ncy_px = 240.0\n",
    )
    .unwrap();
    // The seed: the exact boxes of a 0.25 × 0.07 m object at (1.0, 0.05, 0.2) seen from a
    // camera stepping along base x (as `tests/cli.rs` derives them), a comment and a time column.
    let mut seed = String::from("# logged by hand\nt_s,x,y,z,qw,qx,qy,qz,u,v,w,h\n");
    for k in 0..4 {
        let cx = 0.2 + 0.08 * f64::from(k);
        let (x, y, z) = (1.0 - cx, -0.05, 0.0);
        seed += &format!(
            "{k},{cx},0,0.2,0,1,0,0,{},{},{},{}\n",
            320.0 + 500.0 * y / x,
            240.0 + 500.0 * z / x,
            500.0 * 0.25 / x,
            500.0 * 0.07 / x
        );
    }
    let samples = dir.join("samples.csv");
    let c = run_campaign("samples CSV", &[seed.into_bytes()], inputs, 15, |b| {
        std::fs::write(&samples, b).unwrap();
        let mut child = Command::new(env!("CARGO_BIN_EXE_seagrasp"))
            .args(["estimate", "--json", "--samples"])
            .arg(&samples)
            .arg("--camera")
            .arg(&cam)
            .stdout(Stdio::null())
            .stderr(Stdio::piped())
            .spawn()
            .unwrap();
        let start = Instant::now();
        let status = loop {
            if let Some(s) = child.try_wait().unwrap() {
                break s;
            }
            if start.elapsed() > Duration::from_secs(5) {
                child.kill().unwrap();
                panic!("hang over 5 s");
            }
            std::thread::sleep(Duration::from_millis(2));
        };
        let mut err = String::new();
        if let Some(mut e) = child.stderr.take() {
            std::io::Read::read_to_string(&mut e, &mut err).unwrap();
        }
        match status.code() {
            Some(0) => Ok(()),
            Some(1) if !err.contains("panicked") => Err(err.lines().next().unwrap_or("").into()),
            other => panic!("exit {other:?}: {err}"),
        }
    });
    std::fs::remove_dir_all(&dir).unwrap();
    println!(
        "{}: {} inputs, {} accepted, {} refused, {} crashers, {:.1} s; e.g. {:?}",
        c.reader,
        c.inputs,
        c.accepted,
        c.refused,
        c.crashers.len(),
        c.seconds,
        c.example_error
    );
    assert!(
        c.crashers.is_empty(),
        "{} crashers: {:?}",
        c.crashers.len(),
        c.crashers
            .first()
            .map(|b| String::from_utf8_lossy(b).into_owned())
    );
    assert!(c.accepted >= 1 && c.refused > 0, "{c:?}");
}
