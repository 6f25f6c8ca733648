#![allow(clippy::unwrap_used, clippy::print_stdout)] // tests may

//! The navigator on synthetic readings: a vehicle moving at constant body velocity (straight or
//! turning at a constant rate), sensors sampled from the truth with seeded white noise and a
//! random-walk AHRS heading bias, exactly the models the filter assumes.

use rand::SeedableRng;
use rand_chacha::ChaCha8Rng;
use rand_distr::{Distribution, Normal};
use seagrasp_nav::filter::wrap_angle;
use seagrasp_nav::{
    AhrsMeasurement, DepthMeasurement, DvlMeasurement, FixMeasurement, NavConfig, NavError,
    Navigator, UpdateOutcome,
};

const DEG: f64 = std::f64::consts::PI / 180.0;

/// Truth of a vehicle at constant surge `u` and yaw rate `r`, starting at the origin with
/// yaw `psi0`, depth 2 m, level.
#[derive(Clone, Copy)]
struct Motion {
    u: f64,
    r: f64,
    psi0: f64,
}

impl Motion {
    fn yaw(&self, t: f64) -> f64 {
        self.psi0 + self.r * t
    }
    fn position(&self, t: f64) -> [f64; 3] {
        if self.r.abs() < 1e-12 {
            let (s, c) = self.psi0.sin_cos();
            [self.u * t * c, self.u * t * s, 2.0]
        } else {
            let k = self.u / self.r;
            let (p0, p1) = (self.psi0, self.yaw(t));
            [k * (p1.sin() - p0.sin()), -k * (p1.cos() - p0.cos()), 2.0]
        }
    }
}

/// Noise levels of the synthetic sensors (zero = exact).
#[derive(Clone, Copy)]
struct Noise {
    dvl: f64,
    rp: f64,
    yaw: f64,
    depth: f64,
    fix: f64,
    fix_yaw: f64,
    bias0: f64,
    bias_rw: f64,
}

const EXACT: Noise = Noise {
    dvl: 0.0,
    rp: 0.0,
    yaw: 0.0,
    depth: 0.0,
    fix: 0.0,
    fix_yaw: 0.0,
    bias0: 0.0,
    bias_rw: 0.0,
};

fn default_noise() -> Noise {
    let c = NavConfig::default();
    Noise {
        dvl: c.dvl_sigma_m_s,
        rp: c.ahrs_sigma_rpy_rad[0],
        yaw: c.ahrs_sigma_rpy_rad[2],
        depth: c.depth_sigma_m,
        fix: 0.015,
        fix_yaw: c.fix_yaw_sigma_rad,
        bias0: 2.0 * DEG,
        bias_rw: c.yaw_bias_random_walk_rad_per_sqrt_s,
    }
}

struct Run {
    /// Position errors |p̂ − p| (m), yaw errors (rad), position NEES, at every 0.05 s after 10 s.
    pos_err: Vec<f64>,
    yaw_err: Vec<f64>,
    nees: Vec<f64>,
    /// Fraction of samples with each position component inside its 3σ bound.
    inside_3sigma: f64,
    final_bias_err: f64,
    /// The filter's final horizontal σ, √(P_nn + P_ee), m.
    final_sigma_h: f64,
    fix_outcomes: Vec<UpdateOutcome>,
}

/// Runs `duration` seconds at 20 Hz ticks: AHRS every tick, depth every 2, DVL every 4, fixes
/// every 10 (2 Hz) while `fixes_until` has not passed. `tweak_fix` may alter a fix.
fn run(
    motion: Motion,
    noise: Noise,
    seed: u64,
    duration: f64,
    fixes_until: f64,
    fix_yaw: bool,
    tweak_fix: &dyn Fn(usize, &mut FixMeasurement),
) -> Run {
    run_with(
        NavConfig::default(),
        motion,
        noise,
        seed,
        duration,
        fixes_until,
        fix_yaw,
        tweak_fix,
    )
}

#[allow(clippy::too_many_arguments)]
fn run_with(
    config: NavConfig,
    motion: Motion,
    noise: Noise,
    seed: u64,
    duration: f64,
    fixes_until: f64,
    fix_yaw: bool,
    tweak_fix: &dyn Fn(usize, &mut FixMeasurement),
) -> Run {
    let mut nav = Navigator::new(config).unwrap();
    let mut rng = ChaCha8Rng::seed_from_u64(seed);
    let mut g = |s: f64| {
        if s == 0.0 {
            0.0
        } else {
            Normal::new(0.0, s).unwrap().sample(&mut rng)
        }
    };
    let mut bias = noise.bias0;
    let dt = 0.05;
    let (mut pos_err, mut yaw_err, mut nees) = (Vec::new(), Vec::new(), Vec::new());
    let (mut inside, mut total) = (0usize, 0usize);
    let mut fix_outcomes = Vec::new();
    let mut fix_index = 0;
    let n = (duration / dt).round() as usize;
    for k in 0..=n {
        let t = k as f64 * dt;
        bias += g(noise.bias_rw * dt.sqrt());
        let psi = motion.yaw(t);
        nav.update_ahrs(&AhrsMeasurement {
            t_s: t,
            rpy_rad: [
                g(noise.rp),
                g(noise.rp),
                wrap_angle(psi + bias + g(noise.yaw)),
            ],
            angular_rate_rad_s: [0.0, 0.0, motion.r],
        })
        .unwrap();
        let p = motion.position(t);
        if k % 2 == 0 {
            nav.update_depth(&DepthMeasurement {
                t_s: t,
                depth_m: p[2] + g(noise.depth),
            })
            .unwrap();
        }
        if k % 4 == 0 {
            let s = (noise.dvl.powi(2) + (0.003 * motion.u).powi(2)).sqrt()
                * f64::from(u8::from(noise.dvl > 0.0));
            nav.update_dvl(&DvlMeasurement {
                t_s: t,
                velocity_body_m_s: [motion.u + g(s), g(s), g(s)],
            })
            .unwrap();
        }
        if k % 10 == 0 && t <= fixes_until {
            let mut fix = FixMeasurement {
                t_s: t,
                north_east_m: [p[0] + g(noise.fix), p[1] + g(noise.fix)],
                yaw_rad: fix_yaw.then(|| wrap_angle(psi + g(noise.fix_yaw))),
                sigma_m: noise.fix.max(0.005),
            };
            tweak_fix(fix_index, &mut fix);
            fix_index += 1;
            fix_outcomes.push(nav.update_fix(&fix).unwrap());
        }
        if t >= 10.0 {
            let e = nav.estimate().unwrap();
            let d: Vec<f64> = (0..3).map(|i| e.position_ned_m[i] - p[i]).collect();
            pos_err.push(d.iter().map(|x| x * x).sum::<f64>().sqrt());
            yaw_err.push(wrap_angle(e.rpy_rad[2] - psi).abs());
            let c = nalgebra::Matrix3::from_fn(|i, j| e.covariance.position_m2[i][j]);
            let dv = nalgebra::Vector3::new(d[0], d[1], d[2]);
            nees.push(dv.dot(&(c.try_inverse().unwrap() * dv)));
            for (i, di) in d.iter().enumerate() {
                total += 1;
                if di.abs() <= 3.0 * c[(i, i)].sqrt() {
                    inside += 1;
                }
            }
        }
    }
    let e = nav.estimate().unwrap();
    Run {
        pos_err,
        yaw_err,
        nees,
        inside_3sigma: inside as f64 / total as f64,
        final_bias_err: wrap_angle(e.yaw_bias_rad - bias).abs(),
        final_sigma_h: (e.covariance.position_m2[0][0] + e.covariance.position_m2[1][1]).sqrt(),
        fix_outcomes,
    }
}

fn median(v: &[f64]) -> f64 {
    let mut s = v.to_vec();
    s.sort_by(f64::total_cmp);
    s[s.len() / 2]
}

fn max(v: &[f64]) -> f64 {
    v.iter().copied().fold(0.0, f64::max)
}

const STRAIGHT: Motion = Motion {
    u: 0.3,
    r: 0.0,
    psi0: 0.7,
};
const TURNING: Motion = Motion {
    u: 0.2,
    r: 0.2 / 1.5,
    psi0: 0.0,
};

#[test]
fn exact_readings_converge_to_the_truth() {
    for motion in [STRAIGHT, TURNING] {
        let r = run(motion, EXACT, 0, 120.0, 1e9, true, &|_, _| {});
        let tail = &r.pos_err[r.pos_err.len() - 100..];
        println!(
            "exact: final pos err max {:.2e} m, yaw {:.2e} rad",
            max(tail),
            max(&r.yaw_err)
        );
        assert!(max(tail) < 1e-3, "{}", max(tail));
        assert!(max(&r.yaw_err) < 1e-6);
    }
}

#[test]
fn noisy_run_is_consistent() {
    let mut all_nees = Vec::new();
    for seed in 0..4 {
        for motion in [STRAIGHT, TURNING] {
            let r = run(motion, default_noise(), seed, 300.0, 1e9, true, &|_, _| {});
            println!(
                "seed {seed}: pos err median {:.1} mm max {:.1} mm, yaw median {:.2}° max {:.2}°, \
                 mean NEES {:.2}, inside 3σ {:.3}, bias err {:.3}°",
                1e3 * median(&r.pos_err),
                1e3 * max(&r.pos_err),
                median(&r.yaw_err) / DEG,
                max(&r.yaw_err) / DEG,
                r.nees.iter().sum::<f64>() / r.nees.len() as f64,
                r.inside_3sigma,
                r.final_bias_err / DEG,
            );
            assert!(r.inside_3sigma >= 0.95, "{}", r.inside_3sigma);
            assert!(median(&r.pos_err) < 0.01);
            assert!(median(&r.yaw_err) < 0.5 * DEG);
            all_nees.extend(r.nees);
        }
    }
    // Average NEES of a consistent 3-D position estimate is 3; the samples are strongly
    // correlated in time, so the band is wide (not the i.i.d. χ² band).
    let mean = all_nees.iter().sum::<f64>() / all_nees.len() as f64;
    println!("mean NEES over all runs {mean:.2}");
    assert!((1.5..=6.0).contains(&mean), "{mean}");
}

#[test]
fn a_one_metre_outlier_fix_is_gated() {
    let r = run(STRAIGHT, default_noise(), 7, 60.0, 1e9, false, &|i, f| {
        if i == 50 {
            f.north_east_m[0] += 1.0;
        }
    });
    assert_eq!(r.fix_outcomes[0], UpdateOutcome::Initialised);
    assert!(
        matches!(r.fix_outcomes[50], UpdateOutcome::Rejected { nis, .. } if nis > 1000.0),
        "{:?}",
        r.fix_outcomes[50]
    );
    let accepted = r
        .fix_outcomes
        .iter()
        .filter(|o| matches!(o, UpdateOutcome::Accepted { .. }))
        .count();
    assert!(
        accepted + 2 >= r.fix_outcomes.len(),
        "{accepted} of {}",
        r.fix_outcomes.len()
    );
    // The outlier did not move the estimate.
    assert!(max(&r.pos_err) < 0.05, "{}", max(&r.pos_err));
}

#[test]
fn the_heading_bias_is_estimated_from_fixes_with_yaw() {
    let mut noise = default_noise();
    noise.bias0 = 3.0 * DEG;
    // Initialised by a fix without yaw (bias 0 ± 5°), then fixes with yaw from the 2nd on.
    let r = run(TURNING, noise, 3, 120.0, 1e9, true, &|i, f| {
        if i == 0 {
            f.yaw_rad = None;
        }
    });
    println!("bias error after 120 s: {:.3}°", r.final_bias_err / DEG);
    assert!(r.final_bias_err < 0.2 * DEG);
    let tail = &r.yaw_err[r.yaw_err.len() / 2..];
    assert!(median(tail) < 0.5 * DEG);
}

#[test]
fn dead_reckoning_drifts_as_the_dvl_noise_predicts() {
    // Fixes for 10 s, then 300 s of DVL + AHRS + depth only, straight at 0.3 m/s.
    let c = NavConfig::default();
    let sigma_v = (c.dvl_sigma_m_s.powi(2) + (c.dvl_sigma_fraction * STRAIGHT.u).powi(2)).sqrt();
    let t = 300.0;
    // Horizontal RMS of a random walk of σ_v per DVL reading (5 Hz) in two axes.
    let dvl_walk = sigma_v * (2.0 * t / 5.0_f64).sqrt();
    let seeds = 8;
    let dead_reckon = |config: &NavConfig, noise: Noise| {
        let (mut rms, mut sigma) = (0.0, 0.0);
        for seed in 0..seeds {
            let r = run_with(
                config.clone(),
                STRAIGHT,
                noise,
                100 + seed,
                10.0 + t,
                10.0,
                true,
                &|_, _| {},
            );
            rms += r.pos_err.last().unwrap().powi(2);
            sigma += r.final_sigma_h.powi(2);
        }
        ((rms / seeds as f64).sqrt(), (sigma / seeds as f64).sqrt())
    };
    // (1) Heading known (no AHRS yaw noise, bias or drift, exact fix yaw, and a filter told
    // so): only the DVL noise (and roll/pitch noise, second order) moves the estimate. (Told
    // otherwise, the filter lets the fixes' position noise leak into the bias through the
    // position–bias correlation, and the heading error then dominates as in (2).)
    let mut noise = default_noise();
    (noise.yaw, noise.fix_yaw, noise.bias0, noise.bias_rw) = (0.0, 0.0, 0.0, 0.0);
    let known_heading = NavConfig {
        fix_yaw_sigma_rad: 1e-6,
        ahrs_sigma_rpy_rad: [c.ahrs_sigma_rpy_rad[0], c.ahrs_sigma_rpy_rad[1], 1e-6],
        yaw_bias_random_walk_rad_per_sqrt_s: 0.0,
        ..NavConfig::default()
    };
    let (rms, sigma) = dead_reckon(&known_heading, noise);
    println!(
        "dead reckoning {t} s, heading known: RMS {:.1} mm, DVL random walk {:.1} mm, filter σ {:.1} mm",
        1e3 * rms,
        1e3 * dvl_walk,
        1e3 * sigma
    );
    assert!(
        rms > dvl_walk / 3.0 && rms < dvl_walk * 3.0,
        "{rms} vs {dvl_walk}"
    );
    // (2) All noise: the heading-bias error left by 10 s of fixes (≈ 0.1°) dominates, as
    // u T σ_b; the filter's own σ (which also lets the bias random-walk) covers it.
    let (rms, sigma) = dead_reckon(&c, default_noise());
    println!(
        "dead reckoning {t} s, all noise: RMS {:.1} mm, filter σ {:.1} mm",
        1e3 * rms,
        1e3 * sigma
    );
    assert!(rms > dvl_walk && rms < 2.0 * sigma, "{rms} vs σ {sigma}");
}

#[test]
fn bad_input_is_rejected() {
    assert!(matches!(
        Navigator::new(NavConfig {
            depth_sigma_m: -0.1,
            ..NavConfig::default()
        }),
        Err(NavError::InvalidConfig {
            name: "depth_sigma_m",
            ..
        })
    ));
    assert!(Navigator::new(NavConfig {
        gate_probability: 1.0,
        ..NavConfig::default()
    })
    .is_err());
    assert!(Navigator::new(NavConfig {
        dvl_sigma_m_s: f64::NAN,
        ..NavConfig::default()
    })
    .is_err());
    let mut nav = Navigator::new(NavConfig::default()).unwrap();
    assert!(matches!(
        nav.estimate(),
        Err(NavError::NotInitialised { .. })
    ));
    let ahrs = AhrsMeasurement {
        t_s: 1.0,
        rpy_rad: [0.0, 0.0, 0.3],
        angular_rate_rad_s: [0.0; 3],
    };
    assert!(matches!(
        nav.update_ahrs(&AhrsMeasurement {
            rpy_rad: [f64::NAN, 0.0, 0.0],
            ..ahrs
        }),
        Err(NavError::InvalidMeasurement { sensor: "AHRS", .. })
    ));
    assert!(nav
        .update_ahrs(&AhrsMeasurement {
            rpy_rad: [0.0, 1.6, 0.0],
            ..ahrs
        })
        .is_err());
    nav.update_ahrs(&ahrs).unwrap();
    let fix = FixMeasurement {
        t_s: 1.1,
        north_east_m: [1.0, 2.0],
        yaw_rad: Some(0.3),
        sigma_m: 0.02,
    };
    // A fix before any depth reading cannot initialise.
    assert_eq!(nav.update_fix(&fix).unwrap(), UpdateOutcome::Pending);
    assert!(matches!(
        nav.estimate(),
        Err(NavError::NotInitialised {
            missing: "depth and a fix"
        })
    ));
    nav.update_depth(&DepthMeasurement {
        t_s: 1.2,
        depth_m: 2.0,
    })
    .unwrap();
    assert!(matches!(
        nav.update_fix(&FixMeasurement {
            t_s: 1.3,
            sigma_m: -1.0,
            ..fix
        }),
        Err(NavError::InvalidMeasurement {
            field: "sigma_m",
            ..
        })
    ));
    assert!(nav
        .update_fix(&FixMeasurement {
            t_s: 1.3,
            sigma_m: 0.0,
            ..fix
        })
        .is_err());
    assert_eq!(
        nav.update_fix(&FixMeasurement { t_s: 1.3, ..fix }).unwrap(),
        UpdateOutcome::Initialised
    );
    let e = nav.estimate().unwrap();
    assert_eq!(e.position_ned_m, [1.0, 2.0, 2.0]);
    assert!(e.rpy_rad[2].abs() - 0.3 < 1e-12);
    // Out of order.
    assert!(matches!(
        nav.update_dvl(&DvlMeasurement {
            t_s: 1.0,
            velocity_body_m_s: [0.0; 3]
        }),
        Err(NavError::OutOfOrder { sensor: "DVL", .. })
    ));
    assert!(matches!(
        nav.predict_to(0.5),
        Err(NavError::OutOfOrder { .. })
    ));
    assert!(nav.predict_to(f64::INFINITY).is_err());
    assert!(nav
        .update_dvl(&DvlMeasurement {
            t_s: 1.4,
            velocity_body_m_s: [0.0, f64::NAN, 0.0]
        })
        .is_err());
    assert!(nav
        .update_depth(&DepthMeasurement {
            t_s: 1.4,
            depth_m: f64::INFINITY
        })
        .is_err());
    // The state is untouched by all of it.
    assert_eq!(nav.estimate().unwrap().position_ned_m, [1.0, 2.0, 2.0]);
    // process() skips and counts what update_* would reject.
    let s = nav
        .process(
            &[
                DvlMeasurement {
                    t_s: 1.5,
                    velocity_body_m_s: [0.1, 0.0, 0.0],
                },
                DvlMeasurement {
                    t_s: 0.2,
                    velocity_body_m_s: [0.1, 0.0, 0.0],
                },
            ],
            &[AhrsMeasurement { t_s: 1.45, ..ahrs }],
            &[DepthMeasurement {
                t_s: 1.6,
                depth_m: f64::NAN,
            }],
            &[],
        )
        .unwrap();
    assert_eq!((s.applied, s.stale, s.invalid), (2, 1, 1));
    let e = nav.estimate().unwrap();
    assert!(e
        .position_ned_m
        .iter()
        .chain(&e.velocity_body_m_s)
        .all(|v| v.is_finite()));
    assert!((e.t_s - 1.5).abs() < 1e-12);
}

#[test]
fn a_persistent_offset_resets_the_filter() {
    // After the vehicle is (say) carried 2 m by hand, every fix is gated; after
    // max_consecutive_fix_rejections of them the next one resets the position.
    let r = run(STRAIGHT, default_noise(), 11, 40.0, 1e9, true, &|i, f| {
        if i >= 30 {
            f.north_east_m[1] += 2.0;
        }
    });
    let max_rej = NavConfig::default().max_consecutive_fix_rejections as usize;
    assert!(r.fix_outcomes[30..30 + max_rej]
        .iter()
        .all(|o| matches!(o, UpdateOutcome::Rejected { .. })));
    assert_eq!(r.fix_outcomes[30 + max_rej], UpdateOutcome::Reset);
    assert!(r.fix_outcomes[31 + max_rej..]
        .iter()
        .all(|o| matches!(o, UpdateOutcome::Accepted { .. })));
}
