//! Paper 2 §5.3 end to end on the simulator: Girona 500 + ECA ARM 5E search the tank with the
//! laser scanner (rendered stripe frames, measured by `seagrasp_scanner::measure_frame`),
//! register the amphora, fly the claw to the pre-grasp pose and down to the neck by task
//! priority, close the claw and surface with the amphora. Scored against the simulator's truth,
//! which the mission never reads.
#![allow(clippy::unwrap_used, clippy::print_stdout)]

use seagrasp_experiments::amphora::{run_trial, setups, AmphoraExperiment};
use seagrasp_mission::amphora::{NoObserver, Phase};

#[test]
fn the_amphora_is_found_grasped_by_its_neck_and_brought_up() {
    let exp = AmphoraExperiment {
        trials: 1,
        seed: 0,
        ..AmphoraExperiment::default()
    };
    let setup = &setups(&exp)[0];
    let (result, outcome) = run_trial(setup, &mut NoObserver).unwrap();
    println!("{result:#?}");
    let phases: Vec<Phase> = outcome.phases.iter().map(|p| p.0).collect();
    // The search found it and the whole-body controller brought the claw to the pre-grasp
    // pose (0.2 m above the neck, within 2 cm and 4°) and started the descent.
    assert!(
        phases.contains(&Phase::Grasp),
        "phases {phases:?}, {result:?}"
    );
    assert!(outcome.registrations >= 3);
    // The scanner watched the descent: the estimate the claw closed on came from a sweep taken
    // after the descent began.
    let (est, descent) = (
        outcome.final_estimate.as_ref().unwrap(),
        outcome.descent_start_s.unwrap(),
    );
    assert!(
        est.t_s > descent,
        "last registration at {:.1} s, descent from {descent:.1} s",
        est.t_s
    );
    // Its orientation was confirmed against the fit half a turn round.
    assert!(est.orientation_margin >= 0.05, "{}", est.orientation_margin);
    // The estimate the descent was flown on, against the truth in the tank frame.
    let world_mm = result.localization_world_mm.unwrap();
    assert!(world_mm < 20.0, "amphora localisation {world_mm} mm");
    let yaw = result.localization_yaw_deg.unwrap();
    assert!(yaw < 3.0, "amphora yaw error {yaw}°");
    // The claw closed on the neck by the simulator's geometric rule, the vehicle surfaced with
    // it, and nothing touched the floor or the amphora before the claw closed.
    assert!(result.success, "{:?}", result.failure);
    assert_eq!(result.collisions, 0, "{:?}", result.first_collision);
    let claw_mm = result.grasp_error_mm.unwrap();
    assert!(
        claw_mm < 25.0,
        "claw {claw_mm} mm from the planned grasp point"
    );
    assert!(phases.contains(&Phase::Surface));
}
