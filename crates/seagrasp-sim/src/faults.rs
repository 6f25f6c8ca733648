//! Seeded hardware and world faults around a [`SimWorld`], behind the same HAL traits, so a
//! mission meets them exactly where it would meet them on hardware (issue 16, item 1).
//!
//! [`FaultySim`] wraps the world and corrupts what passes through the traits:
//!
//! | category | faults | where |
//! |---|---|---|
//! | `camera` | a dropped frame ([`HalError::NoFrame`]), an exposure spike (the frame's pixels times a gain, saturating), a frozen frame (the last image again, with a new time and sequence number) | [`CameraSource::capture`] |
//! | `encoders` | noise bursts, a constant bias per joint, a frozen reading (the last positions again) | [`ArmDriver::read_joints`] |
//! | `servos` | a lagging joint (an extra first-order lag on its command), a stalled joint (it does not move whatever it is told) | [`ArmDriver::command_velocities`], every physics step |
//! | `gripper` | a weak motor (every duty scaled down: slower and weaker) | [`GripperDriver::set_pwm`] |
//! | `world` | the object drifting, the object nudged once, a turbidity spike | every physics step |
//!
//! The detector's faults live with the detector ([`seagrasp_vision`'s `FaultInjector`], which
//! this crate does not depend on); the experiments combine both.
//!
//! Windowed faults (exposure spikes, frozen frames, noise bursts, frozen encoders, lag, stall,
//! turbidity spikes) start as a Poisson process in simulated time (`rate_hz`) and last a
//! duration drawn uniformly from `duration_s`; a window that falls on one joint picks it
//! uniformly. Every category draws from its own stream of the seed, so turning one on does not
//! change another's draws. [`FaultySim::record`] reports what was realised: counts, seconds
//! spent in each window, and the per-trial draws.
//!
//! The default rates are a robustness profile of this crate's choosing (no public data set
//! gives fault rates for small underwater arms): a few windows of each kind per minute, each
//! a fraction of a second to a few seconds long, and each per-trial fault in one trial of five.

use crate::{SimError, SimWorld};
use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;
use rand_distr::{Distribution, Exp, Normal};
use seagrasp_geometry::{CameraModel, Pose};
use seagrasp_hal::{
    ArmDriver, CameraSource, Clock, Frame, GripperDriver, GripperState, HalError, JointState,
};
use serde::{Deserialize, Serialize};

/// A fault that comes and goes: windows starting at `rate_hz` (Poisson), each lasting a
/// duration uniform in `duration_s`.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Windows {
    /// Mean number of windows starting per second of simulated time, 1/s (0: never).
    pub rate_hz: f64,
    /// Shortest and longest window, seconds.
    pub duration_s: [f64; 2],
}

impl Windows {
    /// Never.
    pub const NEVER: Self = Self {
        rate_hz: 0.0,
        duration_s: [0.0, 0.0],
    };

    fn validate(&self, name: &str) -> Result<(), SimError> {
        check(
            &format!("{name}.rate_hz"),
            self.rate_hz,
            (0.0..=100.0).contains(&self.rate_hz),
            "must be in [0, 100] per second",
        )?;
        check_range(&format!("{name}.duration_s"), self.duration_s, 0.0, 3600.0)
    }
}

/// Camera faults.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct CameraFaults {
    /// Probability that a capture returns no frame ([`HalError::NoFrame`]).
    pub drop_probability: f64,
    /// Exposure spikes (the auto-exposure overshooting).
    pub exposure_spike: Windows,
    /// Gain of a spike's frames (every channel of the 8-bit image times it, saturating):
    /// uniform in this range, one draw per spike.
    pub exposure_gain: [f64; 2],
    /// Frozen frames (the driver hands out its last buffer again).
    pub freeze: Windows,
}

impl Default for CameraFaults {
    fn default() -> Self {
        Self {
            drop_probability: 0.05,
            exposure_spike: Windows {
                rate_hz: 0.05,
                duration_s: [0.3, 1.0],
            },
            exposure_gain: [2.0, 4.0],
            freeze: Windows {
                rate_hz: 0.03,
                duration_s: [0.5, 1.5],
            },
        }
    }
}

/// Encoder faults.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct EncoderFaults {
    /// Noise bursts (electrical interference): every joint's reading gets extra Gaussian noise.
    pub burst: Windows,
    /// Standard deviation of a burst's extra noise, radians.
    pub burst_noise_rad: f64,
    /// Each joint's reading is off by a constant drawn uniformly in ±this for the whole run
    /// (an offset that drifted since calibration), radians.
    pub bias_rad: f64,
    /// Frozen readings (a stale bus message): the last positions again, velocities still
    /// live.
    pub freeze: Windows,
}

impl Default for EncoderFaults {
    fn default() -> Self {
        Self {
            burst: Windows {
                rate_hz: 0.05,
                duration_s: [0.2, 0.8],
            },
            burst_noise_rad: 0.02,
            bias_rad: 0.002,
            freeze: Windows {
                rate_hz: 0.03,
                duration_s: [0.2, 1.0],
            },
        }
    }
}

/// Servo faults.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct ServoFaults {
    /// One joint lags: its command passes through an extra first-order lag.
    pub lag: Windows,
    /// That lag's time constant, seconds.
    pub lag_time_constant_s: f64,
    /// One joint stalls: it holds its position whatever it is commanded.
    pub stall: Windows,
}

impl Default for ServoFaults {
    fn default() -> Self {
        Self {
            lag: Windows {
                rate_hz: 0.03,
                duration_s: [1.0, 3.0],
            },
            lag_time_constant_s: 0.3,
            stall: Windows {
                rate_hz: 0.03,
                duration_s: [0.5, 2.0],
            },
        }
    }
}

/// Gripper faults.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct GripperFaults {
    /// Probability that the run's gripper motor is weak.
    pub weak_probability: f64,
    /// A weak motor turns every duty `u` into `k · u`, `k` uniform in this range (slower when
    /// free, weaker at stall: the simulator's force is duty × stall force).
    pub weak_factor: [f64; 2],
}

impl Default for GripperFaults {
    fn default() -> Self {
        Self {
            weak_probability: 0.2,
            weak_factor: [0.05, 0.25],
        }
    }
}

/// World faults: what happens to the scene.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct WorldFaults {
    /// Probability that the run's target (the scene's first object) drifts with a current.
    pub drift_probability: f64,
    /// Drift speed, m/s, uniform in this range, in a uniform horizontal direction.
    pub drift_speed_m_s: [f64; 2],
    /// Probability that the target is nudged once (by a fish, say).
    pub nudge_probability: f64,
    /// When the nudge happens, seconds after the start, uniform in this range.
    pub nudge_time_s: [f64; 2],
    /// How far it moves, metres (uniform, horizontal, in a uniform direction).
    pub nudge_distance_m: [f64; 2],
    /// How much it turns, radians (uniform magnitude, either sign).
    pub nudge_yaw_rad: [f64; 2],
    /// Turbidity spikes (a cloud of silt passing).
    pub turbidity_spike: Windows,
    /// Turbidity added during a spike (uniform per spike; see
    /// [`crate::WaterOptics::with_turbidity`]).
    pub turbidity_added: [f64; 2],
}

impl Default for WorldFaults {
    fn default() -> Self {
        Self {
            drift_probability: 0.2,
            drift_speed_m_s: [0.0005, 0.002],
            nudge_probability: 0.2,
            nudge_time_s: [2.0, 10.0],
            nudge_distance_m: [0.01, 0.03],
            nudge_yaw_rad: [0.0, 0.3],
            turbidity_spike: Windows {
                rate_hz: 0.03,
                duration_s: [1.0, 3.0],
            },
            turbidity_added: [0.2, 0.6],
        }
    }
}

/// Every hardware and world fault category; `None` turns a category off.
#[derive(Debug, Clone, Copy, PartialEq, Default, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct HardwareFaults {
    /// Camera faults.
    pub camera: Option<CameraFaults>,
    /// Encoder faults.
    pub encoders: Option<EncoderFaults>,
    /// Servo faults.
    pub servos: Option<ServoFaults>,
    /// Gripper faults.
    pub gripper: Option<GripperFaults>,
    /// World faults.
    pub world: Option<WorldFaults>,
}

impl HardwareFaults {
    /// Every category at its default rates.
    pub fn all() -> Self {
        Self {
            camera: Some(CameraFaults::default()),
            encoders: Some(EncoderFaults::default()),
            servos: Some(ServoFaults::default()),
            gripper: Some(GripperFaults::default()),
            world: Some(WorldFaults::default()),
        }
    }

    /// True if no category is on.
    pub fn is_none(&self) -> bool {
        *self == Self::default()
    }

    /// Checks every rate, probability and range; the error names the field (like
    /// `camera.freeze.duration_s`) and its value.
    ///
    /// # Errors
    /// [`SimError::InvalidParameter`].
    pub fn validate(&self) -> Result<(), SimError> {
        if let Some(c) = &self.camera {
            check_probability("camera.drop_probability", c.drop_probability)?;
            c.exposure_spike.validate("camera.exposure_spike")?;
            check_range("camera.exposure_gain", c.exposure_gain, 0.0, 100.0)?;
            c.freeze.validate("camera.freeze")?;
        }
        if let Some(e) = &self.encoders {
            e.burst.validate("encoders.burst")?;
            check_nonneg("encoders.burst_noise_rad", e.burst_noise_rad, 1.0)?;
            check_nonneg("encoders.bias_rad", e.bias_rad, 1.0)?;
            e.freeze.validate("encoders.freeze")?;
        }
        if let Some(s) = &self.servos {
            s.lag.validate("servos.lag")?;
            check(
                "servos.lag_time_constant_s",
                s.lag_time_constant_s,
                s.lag_time_constant_s > 0.0 && s.lag_time_constant_s <= 100.0,
                "must be in (0, 100] seconds",
            )?;
            s.stall.validate("servos.stall")?;
        }
        if let Some(g) = &self.gripper {
            check_probability("gripper.weak_probability", g.weak_probability)?;
            check_range("gripper.weak_factor", g.weak_factor, 0.0, 1.0)?;
        }
        if let Some(w) = &self.world {
            check_probability("world.drift_probability", w.drift_probability)?;
            check_range("world.drift_speed_m_s", w.drift_speed_m_s, 0.0, 1.0)?;
            check_probability("world.nudge_probability", w.nudge_probability)?;
            check_range("world.nudge_time_s", w.nudge_time_s, 0.0, 1e6)?;
            check_range("world.nudge_distance_m", w.nudge_distance_m, 0.0, 10.0)?;
            check_range(
                "world.nudge_yaw_rad",
                w.nudge_yaw_rad,
                0.0,
                std::f64::consts::PI,
            )?;
            w.turbidity_spike.validate("world.turbidity_spike")?;
            check_range("world.turbidity_added", w.turbidity_added, 0.0, 3.0)?;
        }
        Ok(())
    }
}

fn check(name: &str, value: f64, ok: bool, reason: &str) -> Result<(), SimError> {
    if value.is_finite() && ok {
        Ok(())
    } else {
        Err(SimError::InvalidParameter {
            name: format!("faults.{name}"),
            value: value.to_string(),
            reason: reason.into(),
        })
    }
}

fn check_probability(name: &str, p: f64) -> Result<(), SimError> {
    check(
        name,
        p,
        (0.0..=1.0).contains(&p),
        "must be a probability in [0, 1]",
    )
}

fn check_nonneg(name: &str, v: f64, max: f64) -> Result<(), SimError> {
    check(name, v, (0.0..=max).contains(&v), "must be in [0, max]")
}

fn check_range(name: &str, [lo, hi]: [f64; 2], min: f64, max: f64) -> Result<(), SimError> {
    check(name, lo, min <= lo && lo <= hi, "needs min ≤ lo ≤ hi ≤ max")?;
    check(name, hi, hi <= max, "needs min ≤ lo ≤ hi ≤ max")
}

/// What one kind of window did: how many started and how long they lasted in all.
#[derive(Debug, Clone, Copy, PartialEq, Default, Serialize, Deserialize)]
pub struct WindowRecord {
    /// Windows that started.
    pub count: u64,
    /// Seconds of simulated time inside them.
    pub seconds: f64,
}

/// Everything the faults did in one run (the realised rates).
#[derive(Debug, Clone, PartialEq, Default, Serialize, Deserialize)]
pub struct FaultRecord {
    /// Simulated seconds the wrapper ran.
    pub seconds: f64,
    /// Captures asked for.
    pub captures: u64,
    /// Of those, dropped.
    pub dropped_frames: u64,
    /// Of those, over-exposed by a spike.
    pub overexposed_frames: u64,
    /// Of those, the last image again.
    pub frozen_frames: u64,
    /// Exposure-spike windows.
    pub exposure_spikes: WindowRecord,
    /// Frozen-camera windows.
    pub camera_freezes: WindowRecord,
    /// Encoder readings asked for.
    pub encoder_reads: u64,
    /// Of those, in a noise burst.
    pub noisy_reads: u64,
    /// Of those, frozen.
    pub frozen_reads: u64,
    /// Encoder noise-burst windows.
    pub encoder_bursts: WindowRecord,
    /// Frozen-encoder windows.
    pub encoder_freezes: WindowRecord,
    /// The run's encoder biases, radians (empty without encoder faults).
    pub encoder_bias_rad: Vec<f64>,
    /// Servo-lag windows.
    pub servo_lags: WindowRecord,
    /// Servo-stall windows.
    pub servo_stalls: WindowRecord,
    /// The weak motor's duty factor, if the gripper is weak this run.
    pub gripper_weak_factor: Option<f64>,
    /// The target's drift velocity (x, y in the world), m/s, if it drifts this run.
    pub drift_m_s: Option<[f64; 2]>,
    /// When the target was nudged, seconds, if it was.
    pub nudged_at_s: Option<f64>,
    /// How far it was moved, metres, and turned, radians.
    pub nudge: Option<[f64; 2]>,
    /// Turbidity-spike windows.
    pub turbidity_spikes: WindowRecord,
    /// In totals over runs: how many runs drew each per-run fault.
    #[serde(default)]
    pub runs_with: RunsWith,
}

impl WindowRecord {
    fn add(&mut self, o: &WindowRecord) {
        self.count += o.count;
        self.seconds += o.seconds;
    }
}

impl FaultRecord {
    /// Adds another run's counts and seconds (for totals over trials). Per-run draws are
    /// summarised: the biases are kept only if this record has none, the weak gripper, drift
    /// and nudge become counts in [`FaultRecord::runs_with`].
    pub fn add(&mut self, o: &FaultRecord) {
        self.seconds += o.seconds;
        self.captures += o.captures;
        self.dropped_frames += o.dropped_frames;
        self.overexposed_frames += o.overexposed_frames;
        self.frozen_frames += o.frozen_frames;
        self.exposure_spikes.add(&o.exposure_spikes);
        self.camera_freezes.add(&o.camera_freezes);
        self.encoder_reads += o.encoder_reads;
        self.noisy_reads += o.noisy_reads;
        self.frozen_reads += o.frozen_reads;
        self.encoder_bursts.add(&o.encoder_bursts);
        self.encoder_freezes.add(&o.encoder_freezes);
        self.servo_lags.add(&o.servo_lags);
        self.servo_stalls.add(&o.servo_stalls);
        self.turbidity_spikes.add(&o.turbidity_spikes);
        let r = &mut self.runs_with;
        r.weak_gripper += o.runs_with.weak_gripper + u64::from(o.gripper_weak_factor.is_some());
        r.drift += o.runs_with.drift + u64::from(o.drift_m_s.is_some());
        r.nudge += o.runs_with.nudge + u64::from(o.nudged_at_s.is_some());
        r.encoder_bias += o.runs_with.encoder_bias + u64::from(!o.encoder_bias_rad.is_empty());
    }
}

/// How many runs drew each per-run fault (in totals from [`FaultRecord::add`]).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default, Serialize, Deserialize)]
pub struct RunsWith {
    /// Runs with a weak gripper.
    pub weak_gripper: u64,
    /// Runs whose target drifted.
    pub drift: u64,
    /// Runs whose target was nudged.
    pub nudge: u64,
    /// Runs with encoder biases.
    pub encoder_bias: u64,
}

/// The state of one kind of window.
#[derive(Debug, Clone)]
struct WindowState {
    spec: Windows,
    next_start_s: f64,
    end_s: f64,
    /// A per-window draw (a gain, a joint index, an added turbidity).
    value: f64,
    joint: usize,
    record: WindowRecord,
}

impl WindowState {
    fn new(spec: Windows, rng: &mut ChaCha8Rng) -> Self {
        let mut s = Self {
            spec,
            next_start_s: f64::INFINITY,
            end_s: f64::NEG_INFINITY,
            value: 0.0,
            joint: 0,
            record: WindowRecord::default(),
        };
        s.next_start_s = s.wait(0.0, rng);
        s
    }

    fn wait(&self, from_s: f64, rng: &mut ChaCha8Rng) -> f64 {
        match Exp::new(self.spec.rate_hz) {
            Ok(e) if self.spec.rate_hz > 0.0 => from_s + e.sample(rng),
            _ => f64::INFINITY,
        }
    }

    /// Moves to time `now_s`; returns true when a window starts (the caller draws its values).
    fn advance(&mut self, now_s: f64, dt_s: f64, rng: &mut ChaCha8Rng) -> bool {
        if self.active(now_s) {
            self.record.seconds += dt_s.min(self.end_s - now_s).max(0.0);
        }
        if now_s >= self.next_start_s {
            let d = uniform(rng, self.spec.duration_s);
            self.end_s = self.next_start_s + d;
            self.next_start_s = self.wait(self.end_s, rng);
            self.record.count += 1;
            return true;
        }
        false
    }

    fn active(&self, now_s: f64) -> bool {
        now_s < self.end_s
    }
}

fn uniform(rng: &mut ChaCha8Rng, [lo, hi]: [f64; 2]) -> f64 {
    if hi > lo {
        rng.random_range(lo..hi)
    } else {
        lo
    }
}

/// Per-category random streams and states.
#[derive(Debug, Clone)]
struct Streams {
    camera: ChaCha8Rng,
    encoders: ChaCha8Rng,
    servos: ChaCha8Rng,
    world: ChaCha8Rng,
}

/// A [`SimWorld`] with hardware and world faults, behind the HAL traits (module docs).
#[derive(Debug)]
pub struct FaultySim<'a> {
    world: &'a mut SimWorld,
    faults: HardwareFaults,
    rng: Streams,
    record: FaultRecord,
    // Camera.
    spike: Option<WindowState>,
    cam_freeze: Option<WindowState>,
    last_image: Option<image::RgbImage>,
    // Encoders.
    burst: Option<WindowState>,
    enc_freeze: Option<WindowState>,
    last_reading: Option<Vec<f64>>,
    // Servos.
    lag: Option<WindowState>,
    stall: Option<WindowState>,
    command: Vec<f64>,
    lagged: Vec<f64>,
    stalled_at: Option<(usize, f64)>,
    // Gripper.
    weak: f64,
    // World.
    drift: Option<[f64; 2]>,
    nudge: Option<(f64, f64, f64, f64)>,
    turbidity: Option<WindowState>,
    clear_water: crate::WaterOptics,
}

impl<'a> FaultySim<'a> {
    /// Wraps `world`; every fault is drawn from `seed`.
    ///
    /// # Errors
    /// [`SimError::InvalidParameter`] from [`HardwareFaults::validate`].
    pub fn new(
        world: &'a mut SimWorld,
        faults: HardwareFaults,
        seed: u64,
    ) -> Result<Self, SimError> {
        faults.validate()?;
        let stream =
            |k: u64| ChaCha8Rng::seed_from_u64(seed ^ k.wrapping_mul(0x9E37_79B9_7F4A_7C15));
        let mut rng = Streams {
            camera: stream(1),
            encoders: stream(2),
            servos: stream(3),
            world: stream(4),
        };
        let mut gripper_rng = stream(5);
        let dof = world.model().dof();
        let mut record = FaultRecord::default();
        let (spike, cam_freeze) = match &faults.camera {
            Some(c) => (
                Some(WindowState::new(c.exposure_spike, &mut rng.camera)),
                Some(WindowState::new(c.freeze, &mut rng.camera)),
            ),
            None => (None, None),
        };
        let (burst, enc_freeze) = match &faults.encoders {
            Some(e) => {
                record.encoder_bias_rad = (0..dof)
                    .map(|_| uniform(&mut rng.encoders, [-e.bias_rad, e.bias_rad]))
                    .collect();
                (
                    Some(WindowState::new(e.burst, &mut rng.encoders)),
                    Some(WindowState::new(e.freeze, &mut rng.encoders)),
                )
            }
            None => (None, None),
        };
        let (lag, stall) = match &faults.servos {
            Some(s) => (
                Some(WindowState::new(s.lag, &mut rng.servos)),
                Some(WindowState::new(s.stall, &mut rng.servos)),
            ),
            None => (None, None),
        };
        let weak = match &faults.gripper {
            Some(g) if gripper_rng.random::<f64>() < g.weak_probability => {
                let k = uniform(&mut gripper_rng, g.weak_factor);
                record.gripper_weak_factor = Some(k);
                k
            }
            _ => 1.0,
        };
        let (mut drift, mut nudge, mut turbidity) = (None, None, None);
        if let Some(w) = &faults.world {
            let r = &mut rng.world;
            // Always draw, so the stream does not depend on the outcomes.
            let (p_drift, speed, dir) = (
                r.random::<f64>(),
                uniform(r, w.drift_speed_m_s),
                r.random_range(0.0..std::f64::consts::TAU),
            );
            let (p_nudge, t, dist, ndir, yaw, sign) = (
                r.random::<f64>(),
                uniform(r, w.nudge_time_s),
                uniform(r, w.nudge_distance_m),
                r.random_range(0.0..std::f64::consts::TAU),
                uniform(r, w.nudge_yaw_rad),
                if r.random::<bool>() { 1.0 } else { -1.0 },
            );
            if p_drift < w.drift_probability {
                let v = [speed * dir.cos(), speed * dir.sin()];
                drift = Some(v);
                record.drift_m_s = Some(v);
            }
            if p_nudge < w.nudge_probability {
                nudge = Some((t, dist * ndir.cos(), dist * ndir.sin(), sign * yaw));
            }
            turbidity = Some(WindowState::new(w.turbidity_spike, r));
        }
        let clear_water = world.scene().water;
        Ok(Self {
            world,
            faults,
            rng,
            record,
            spike,
            cam_freeze,
            last_image: None,
            burst,
            enc_freeze,
            last_reading: None,
            lag,
            stall,
            command: vec![0.0; dof],
            lagged: vec![0.0; dof],
            stalled_at: None,
            weak,
            drift,
            nudge,
            turbidity,
            clear_water,
        })
    }

    /// What the faults have done so far.
    pub fn record(&self) -> &FaultRecord {
        &self.record
    }

    /// The wrapped world.
    pub fn world(&self) -> &SimWorld {
        self.world
    }

    /// The wrapped world, mutable.
    pub fn world_mut(&mut self) -> &mut SimWorld {
        self.world
    }

    /// The faults in force.
    pub fn faults(&self) -> &HardwareFaults {
        &self.faults
    }

    /// Moves every window and world fault on to the world's time, over a step of `dt_s`.
    fn advance(&mut self, dt_s: f64) {
        let now = self.world.now_s();
        let dof = self.command.len().max(1);
        for w in [&mut self.spike, &mut self.cam_freeze]
            .into_iter()
            .flatten()
        {
            if w.advance(now, dt_s, &mut self.rng.camera) {
                w.value = self
                    .faults
                    .camera
                    .map_or(1.0, |c| uniform(&mut self.rng.camera, c.exposure_gain));
            }
        }
        for w in [&mut self.burst, &mut self.enc_freeze]
            .into_iter()
            .flatten()
        {
            w.advance(now, dt_s, &mut self.rng.encoders);
        }
        for w in [&mut self.lag, &mut self.stall].into_iter().flatten() {
            if w.advance(now, dt_s, &mut self.rng.servos) {
                w.joint = self.rng.servos.random_range(0..dof);
            }
        }
        if let Some(w) = &mut self.turbidity {
            let was = w.active(now);
            if w.advance(now, dt_s, &mut self.rng.world) {
                w.value = self
                    .faults
                    .world
                    .map_or(0.0, |c| uniform(&mut self.rng.world, c.turbidity_added));
            }
            let is = w.active(now);
            if is != was || is {
                let add = if is { w.value } else { 0.0 };
                self.world.scene_mut().water = self.clear_water.with_added_turbidity(add);
            }
        }
        if let Some((t, dx, dy, yaw)) = self.nudge {
            if now >= t {
                self.nudge = None;
                self.record.nudged_at_s = Some(now);
                self.record.nudge = Some([dx.hypot(dy), yaw]);
                self.move_target(dx, dy, yaw);
            }
        }
        if let Some([vx, vy]) = self.drift {
            self.move_target(vx * dt_s, vy * dt_s, 0.0);
        }
        self.record.seconds = now;
    }

    /// Moves the scene's first object (unless the gripper holds it) by `(dx, dy)` and turns it
    /// by `yaw` about its own vertical axis.
    fn move_target(&mut self, dx: f64, dy: f64, yaw: f64) {
        if self.world.held_object() == Some(0) {
            return;
        }
        if let Some(o) = self.world.scene_mut().objects.first_mut() {
            let turn = nalgebra::UnitQuaternion::from_axis_angle(&nalgebra::Vector3::z_axis(), yaw);
            o.pose.translation.vector += nalgebra::Vector3::new(dx, dy, 0.0);
            o.pose.rotation = turn * o.pose.rotation;
        }
    }

    /// The command the servos carry out: lagged on a lagging joint, zero on a stalled one.
    fn servo_command(&mut self, dt_s: f64) -> Vec<f64> {
        let now = self.world.now_s();
        let mut out = self.command.clone();
        if let (Some(w), Some(s)) = (&self.lag, &self.faults.servos) {
            let alpha = 1.0 - (-dt_s / s.lag_time_constant_s).exp();
            for (i, l) in self.lagged.iter_mut().enumerate() {
                *l += alpha * (self.command[i] - *l);
            }
            if w.active(now) {
                if let Some(c) = out.get_mut(w.joint) {
                    *c = self.lagged[w.joint];
                }
            }
        }
        if let Some(w) = &self.stall {
            if w.active(now) {
                if let Some(c) = out.get_mut(w.joint) {
                    *c = 0.0;
                }
            }
        }
        out
    }
}

impl Clock for FaultySim<'_> {
    fn now_s(&self) -> f64 {
        self.world.now_s()
    }

    /// Advances the world in steps of at most 2 ms, applying the servo and world faults at each.
    fn sleep(&mut self, dt_s: f64) -> Result<(), HalError> {
        seagrasp_hal::check_duration(dt_s)?;
        let steps = (dt_s / 0.002).ceil().max(1.0) as usize;
        let h = dt_s / steps as f64;
        for _ in 0..steps {
            self.advance(h);
            let cmd = self.servo_command(h);
            if self.stall.is_some() || self.lag.is_some() {
                self.world.command_velocities(&cmd)?;
            }
            // A stalled joint holds where it stalled: the servo's brake, not the lag's coast.
            self.world.sleep(h)?;
            if let Some(w) = &self.stall {
                let now = self.world.now_s();
                match (w.active(now), self.stalled_at) {
                    (true, None) => {
                        let q = self.world.arm().true_positions();
                        self.stalled_at = q.get(w.joint).map(|q| (w.joint, *q));
                    }
                    (false, Some(_)) => self.stalled_at = None,
                    _ => {}
                }
                if let Some((j, q)) = self.stalled_at {
                    self.world.hold_joint(j, q);
                }
            }
        }
        Ok(())
    }
}

impl ArmDriver for FaultySim<'_> {
    fn dof(&self) -> usize {
        self.world.dof()
    }

    fn read_joints(&mut self) -> Result<JointState, HalError> {
        let mut js = self.world.read_joints()?;
        let Some(e) = self.faults.encoders else {
            return Ok(js);
        };
        self.record.encoder_reads += 1;
        let now = self.world.now_s();
        for (q, b) in js
            .position_rad
            .iter_mut()
            .zip(&self.record.encoder_bias_rad)
        {
            *q += b;
        }
        if self.burst.as_ref().is_some_and(|w| w.active(now)) {
            self.record.noisy_reads += 1;
            if let Ok(n) = Normal::new(0.0, e.burst_noise_rad) {
                for q in &mut js.position_rad {
                    *q += n.sample(&mut self.rng.encoders);
                }
            }
        }
        if self.enc_freeze.as_ref().is_some_and(|w| w.active(now)) {
            if let Some(last) = &self.last_reading {
                self.record.frozen_reads += 1;
                js.position_rad = last.clone();
                return Ok(js);
            }
        }
        self.last_reading = Some(js.position_rad.clone());
        Ok(js)
    }

    fn command_velocities(&mut self, qdot_rad_s: &[f64]) -> Result<(), HalError> {
        seagrasp_hal::check_command("joint velocity", qdot_rad_s, self.world.dof())?;
        self.command = qdot_rad_s.to_vec();
        let cmd = self.servo_command(0.0);
        self.world.command_velocities(&cmd)
    }
}

impl GripperDriver for FaultySim<'_> {
    fn set_pwm(&mut self, duty: f64) -> Result<(), HalError> {
        seagrasp_hal::check_duty("gripper PWM duty", duty)?;
        self.world.set_pwm(duty * self.weak)
    }

    fn read_gripper(&mut self) -> Result<GripperState, HalError> {
        let mut g = self.world.read_gripper()?;
        if self.weak != 1.0 {
            // The driver reports the duty it was told, not what the tired motor makes of it.
            g.pwm_duty /= self.weak.max(1e-12);
        }
        Ok(g)
    }
}

impl CameraSource for FaultySim<'_> {
    fn camera_model(&self) -> &CameraModel {
        self.world.camera_model()
    }

    fn mount(&self) -> Pose {
        CameraSource::mount(self.world)
    }

    fn capture(&mut self) -> Result<Frame, HalError> {
        let Some(c) = self.faults.camera else {
            return self.world.capture();
        };
        self.record.captures += 1;
        let now = self.world.now_s();
        let mut frame = self.world.capture()?;
        if self.rng.camera.random::<f64>() < c.drop_probability {
            self.record.dropped_frames += 1;
            return Err(HalError::NoFrame {
                reason: format!("frame {} dropped", frame.sequence),
            });
        }
        if self.cam_freeze.as_ref().is_some_and(|w| w.active(now)) {
            if let Some(last) = &self.last_image {
                self.record.frozen_frames += 1;
                frame.image = last.clone();
                return Ok(frame);
            }
        }
        if let Some(w) = self.spike.as_ref().filter(|w| w.active(now)) {
            self.record.overexposed_frames += 1;
            let gain = w.value;
            for p in frame.image.pixels_mut() {
                for ch in &mut p.0 {
                    *ch = (f64::from(*ch) * gain).round().min(255.0) as u8;
                }
            }
        }
        self.last_image = Some(frame.image.clone());
        Ok(frame)
    }
}

impl FaultySim<'_> {
    /// Copies the window records into [`FaultRecord`] (call before reading it at the end).
    pub fn finish(&mut self) -> FaultRecord {
        let rec = |w: &Option<WindowState>| w.as_ref().map(|w| w.record).unwrap_or_default();
        self.record.exposure_spikes = rec(&self.spike);
        self.record.camera_freezes = rec(&self.cam_freeze);
        self.record.encoder_bursts = rec(&self.burst);
        self.record.encoder_freezes = rec(&self.enc_freeze);
        self.record.servo_lags = rec(&self.lag);
        self.record.servo_stalls = rec(&self.stall);
        self.record.turbidity_spikes = rec(&self.turbidity);
        // Leave the water as it was.
        self.world.scene_mut().water = self.clear_water;
        self.record.clone()
    }
}
