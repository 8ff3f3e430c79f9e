//! The IMU stream check before anything moves: is the stream live, and is the head still?
//!
//! "Still" compares the spread of the up direction over the last second with what the noise
//! model predicts for a head at rest: a moving or vibrating head spreads wider than noise.

use headcal_core::{Joints, NoiseModel, Observation};
use std::collections::VecDeque;

/// Samples kept: about a second of a 20 Hz stream.
const WINDOW: usize = 20;
/// A stream is live when its last sample is at most this old (seconds).
const STALE_AFTER: f64 = 1.0;
/// Spread allowed, in multiples of the noise's standard deviation.
const STILL_FACTOR: f64 = 2.0;

#[derive(Clone, Debug, Default)]
pub struct ImuMonitor {
    window: VecDeque<(f64, [f64; 3], Joints)>,
    pub last: Option<Observation>,
}

/// What the check says now.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct ImuStatus {
    pub live: bool,
    pub samples: usize,
    /// RMS standard deviation of the up components over the window.
    pub spread: f64,
    /// The spread the noise model predicts for a still head.
    pub expected: f64,
    /// Largest encoder change over the window (radians).
    pub encoder_motion: f64,
    pub still: bool,
}

/// Largest encoder change over the window for a head to count as resting (radians).
const RESTING_ENCODERS: f64 = 1e-3;

impl ImuStatus {
    /// Why the head does not count as still, in words, when it does not.
    pub fn why_not_still(&self) -> Option<String> {
        if self.still {
            None
        } else if !self.live {
            Some("the IMU stream is not live".into())
        } else if self.samples < WINDOW / 2 {
            Some(format!(
                "waiting for the IMU stream ({} of {} samples)",
                self.samples,
                WINDOW / 2
            ))
        } else if self.encoder_motion >= RESTING_ENCODERS {
            Some(format!(
                "the head is moving (encoders changed by {:.2}° in the last second)",
                self.encoder_motion.to_degrees()
            ))
        } else {
            Some(format!(
                "the head is not still (spread {:.3}, noise {:.3})",
                self.spread, self.expected
            ))
        }
    }
}

impl ImuMonitor {
    pub fn push(&mut self, time: f64, obs: Observation) {
        let up = obs.imu.up();
        self.window
            .push_back((time, [up.x, up.y, up.z], obs.encoders));
        while self.window.len() > WINDOW {
            self.window.pop_front();
        }
        self.last = Some(obs);
    }

    pub fn len(&self) -> usize {
        self.window.len()
    }

    pub fn is_empty(&self) -> bool {
        self.window.is_empty()
    }

    pub fn clear(&mut self) {
        self.window.clear();
        self.last = None;
    }

    pub fn status(&self, now: f64, noise: &NoiseModel, kind: headcal_core::ImuKind) -> ImuStatus {
        let n = self.window.len();
        let live = self
            .window
            .back()
            .is_some_and(|(t, ..)| now - t <= STALE_AFTER);
        let expected = noise.entry_variance(kind).sqrt().max(1e-4);
        let mut spread = 0.0;
        let mut encoder_motion = 0.0;
        if n >= 2 {
            for k in 0..3 {
                let mean = self.window.iter().map(|(_, u, _)| u[k]).sum::<f64>() / n as f64;
                let var = self
                    .window
                    .iter()
                    .map(|(_, u, _)| (u[k] - mean).powi(2))
                    .sum::<f64>()
                    / (n - 1) as f64;
                spread += var;
            }
            spread = (spread / 3.0).sqrt();
            let first = self.window.front().map(|w| w.2).unwrap_or(Joints::ZERO);
            encoder_motion = self
                .window
                .iter()
                .map(|w| (w.2 - first).max_abs())
                .fold(0.0, f64::max);
        }
        let still = live
            && n >= WINDOW / 2
            && spread <= STILL_FACTOR * expected
            && encoder_motion < RESTING_ENCODERS;
        ImuStatus {
            live,
            samples: n,
            spread,
            expected,
            encoder_motion,
            still,
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use headcal_core::ImuKind;
    use headcal_core::sim::{SimConfig, SimulatedHead};

    #[test]
    fn a_resting_simulated_head_is_still_and_a_moving_one_is_not() {
        let mut head = SimulatedHead::new(SimConfig::default());
        let mut m = ImuMonitor::default();
        for i in 0..20 {
            m.push(i as f64 * 0.05, head.sample());
        }
        let s = m.status(1.0, &NoiseModel::paper(), ImuKind::Orientation);
        assert!(s.live && s.still, "{s:?}");
        assert!(
            !m.status(5.0, &NoiseModel::paper(), ImuKind::Orientation)
                .live
        );
        for i in 0..20 {
            head.set_encoders(Joints::new(0.05 * i as f64, 0.0, 0.0));
            m.push(1.0 + i as f64 * 0.05, head.sample());
        }
        assert!(
            !m.status(2.0, &NoiseModel::paper(), ImuKind::Orientation)
                .still
        );
    }
}
