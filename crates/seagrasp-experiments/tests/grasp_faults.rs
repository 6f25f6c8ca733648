#![allow(clippy::unwrap_used, clippy::print_stdout)]
//! Case study 2 under faults, end to end: the mission meets the faults through the HAL (the
//! simulator renders, the detector detects), and its guards are what lets it grasp.

use seagrasp_experiments::case_study::{run_trial, CaseConfig};
use seagrasp_experiments::faults::FaultProfile;

fn config(faults: FaultProfile) -> CaseConfig {
    CaseConfig {
        trials: 4,
        seed: 5151,
        turbidity_max: 0.2,
        faults,
        detector: "classical".parse().unwrap(),
    }
}

#[test]
fn grasps_with_a_weak_gripper_and_a_camera_that_drops_frames() {
    let dir = std::env::temp_dir().join(format!("seagrasp-grasp-faults-{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    let profile = dir.join("faults.toml");
    // Trial 1 (trial 0 lies across the reach, where the planner refuses every grasp). A motor
    // at 8 % squeezes 0.4 duty × 40 N × 0.08 = 1.3 N, under the 2 N that holds (the
    // simulator's jaws): only raising the duty to 1 (3.2 N) grasps. One frame in five lost.
    std::fs::write(
        &profile,
        "[gripper]\nweak_probability = 1.0\nweak_factor = [0.08, 0.08]\n\
         [camera]\ndrop_probability = 0.2\nexposure_spike = { rate_hz = 0.0, duration_s = [0.0, 0.0] }\n\
         freeze = { rate_hz = 0.0, duration_s = [0.0, 0.0] }\n",
    )
    .unwrap();
    let faults = FaultProfile::select("camera,gripper", Some(&profile)).unwrap();
    let rec = run_trial(&config(faults), true, 1).unwrap();
    std::fs::remove_dir_all(&dir).unwrap();
    let m = &rec.mission;
    println!("{:?} {:?}", rec.error, m);
    assert!(rec.success, "{:?} {m:?}", rec.error);
    // The mission measured the motor's strength as its factor (opening speed over full duty's)
    // and closed at full duty.
    let k = m.gripper_strength.unwrap();
    assert!((k - 0.08).abs() < 0.01, "{k}");
    assert_eq!(m.grip_duty, Some(1.0));
    // Every dropped frame was caught as one (none turned into an error).
    let hw = rec.faults.as_ref().unwrap().hardware.as_ref().unwrap();
    assert!(hw.dropped_frames > 5, "{hw:?}");
    assert_eq!(m.dropped_frames, hw.dropped_frames);
}

#[test]
fn a_nudged_object_is_looked_at_again_before_the_grasp() {
    // The object is nudged 3 cm once Distance has sampled it (at 9 s: the samples of this trial
    // end by then); the check after Distance sees it moved and the mission looks again.
    let dir = std::env::temp_dir().join(format!("seagrasp-grasp-nudge-{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    let profile = dir.join("faults.toml");
    std::fs::write(
        &profile,
        "[world]\ndrift_probability = 0.0\nnudge_probability = 1.0\nnudge_time_s = [6.0, 6.0]\n\
         nudge_distance_m = [0.03, 0.03]\nnudge_yaw_rad = [0.0, 0.0]\n\
         turbidity_spike = { rate_hz = 0.0, duration_s = [0.0, 0.0] }\n",
    )
    .unwrap();
    let faults = FaultProfile::select("world", Some(&profile)).unwrap();
    let rec = run_trial(&config(faults), true, 0).unwrap();
    std::fs::remove_dir_all(&dir).unwrap();
    println!("{:?} {:?} {:?}", rec.error, rec.mission, rec.faults);
    let hw = rec.faults.as_ref().unwrap().hardware.as_ref().unwrap();
    assert!(hw.nudged_at_s.is_some());
    // Either the nudge came after the last sample and the check caught it, or before and the
    // samples saw the object where it now lies: in both cases the mission grasps where the
    // object now lies, or the planner refuses that pose (a finger would press into the
    // floor there), and nothing touches anything.
    let refused = rec
        .error
        .as_deref()
        .is_some_and(|e| e.contains("into the floor") || e.contains("no grasp clears"));
    assert!(rec.success || refused, "{:?} {:?}", rec.error, rec.mission);
    assert_eq!(rec.checks.collisions, 0, "{:?}", rec.checks);
}
