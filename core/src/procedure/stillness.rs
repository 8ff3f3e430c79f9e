//! The stillness gate: a pose is sampled only once the head is still. A real servo says
//! "done" when its reference ends, while the head still sags, rings and creeps; the
//! accelerometer then reads the head's acceleration too, and a pose sampled then is biased.
//!
//! After each move (and at the start) the procedure asks for samples and keeps the last
//! `window_s` of them. The head counts as still when, over that window:
//! - the accelerometer's (or the orientation's) spread on every axis is within what its
//!   noise gives: `σ · (1 + 4.5 / √(2 (N − 1)))`, 4.5 standard deviations of a sample
//!   standard deviation over `N` samples;
//! - the gyroscope's spread on every axis likewise, with `gyro_std`, plus `max_rate`
//!   (where the IMU streams a gyroscope);
//! - every encoder moved by at most `max_rate · window_s` plus one `encoder_tick`.
//!
//! The window's samples then start the pose (they are still). A head that is not still
//! `timeout_s` after the move ends fails the run with what moved, in words.

use crate::{ImuKind, ImuReading, Joints, NoiseModel, Observation};
use serde::{Deserialize, Serialize};
use std::collections::VecDeque;

/// The stillness gate's settings (see the [module docs](self)).
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
#[serde(default)]
pub struct StillnessConfig {
    /// Whether poses wait for the head to be still (off by default: the paper's protocol and
    /// the kinematic simulator; on for a robot).
    pub enabled: bool,
    /// The window the spreads are taken over (s).
    pub window_s: f64,
    /// The gyroscope's noise per sample and axis (rad/s); a BNO055's by default.
    pub gyro_std: f64,
    /// Slow motion accepted as still (rad/s): a servo's creep, which the encoders follow.
    pub max_rate: f64,
    /// The encoders' resolution (rad): the iCub's 12-bit encoders by default.
    pub encoder_tick: f64,
    /// How long after a move's end the head may take to come to rest (s).
    pub timeout_s: f64,
}

impl Default for StillnessConfig {
    fn default() -> Self {
        StillnessConfig {
            enabled: false,
            window_s: 0.2,
            gyro_std: 0.12f64.to_radians(),
            max_rate: 0.2f64.to_radians(),
            encoder_tick: crate::servo::ENCODER_TICK,
            timeout_s: 6.0,
        }
    }
}

impl StillnessConfig {
    /// Enabled, with the defaults.
    pub fn on() -> Self {
        StillnessConfig {
            enabled: true,
            ..StillnessConfig::default()
        }
    }
}

/// The largest sample standard deviation `N` samples of noise `sd` give, at 4.5 sigma.
fn spread_threshold(sd: f64, n: usize) -> f64 {
    sd * (1.0 + 4.5 / (2.0 * (n.max(2) - 1) as f64).sqrt())
}

/// Per-axis sample standard deviations of `values`.
fn spreads<const D: usize>(values: impl Iterator<Item = [f64; D]> + Clone) -> [f64; D] {
    let n = values.clone().count() as f64;
    let mut mean = [0.0; D];
    for v in values.clone() {
        for k in 0..D {
            mean[k] += v[k] / n;
        }
    }
    let mut var = [0.0; D];
    for v in values {
        for k in 0..D {
            var[k] += (v[k] - mean[k]).powi(2) / (n - 1.0).max(1.0);
        }
    }
    var.map(f64::sqrt)
}

/// What the gate found over its window.
#[derive(Clone, Debug, PartialEq)]
pub(crate) struct Findings {
    /// Largest IMU spread (m/s² or per entry) and its threshold.
    pub imu: (f64, f64),
    /// Largest gyroscope spread (rad/s) and its threshold, if it streams.
    pub gyro: Option<(f64, f64)>,
    /// Largest encoder travel (rad) and its threshold.
    pub encoders: (f64, f64),
}

impl Findings {
    pub fn still(&self) -> bool {
        let ok = |(v, t): (f64, f64)| v <= t;
        ok(self.imu) && self.gyro.is_none_or(ok) && ok(self.encoders)
    }

    /// What moved, in words.
    pub fn describe(&self, kind: ImuKind) -> String {
        let mut parts = Vec::new();
        let (v, t) = self.imu;
        let what = match kind {
            ImuKind::Accelerometer => {
                format!("the accelerometer's spread {v:.3} m/s² (threshold {t:.3})")
            }
            ImuKind::Orientation => {
                format!("the orientation's spread {v:.4} per entry (threshold {t:.4})")
            }
        };
        parts.push((v > t, what));
        if let Some((v, t)) = self.gyro {
            parts.push((
                v > t,
                format!(
                    "the gyroscope's spread {:.2}°/s (threshold {:.2}°/s)",
                    v.to_degrees(),
                    t.to_degrees()
                ),
            ));
        }
        let (v, t) = self.encoders;
        parts.push((
            v > t,
            format!(
                "the encoders moved {:.3}° (threshold {:.3}°)",
                v.to_degrees(),
                t.to_degrees()
            ),
        ));
        let moved: Vec<&str> = parts.iter().filter(|p| p.0).map(|p| p.1.as_str()).collect();
        let still: Vec<&str> = parts
            .iter()
            .filter(|p| !p.0)
            .map(|p| p.1.as_str())
            .collect();
        let mut s = format!("moving: {}", moved.join("; "));
        if !still.is_empty() {
            s.push_str(&format!("; still: {}", still.join("; ")));
        }
        s
    }
}

/// The samples since the move ended, while the gate waits.
#[derive(Clone, Debug)]
pub(crate) struct Gate {
    config: StillnessConfig,
    /// The window's length in samples.
    n: usize,
    /// When the wait began (the move's end, or the first sample).
    pub since: Option<f64>,
    samples: VecDeque<(f64, Observation)>,
    gyro: VecDeque<[f64; 3]>,
    /// Samples pushed since the wait began.
    pushed: usize,
}

impl Gate {
    /// A gate for an IMU at `rate_hz`.
    pub fn new(config: StillnessConfig, rate_hz: f64, since: Option<f64>) -> Self {
        let n = ((config.window_s * rate_hz).round() as usize).max(3);
        Gate {
            config,
            n,
            since,
            samples: VecDeque::new(),
            gyro: VecDeque::new(),
            pushed: 0,
        }
    }

    /// Samples pushed since the wait began.
    pub fn pushed(&self) -> usize {
        self.pushed
    }

    /// How many samples to ask for at a time while waiting.
    pub fn chunk(&self) -> usize {
        (self.n / 4).max(1)
    }

    pub fn push(&mut self, now: f64, obs: Observation) {
        self.since.get_or_insert(now);
        self.pushed += 1;
        self.samples.push_back((now, obs));
        while self.samples.len() > self.n {
            self.samples.pop_front();
        }
    }

    pub fn push_gyro(&mut self, rate: [f64; 3]) {
        self.gyro.push_back(rate);
        while self.gyro.len() > self.n {
            self.gyro.pop_front();
        }
    }

    /// The findings over a full window, `None` before it is full.
    pub fn findings(&self, noise: &NoiseModel, kind: ImuKind) -> Option<Findings> {
        if self.samples.len() < self.n {
            return None;
        }
        let n = self.n;
        let values = self.samples.iter().map(|(_, o)| match o.imu {
            ImuReading::SpecificForce { force } => {
                [force[0], force[1], force[2], 0.0, 0.0, 0.0, 0.0, 0.0, 0.0]
            }
            ImuReading::Orientation { matrix } => std::array::from_fn(|i| matrix[i / 3][i % 3]),
        });
        let imu_sd = match kind {
            ImuKind::Accelerometer => noise.accel_std,
            ImuKind::Orientation => noise.orientation_variance.sqrt(),
        };
        let imu = spreads(values).into_iter().fold(0.0, f64::max);
        let gyro = (self.gyro.len() * 2 >= n).then(|| {
            let s = spreads(self.gyro.iter().copied())
                .into_iter()
                .fold(0.0, f64::max);
            let t = spread_threshold(self.config.gyro_std, self.gyro.len()) + self.config.max_rate;
            (s, t)
        });
        let first = self.samples.front().map_or(Joints::ZERO, |s| s.1.encoders);
        let travel = self
            .samples
            .iter()
            .map(|(_, o)| (o.encoders - first).max_abs())
            .fold(0.0, f64::max);
        let span =
            self.samples.back().map_or(0.0, |s| s.0) - self.samples.front().map_or(0.0, |s| s.0);
        Some(Findings {
            imu: (imu, spread_threshold(imu_sd, n)),
            gyro,
            encoders: (
                travel,
                self.config.max_rate * span.max(self.config.window_s)
                    + self.config.encoder_tick * 1.01,
            ),
        })
    }

    /// The window's samples, oldest first (they start the pose once the head is still).
    pub fn drain(&mut self) -> Vec<(f64, Observation)> {
        self.gyro.clear();
        self.samples.drain(..).collect()
    }

    /// Whether the wait has lasted past the timeout at `now`.
    pub fn timed_out(&self, now: f64) -> bool {
        self.since.is_some_and(|s| now - s > self.config.timeout_s)
    }
}

/// Where the stillness gate opened over one pose's samples as the robot sent them (oldest
/// first, at the IMU's rate, no gyroscope): the index of the first sample of the window it
/// found still, the gate run again as the procedure runs it (the same validation, window,
/// chunks and sample times). `None` when it never opened over these samples. A replay uses
/// it to tell the gate's wait from the samples that count as still.
pub fn still_from(config: &crate::MethodConfig, samples: &[Observation]) -> Option<usize> {
    let rate = config.timing.sample_rate_hz.max(1e-9);
    let mut gate = Gate::new(config.stillness, rate, None);
    let mut window: VecDeque<usize> = VecDeque::new();
    let mut got = 0;
    for (k, obs) in samples.iter().enumerate() {
        if config.check_observation(obs).is_err() {
            continue;
        }
        gate.push(k as f64 / rate, *obs);
        window.push_back(k);
        while window.len() > gate.n {
            window.pop_front();
        }
        got += 1;
        if got < gate.chunk() {
            continue;
        }
        got = 0;
        if gate
            .findings(&config.noise, config.imu)
            .is_some_and(|f| f.still())
        {
            return window.front().copied();
        }
    }
    None
}
