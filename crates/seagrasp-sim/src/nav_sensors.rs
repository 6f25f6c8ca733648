//! The Girona 500's navigation sensors, simulated from plain truth values: a Doppler velocity
//! log (DVL), an attitude and heading reference system (AHRS), a pressure depth sensor and the
//! absolute fixes of the down-looking camera over the tank's floor markers (paper 2 §5.3:
//! "visual markers placed on the floor of the water tank were used for accurate visual-based
//! navigation"). [`NavSensorSim::sample`] turns the truth at one instant into the
//! `seagrasp-hal` readings that fell due since the previous call.
//!
//! The sensor simulation takes the truth as plain values ([`TruthState`]); it does not know the
//! vehicle model that produced it. Every random quantity comes from a seeded ChaCha8 stream per
//! sensor, so changing one sensor's rate does not change another's noise.
//!
//! ## Noise parameters (defaults) and where they come from
//!
//! The numbers are typical of each device class; the per-reading white-noise reading of
//! datasheet accuracies is an assumption where marked.
//!
//! * **DVL**, 5 Hz: per-axis white noise σ = √(1.5 mm/s² + (0.3 % of speed)²). Teledyne RDI's
//!   600 kHz–1.2 MHz bottom-track DVLs (Explorer, Workhorse Navigator; Girona 500 carries one
//!   of this class, Ribas et al., IEEE/ASME TMech 2012) quote long-term accuracy of
//!   ±0.2–0.4 % ± 1–2 mm/s; treating it as white per-ping noise is an assumption. Bottom lock
//!   between 0.3 m and 30 m altitude (assumption for a tank-sized, high-frequency DVL); no
//!   reading outside it.
//! * **AHRS**, 20 Hz: roll and pitch white σ 0.1°, yaw white σ 0.3°, plus a heading bias that
//!   starts at 2° and random-walks at 1°/√h (the magnetometer-aided heading of a MEMS AHRS of
//!   the Xsens MTi class: datasheet heading accuracy ~1°, roll/pitch 0.2–0.3° RMS; near a tank's
//!   steel and concrete the heading is biased and wanders — the split into white noise and
//!   random-walk bias is an assumption). Gyro rates white σ 0.001 rad/s (MTi-class gyro noise
//!   density ~0.01°/s/√Hz over a ~10 Hz bandwidth gives ~0.0006 rad/s).
//! * **Depth**, 10 Hz: white σ 1 cm (0.01 % of full scale of a 10 bar pressure sensor, the
//!   Keller / Valeport class; assumption).
//! * **Marker fixes**, 2 Hz while the vehicle is over the marker field at an altitude the
//!   down-looking camera can read a marker from (0.5–4 m): north/east σ 1.5 cm, yaw σ 0.5°
//!   (a square fiducial of ~20 cm seen from ~2 m by a 1-megapixel camera; assumption),
//!   detected with probability 0.9 per frame, and 1 % of fixes are outliers displaced by
//!   0.5–1.5 m in a random direction (a misidentified marker; assumption).
//!
//! ## Timing
//!
//! Each sensor reads at its own rate, starting at the first call. A reading is stamped with the
//! time of the call at which it fell due and takes that call's truth, so the caller should
//! sample at least as fast as the fastest sensor (20 Hz by default); readings that fell due
//! more than once between two calls are emitted once.

use crate::SimError;
use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;
use rand_distr::{Distribution, StandardNormal};
use seagrasp_hal::{AhrsReading, DepthReading, DvlReading, NavigationReadings, PositionFix};
use serde::{Deserialize, Serialize};

const DEG: f64 = std::f64::consts::PI / 180.0;

/// The truth at one instant, as plain values (NED world, body x forward, y starboard, z down;
/// zyx roll–pitch–yaw, Fossen).
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct TruthState {
    /// Vehicle origin in NED, metres.
    pub position_ned_m: [f64; 3],
    /// `[roll, pitch, yaw]` of the body in NED, radians.
    pub rpy_rad: [f64; 3],
    /// Body velocity over the ground `[u, v, w]`, m/s.
    pub velocity_body_m_s: [f64; 3],
    /// Body rates `[p, q, r]`, rad/s.
    pub angular_rate_rad_s: [f64; 3],
    /// Distance from the vehicle origin down to the floor, metres.
    pub altitude_m: f64,
}

/// The DVL (see the module docs for the defaults' sources).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct DvlConfig {
    /// Ping rate, Hz (0 = off).
    pub rate_hz: f64,
    /// White noise floor per axis, m/s.
    pub sigma_m_s: f64,
    /// Speed-proportional σ, fraction of the speed.
    pub sigma_fraction: f64,
    /// Lowest altitude with bottom lock, metres.
    pub min_altitude_m: f64,
    /// Highest altitude with bottom lock, metres.
    pub max_altitude_m: f64,
}

impl Default for DvlConfig {
    fn default() -> Self {
        Self {
            rate_hz: 5.0,
            sigma_m_s: 0.0015,
            sigma_fraction: 0.003,
            min_altitude_m: 0.3,
            max_altitude_m: 30.0,
        }
    }
}

/// The AHRS (see the module docs).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct AhrsConfig {
    /// Output rate, Hz (0 = off).
    pub rate_hz: f64,
    /// White σ of roll and pitch, radians.
    pub sigma_roll_pitch_rad: f64,
    /// White σ of yaw, radians.
    pub sigma_yaw_rad: f64,
    /// Heading bias at the start, radians (reported yaw = true yaw + bias + noise).
    pub initial_yaw_bias_rad: f64,
    /// Random-walk density of the heading bias, rad/√s.
    pub yaw_bias_random_walk_rad_per_sqrt_s: f64,
    /// White σ of the gyro rates, rad/s.
    pub sigma_rate_rad_s: f64,
}

impl Default for AhrsConfig {
    fn default() -> Self {
        Self {
            rate_hz: 20.0,
            sigma_roll_pitch_rad: 0.1 * DEG,
            sigma_yaw_rad: 0.3 * DEG,
            initial_yaw_bias_rad: 2.0 * DEG,
            yaw_bias_random_walk_rad_per_sqrt_s: 1.0 * DEG / 60.0,
            sigma_rate_rad_s: 0.001,
        }
    }
}

/// The pressure depth sensor (see the module docs).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct DepthConfig {
    /// Output rate, Hz (0 = off).
    pub rate_hz: f64,
    /// White σ, metres.
    pub sigma_m: f64,
}

impl Default for DepthConfig {
    fn default() -> Self {
        Self {
            rate_hz: 10.0,
            sigma_m: 0.01,
        }
    }
}

/// The floor-marker fixes of the down-looking camera (paper 2 §5.3; see the module docs).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct MarkerFixConfig {
    /// Camera frames processed per second, Hz (0 = off).
    pub rate_hz: f64,
    /// Probability a processed frame yields a fix when a marker is in view.
    pub detection_probability: f64,
    /// White σ of north and east, metres (also the σ the fix reports).
    pub sigma_m: f64,
    /// White σ of the yaw, radians.
    pub yaw_sigma_rad: f64,
    /// Probability a fix is an outlier.
    pub outlier_probability: f64,
    /// Typical outlier displacement, metres (uniform in 0.5–1.5 × this, random direction).
    pub outlier_offset_m: f64,
    /// `[min, max]` north of the marker field, metres.
    pub field_north_m: [f64; 2],
    /// `[min, max]` east of the marker field, metres.
    pub field_east_m: [f64; 2],
    /// `[min, max]` altitude at which the camera reads a marker, metres.
    pub altitude_m: [f64; 2],
}

impl Default for MarkerFixConfig {
    fn default() -> Self {
        Self {
            rate_hz: 2.0,
            detection_probability: 0.9,
            sigma_m: 0.015,
            yaw_sigma_rad: 0.5 * DEG,
            outlier_probability: 0.01,
            outlier_offset_m: 1.0,
            field_north_m: [-5.0, 5.0],
            field_east_m: [-5.0, 5.0],
            altitude_m: [0.5, 4.0],
        }
    }
}

/// All four sensors.
#[derive(Debug, Clone, Default, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct NavSensorConfig {
    /// The DVL.
    pub dvl: DvlConfig,
    /// The AHRS.
    pub ahrs: AhrsConfig,
    /// The depth sensor.
    pub depth: DepthConfig,
    /// The marker fixes.
    pub fix: MarkerFixConfig,
}

fn check(name: &str, value: f64, ok: bool, reason: &str) -> Result<(), SimError> {
    if value.is_finite() && ok {
        Ok(())
    } else {
        Err(SimError::InvalidParameter {
            name: name.to_string(),
            value: value.to_string(),
            reason: reason.to_string(),
        })
    }
}

impl NavSensorConfig {
    /// Checks every value: rates and σ finite and ≥ 0, probabilities in [0, 1], ranges ordered.
    ///
    /// # Errors
    /// [`SimError::InvalidParameter`] naming the first bad value.
    pub fn validate(&self) -> Result<(), SimError> {
        let non_negative = [
            ("dvl.rate_hz", self.dvl.rate_hz),
            ("dvl.sigma_m_s", self.dvl.sigma_m_s),
            ("dvl.sigma_fraction", self.dvl.sigma_fraction),
            ("dvl.min_altitude_m", self.dvl.min_altitude_m),
            ("ahrs.rate_hz", self.ahrs.rate_hz),
            ("ahrs.sigma_roll_pitch_rad", self.ahrs.sigma_roll_pitch_rad),
            ("ahrs.sigma_yaw_rad", self.ahrs.sigma_yaw_rad),
            (
                "ahrs.yaw_bias_random_walk_rad_per_sqrt_s",
                self.ahrs.yaw_bias_random_walk_rad_per_sqrt_s,
            ),
            ("ahrs.sigma_rate_rad_s", self.ahrs.sigma_rate_rad_s),
            ("depth.rate_hz", self.depth.rate_hz),
            ("depth.sigma_m", self.depth.sigma_m),
            ("fix.rate_hz", self.fix.rate_hz),
            ("fix.yaw_sigma_rad", self.fix.yaw_sigma_rad),
            ("fix.outlier_offset_m", self.fix.outlier_offset_m),
        ];
        for (name, v) in non_negative {
            check(name, v, v >= 0.0, "must be finite and ≥ 0")?;
        }
        let f = &self.fix;
        check(
            "fix.sigma_m",
            f.sigma_m,
            f.sigma_m > 0.0,
            "must be finite and > 0 (a fix reports it)",
        )?;
        for (name, v) in [
            ("fix.detection_probability", f.detection_probability),
            ("fix.outlier_probability", f.outlier_probability),
        ] {
            check(
                name,
                v,
                (0.0..=1.0).contains(&v),
                "must be a probability in [0, 1]",
            )?;
        }
        let d = &self.dvl;
        check(
            "dvl.max_altitude_m",
            d.max_altitude_m,
            d.max_altitude_m >= d.min_altitude_m,
            "must be finite and ≥ dvl.min_altitude_m",
        )?;
        check(
            "ahrs.initial_yaw_bias_rad",
            self.ahrs.initial_yaw_bias_rad,
            true,
            "must be finite",
        )?;
        for (name, r) in [
            ("fix.field_north_m", f.field_north_m),
            ("fix.field_east_m", f.field_east_m),
            ("fix.altitude_m", f.altitude_m),
        ] {
            check(name, r[0], r[1].is_finite(), "must be finite")?;
            check(
                name,
                r[1],
                r[1] >= r[0],
                "must be [min, max] with max ≥ min",
            )?;
        }
        Ok(())
    }
}

/// One sensor's schedule and noise stream.
#[derive(Debug, Clone)]
struct Channel {
    period_s: Option<f64>,
    next_t_s: Option<f64>,
    rng: ChaCha8Rng,
}

impl Channel {
    fn new(rate_hz: f64, seed: u64, stream: u64) -> Self {
        let mut rng = ChaCha8Rng::seed_from_u64(seed);
        rng.set_stream(stream);
        Self {
            period_s: (rate_hz > 0.0).then(|| 1.0 / rate_hz),
            next_t_s: None,
            rng,
        }
    }

    /// Whether a reading falls due at `t_s` (and schedules the next).
    fn due(&mut self, t_s: f64) -> bool {
        let Some(period) = self.period_s else {
            return false;
        };
        match self.next_t_s {
            None => {
                self.next_t_s = Some(t_s + period);
                true
            }
            Some(next) if t_s >= next - 1e-9 => {
                let mut n = next + period;
                while n <= t_s + 1e-9 {
                    n += period;
                }
                self.next_t_s = Some(n);
                true
            }
            Some(_) => false,
        }
    }

    fn gauss(&mut self, sigma: f64) -> f64 {
        let z: f64 = StandardNormal.sample(&mut self.rng);
        sigma * z
    }
}

/// The simulated navigation sensors.
#[derive(Debug, Clone)]
pub struct NavSensorSim {
    config: NavSensorConfig,
    dvl: Channel,
    ahrs: Channel,
    depth: Channel,
    fix: Channel,
    yaw_bias_rad: f64,
    last_ahrs_t_s: Option<f64>,
    last_t_s: Option<f64>,
}

fn wrap(a: f64) -> f64 {
    let pi = std::f64::consts::PI;
    (a + pi).rem_euclid(2.0 * pi) - pi
}

impl NavSensorSim {
    /// Sensors with the given parameters and noise seed.
    ///
    /// # Errors
    /// [`SimError::InvalidParameter`] from [`NavSensorConfig::validate`].
    pub fn new(config: NavSensorConfig, seed: u64) -> Result<Self, SimError> {
        config.validate()?;
        Ok(Self {
            dvl: Channel::new(config.dvl.rate_hz, seed, 1),
            ahrs: Channel::new(config.ahrs.rate_hz, seed, 2),
            depth: Channel::new(config.depth.rate_hz, seed, 3),
            fix: Channel::new(config.fix.rate_hz, seed, 4),
            yaw_bias_rad: config.ahrs.initial_yaw_bias_rad,
            last_ahrs_t_s: None,
            last_t_s: None,
            config,
        })
    }

    /// The parameters.
    pub fn config(&self) -> &NavSensorConfig {
        &self.config
    }

    /// The AHRS's current heading bias, radians (truth, for scoring only).
    pub fn yaw_bias_rad(&self) -> f64 {
        self.yaw_bias_rad
    }

    /// The readings that fell due at `t_s` given the truth then (see the module docs).
    ///
    /// # Errors
    /// [`SimError::InvalidParameter`] for a non-finite or decreasing time or a non-finite
    /// truth value.
    pub fn sample(&mut self, t_s: f64, truth: &TruthState) -> Result<NavigationReadings, SimError> {
        check("t_s", t_s, true, "must be finite")?;
        if let Some(last) = self.last_t_s {
            check("t_s", t_s, t_s >= last, "must not decrease between calls")?;
        }
        let values = truth
            .position_ned_m
            .iter()
            .chain(&truth.rpy_rad)
            .chain(&truth.velocity_body_m_s)
            .chain(&truth.angular_rate_rad_s)
            .chain(std::iter::once(&truth.altitude_m));
        for &v in values {
            check("truth", v, true, "every truth value must be finite")?;
        }
        self.last_t_s = Some(t_s);
        let mut out = NavigationReadings::default();
        let c = &self.config;

        if self.ahrs.due(t_s) {
            let dt = self.last_ahrs_t_s.map_or(0.0, |t0| t_s - t0);
            self.last_ahrs_t_s = Some(t_s);
            self.yaw_bias_rad += self
                .ahrs
                .gauss(c.ahrs.yaw_bias_random_walk_rad_per_sqrt_s * dt.sqrt());
            let [r, p, y] = truth.rpy_rad;
            let a = &c.ahrs;
            let rpy_rad = [
                r + self.ahrs.gauss(a.sigma_roll_pitch_rad),
                p + self.ahrs.gauss(a.sigma_roll_pitch_rad),
                wrap(y + self.yaw_bias_rad + self.ahrs.gauss(a.sigma_yaw_rad)),
            ];
            let w = truth.angular_rate_rad_s;
            let angular_rate_rad_s = [
                w[0] + self.ahrs.gauss(a.sigma_rate_rad_s),
                w[1] + self.ahrs.gauss(a.sigma_rate_rad_s),
                w[2] + self.ahrs.gauss(a.sigma_rate_rad_s),
            ];
            out.ahrs.push(AhrsReading {
                t_s,
                rpy_rad,
                angular_rate_rad_s,
            });
        }

        if self.depth.due(t_s) {
            let depth_m = truth.position_ned_m[2] + self.depth.gauss(c.depth.sigma_m);
            out.depth.push(DepthReading { t_s, depth_m });
        }

        let d = &c.dvl;
        if self.dvl.due(t_s) && (d.min_altitude_m..=d.max_altitude_m).contains(&truth.altitude_m) {
            let v = truth.velocity_body_m_s;
            let speed = (v[0] * v[0] + v[1] * v[1] + v[2] * v[2]).sqrt();
            let sigma = (d.sigma_m_s.powi(2) + (d.sigma_fraction * speed).powi(2)).sqrt();
            let velocity_body_m_s = [
                v[0] + self.dvl.gauss(sigma),
                v[1] + self.dvl.gauss(sigma),
                v[2] + self.dvl.gauss(sigma),
            ];
            out.dvl.push(DvlReading {
                t_s,
                velocity_body_m_s,
            });
        }

        let f = &c.fix;
        let [n, e, _] = truth.position_ned_m;
        let in_view = (f.field_north_m[0]..=f.field_north_m[1]).contains(&n)
            && (f.field_east_m[0]..=f.field_east_m[1]).contains(&e)
            && (f.altitude_m[0]..=f.altitude_m[1]).contains(&truth.altitude_m);
        if self.fix.due(t_s) && in_view {
            // Draw every variate on every due frame, so the stream does not depend on outcomes.
            let detected = self.fix.rng.random::<f64>() < f.detection_probability;
            let outlier = self.fix.rng.random::<f64>() < f.outlier_probability;
            let offset = f.outlier_offset_m * (0.5 + self.fix.rng.random::<f64>());
            let dir = 2.0 * std::f64::consts::PI * self.fix.rng.random::<f64>();
            let noise = [
                self.fix.gauss(f.sigma_m),
                self.fix.gauss(f.sigma_m),
                self.fix.gauss(f.yaw_sigma_rad),
            ];
            if detected {
                let (dn, de) = if outlier {
                    (offset * dir.cos(), offset * dir.sin())
                } else {
                    (0.0, 0.0)
                };
                out.fixes.push(PositionFix {
                    t_s,
                    north_east_m: [n + noise[0] + dn, e + noise[1] + de],
                    yaw_rad: Some(wrap(truth.rpy_rad[2] + noise[2])),
                    sigma_m: f.sigma_m,
                });
            }
        }
        Ok(out)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn truth() -> TruthState {
        TruthState {
            position_ned_m: [1.0, 2.0, 3.0],
            rpy_rad: [0.0, 0.0, 0.5],
            velocity_body_m_s: [0.2, 0.0, 0.0],
            angular_rate_rad_s: [0.0; 3],
            altitude_m: 2.0,
        }
    }

    fn count(sim: &mut NavSensorSim, seconds: f64, truth: &TruthState) -> [usize; 4] {
        let mut n = [0; 4];
        for k in 0..=(seconds * 100.0).round() as usize {
            let r = sim.sample(k as f64 * 0.01, truth).unwrap();
            n[0] += r.dvl.len();
            n[1] += r.ahrs.len();
            n[2] += r.depth.len();
            n[3] += r.fixes.len();
        }
        n
    }

    #[test]
    fn sensors_read_at_their_rates() {
        let mut config = NavSensorConfig::default();
        config.fix.detection_probability = 1.0;
        let mut sim = NavSensorSim::new(config, 1).unwrap();
        // 10 s at 100 Hz: 5, 20, 10 and 2 Hz, the first reading at t = 0.
        assert_eq!(count(&mut sim, 10.0, &truth()), [51, 201, 101, 21]);
    }

    #[test]
    fn no_bottom_lock_or_marker_out_of_range() {
        let mut sim = NavSensorSim::new(NavSensorConfig::default(), 1).unwrap();
        let high = TruthState {
            altitude_m: 40.0,
            ..truth()
        };
        let n = count(&mut sim, 5.0, &high);
        assert_eq!((n[0], n[3]), (0, 0));
        assert!(n[1] > 0 && n[2] > 0);
        let off_field = TruthState {
            position_ned_m: [9.0, 0.0, 3.0],
            ..truth()
        };
        let mut sim = NavSensorSim::new(NavSensorConfig::default(), 1).unwrap();
        let n = count(&mut sim, 5.0, &off_field);
        assert!(n[0] > 0);
        assert_eq!(n[3], 0);
    }

    #[test]
    fn noise_is_seeded_and_of_the_configured_size() {
        let run = |seed| {
            let mut sim = NavSensorSim::new(NavSensorConfig::default(), seed).unwrap();
            let mut depth = Vec::new();
            for k in 0..20_000 {
                let r = sim.sample(f64::from(k) * 0.1, &truth()).unwrap();
                depth.extend(r.depth.iter().map(|d| d.depth_m - 3.0));
            }
            (depth, sim.yaw_bias_rad())
        };
        let (a, bias_a) = run(5);
        let (b, _) = run(5);
        let (c, _) = run(6);
        assert_eq!(a, b);
        assert_ne!(a, c);
        let sd = (a.iter().map(|x| x * x).sum::<f64>() / a.len() as f64).sqrt();
        assert!((sd - 0.01).abs() < 0.0005, "{sd}");
        // 2000 s of a 1°/√h random walk from 2°: a few tenths of a degree away.
        assert!((bias_a - 2.0 * DEG).abs() < 3.0 * DEG / 60.0 * 2000.0_f64.sqrt());
        assert!(bias_a != 2.0 * DEG);
    }

    #[test]
    fn outliers_and_detection_are_as_configured() {
        let mut config = NavSensorConfig::default();
        config.fix.outlier_probability = 0.1;
        let mut sim = NavSensorSim::new(config, 2).unwrap();
        let (mut fixes, mut outliers) = (0, 0);
        for k in 0..10_000 {
            for f in sim.sample(f64::from(k) * 0.5, &truth()).unwrap().fixes {
                fixes += 1;
                let d =
                    ((f.north_east_m[0] - 1.0).powi(2) + (f.north_east_m[1] - 2.0).powi(2)).sqrt();
                if d > 0.3 {
                    outliers += 1;
                }
            }
        }
        assert!((8_700..9_300).contains(&fixes), "{fixes}");
        assert!((700..1_100).contains(&outliers), "{outliers}");
    }

    #[test]
    fn bad_config_and_input_are_errors() {
        let mut c = NavSensorConfig::default();
        c.dvl.sigma_m_s = -1.0;
        assert!(
            matches!(NavSensorSim::new(c, 0), Err(SimError::InvalidParameter { name, .. }) if name == "dvl.sigma_m_s")
        );
        let mut c = NavSensorConfig::default();
        c.fix.detection_probability = 1.5;
        assert!(NavSensorSim::new(c, 0).is_err());
        let mut c = NavSensorConfig::default();
        c.fix.altitude_m = [4.0, 1.0];
        assert!(NavSensorSim::new(c, 0).is_err());
        let mut c = NavSensorConfig::default();
        c.ahrs.rate_hz = f64::NAN;
        assert!(NavSensorSim::new(c, 0).is_err());
        let mut sim = NavSensorSim::new(NavSensorConfig::default(), 0).unwrap();
        sim.sample(1.0, &truth()).unwrap();
        assert!(sim.sample(0.5, &truth()).is_err());
        assert!(sim.sample(f64::NAN, &truth()).is_err());
        let bad = TruthState {
            altitude_m: f64::NAN,
            ..truth()
        };
        assert!(sim.sample(2.0, &bad).is_err());
    }
}
