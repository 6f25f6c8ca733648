//! One amphora trial (paper 2 §5.3) with a running log: phases, every processing of the scan
//! window, every estimate, a control tick and the true vehicle once a second, the contacts and
//! the referee's verdict. `cargo run --release -p seagrasp-experiments --example amphora_trial -- SEED`.
#![allow(clippy::unwrap_used, clippy::print_stdout)]

use seagrasp_experiments::amphora::{build_trial, referee, setups, AmphoraExperiment, Refereed};
use seagrasp_mission::amphora::run_amphora_mission;
use seagrasp_mission::amphora::{AmphoraObserver, ObjectEstimate, Phase, UvmsTick};

struct Log {
    next: f64,
    nav: [f64; 6],
    body: Vec<(f64, f64, f64)>,
}

impl AmphoraObserver for Log {
    fn tick(&mut self, t: &UvmsTick) {
        self.nav = t.nav_pose;
        if t.t_s >= self.next {
            self.next += if matches!(t.phase, Phase::Grasp) && std::env::var("LOGALL").is_ok() {
                0.05
            } else {
                1.0
            };
            println!(
                "t {:5.1} {:?} nav [{:.2} {:.2} {:.2} r{:.1} p{:.1} y{:.0}] q [{:.2} {:.2} {:.2} {:.2}] claw {:.3} m {:.1}° yaw {:.1}° ref {:.2?} lim {}",
                t.t_s, t.phase, t.nav_pose[0], t.nav_pose[1], t.nav_pose[2],
                t.nav_pose[3].to_degrees(), t.nav_pose[4].to_degrees(), t.nav_pose[5].to_degrees(),
                t.q_rad.first().copied().unwrap_or(0.0), t.q_rad.get(1).copied().unwrap_or(0.0),
                t.q_rad.get(2).copied().unwrap_or(0.0), t.q_rad.get(3).copied().unwrap_or(0.0),
                t.claw_error_m, t.claw_error_rad.to_degrees(), t.yaw_error_rad.to_degrees(),
                t.vehicle_velocity_ref, t.active_limits
            );
        }
    }
    fn estimate(&mut self, e: &ObjectEstimate) {
        let p = e.pose.translation.vector;
        println!(
            "  estimate #{} at {:.1}: [{:.3} {:.3} {:.3}] axis yaw {:.1}° σ {:.1} mm {:.2}° rmse {:.1} mm pts {}",
            e.updates,
            e.t_s,
            p.x,
            p.y,
            p.z,
            {
                let a = e.pose.rotation * nalgebra::Vector3::x();
                a.y.atan2(a.x).to_degrees()
            },
            e.position_sigma_m() * 1e3,
            e.rotation_sigma_rad().to_degrees(),
            e.rmse_m * 1e3,
            e.cluster_points
        );
    }
    fn scan(&mut self, t: f64, points: &[nalgebra::Point3<f64>]) {
        // Where the scanner's footprint lies in the body frame (yaw only), from the survey.
        if (8.0..14.0).contains(&t) {
            let (s, c) = self.nav[5].sin_cos();
            for p in points {
                let (dx, dy) = (p.x - self.nav[0], p.y - self.nav[1]);
                self.body
                    .push((c * dx + s * dy, -s * dx + c * dy, p.z - self.nav[2]));
            }
        }
    }
    fn processed(&mut self, t: f64, r: &seagrasp_mission::amphora::perception::ScanReport) {
        println!(
            "  scan {t:.1}: window {} selffilt {} above {} clusters {} reg {} {:?} flip {} span {:.2} {:?}",
            r.window_points, r.self_filtered, r.above_floor, r.clusters, r.registered, r.rejected,
            r.flipped, r.cluster_span_m, r.half_turn
        );
    }
    fn phase(&mut self, t: f64, p: Phase) {
        println!("== {t:.1} {}", p.name());
    }
}

fn main() {
    let seed: u64 = std::env::args()
        .nth(1)
        .and_then(|s| s.parse().ok())
        .unwrap_or(0);
    let exp = AmphoraExperiment {
        trials: 1,
        seed,
        ..Default::default()
    };
    let s = &setups(&exp)[0];
    println!("setup {s:?}");
    let t0 = std::time::Instant::now();
    let rig = build_trial(s).unwrap();
    let (mut world, mission, amphora) = (rig.world, rig.mission, rig.amphora);
    if let Some(p) = world.object_pose_ned(amphora) {
        let a = p.rotation * nalgebra::Vector3::x();
        let o = p.translation.vector;
        println!(
            "truth amphora origin [{:.3} {:.3} {:.3}] axis yaw {:.1}°",
            o.x,
            o.y,
            o.z,
            a.y.atan2(a.x).to_degrees()
        );
    }
    let mut refereed = Refereed {
        world: &mut world,
        truth: Vec::new(),
    };
    let mut log = Log {
        next: 0.0,
        nav: [0.0; 6],
        body: Vec::new(),
    };
    let o = run_amphora_mission(&mut refereed, &mission, &mut log).unwrap();
    if !log.body.is_empty() {
        let pct = |v: &mut Vec<f64>, q: f64| {
            v.sort_by(f64::total_cmp);
            v[((v.len() - 1) as f64 * q) as usize]
        };
        let mut xs: Vec<f64> = log.body.iter().map(|b| b.0).collect();
        let mut ys: Vec<f64> = log.body.iter().map(|b| b.1).collect();
        let mut zs: Vec<f64> = log.body.iter().map(|b| b.2).collect();
        println!(
            "footprint body x {:.2}..{:.2} (median {:.2}), y {:.2}..{:.2} (median {:.2}), below {:.2} m",
            pct(&mut xs, 0.02),
            pct(&mut xs, 0.98),
            pct(&mut xs, 0.5),
            pct(&mut ys, 0.02),
            pct(&mut ys, 0.98),
            pct(&mut ys, 0.5),
            pct(&mut zs, 0.5)
        );
    }
    let truth = std::mem::take(&mut refereed.truth);
    for (t, v, c) in truth.iter().step_by(20) {
        let p = v.translation.vector;
        let (r, pi, y) = v.rotation.euler_angles();
        let cp = c.translation.vector;
        println!("truth t {t:5.1} veh [{:.2} {:.2} {:.2}] rpy [{:.1} {:.1} {:.0}] claw [{:.2} {:.2} {:.2}]", p.x, p.y, p.z, r.to_degrees(), pi.to_degrees(), y.to_degrees(), cp.x, cp.y, cp.z);
    }
    for c in world.contacts() {
        println!("contact {c:?}");
    }
    let r = referee(s, &world, amphora, &truth, &o);
    println!("{:#?}", r);
    println!(
        "abort {:?}, frames {}, ticks {}, wall {:.1} s",
        o.abort,
        o.frames,
        o.ticks,
        t0.elapsed().as_secs_f64()
    );
}
