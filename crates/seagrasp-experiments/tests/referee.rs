//! The simulator's referee end to end: `experiment grasp --trials 3` (the CLI's defaults: seed
//! 0, turbidity up to 0.2), its per-trial and total counts.
#![allow(clippy::unwrap_used, clippy::print_stdout)] // tests, benches and examples may

use seagrasp_experiments::case_study::{run_case, CaseConfig, CaseReport};
use seagrasp_vision::DetectorSpec;

fn grasp_trials(n: usize) -> CaseReport {
    let cfg = CaseConfig {
        trials: n,
        seed: 0,
        turbidity_max: 0.2,
        faults: seagrasp_experiments::faults::FaultProfile::none(),
        detector: DetectorSpec::Classical,
    };
    let indices: Vec<usize> = (0..n).collect();
    run_case(&cfg, true, &indices, &|| {}).unwrap()
}

#[test]
fn grasp_trials_give_no_invalid_command_and_report_every_collision() {
    let r = grasp_trials(3);
    for t in &r.per_trial {
        println!(
            "trial {}: success {}, {} invalid commands, {} collisions {:?}",
            t.trial, t.success, t.checks.invalid_commands, t.checks.collisions, t.checks
        );
    }
    assert_eq!(r.invalid_commands, 0);
    assert_eq!(
        r.collisions,
        r.per_trial
            .iter()
            .map(|t| t.checks.collisions)
            .sum::<usize>()
    );
    for t in &r.per_trial {
        // A grasp with a collision is not a success, and says why.
        if t.checks.collisions > 0 {
            assert!(!t.success);
            assert!(t.failure.as_deref().unwrap().contains("collision: "));
        }
        let kept = t.checks.collision_examples.len();
        assert_eq!(kept, t.checks.collisions.min(5));
    }
    // The JSON carries the totals at the top level and the counts per trial.
    let json = serde_json::to_value(&r).unwrap();
    assert_eq!(json["invalid_commands"], 0);
    assert_eq!(json["collisions"], r.collisions);
    assert_eq!(
        json["per_trial"][0]["collisions"],
        r.per_trial[0].checks.collisions
    );
}

/// What issue 16 asks of the grasp mission: no contact at all. The grasp planner keeps every
/// body of the arm off the floor and the object, or refuses the grasp with its reason.
#[test]
fn grasp_trials_make_no_contact() {
    let r = grasp_trials(3);
    assert_eq!(r.collisions, 0, "{:?}", r.per_trial[0].checks);
    for t in &r.per_trial {
        assert!(
            t.success || t.failure.is_some(),
            "trial {} failed without a reason",
            t.trial
        );
    }
}
