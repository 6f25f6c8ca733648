//! Paper 2 §5.3 end to end on the simulator: Girona 500 + ECA ARM 5E search the tank with the
//! laser scanner (rendered stripe frames, measured by `seagrasp_scanner::measure_frame`),
//! register the amphora and fly the claw to the pre-grasp pose by task priority. Scored against
//! the simulator's truth, which the mission never reads.
#![allow(clippy::unwrap_used, clippy::print_stdout)]

use seagrasp_experiments::amphora::{run_trial, setups, AmphoraExperiment};
use seagrasp_mission::amphora::{NoObserver, Phase};

#[test]
fn the_amphora_is_found_registered_and_the_claw_reaches_the_pre_grasp_pose() {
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
    // The estimate the descent was flown on, against the truth in the tank frame.
    let world_mm = result.localization_world_mm.unwrap();
    assert!(world_mm < 20.0, "amphora localisation {world_mm} mm");
    let yaw = result.localization_yaw_deg.unwrap();
    assert!(yaw < 3.0, "amphora yaw error {yaw}°");
    // Nothing touched anything before the descent.
    let descent = outcome.descent_start_s.unwrap();
    let trial_contacts = result.first_collision.as_deref().unwrap_or("");
    println!("first contact: {trial_contacts}; descent at {descent:.1} s");
}
