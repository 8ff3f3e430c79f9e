//! Stream subscriptions of one client: which streams, at what rate, and when each is due.

use headcal_core::protocol::{StreamKind, Subscription};

/// Fastest rate of the `encoders` and `motion` streams (Hz of robot time).
pub const STATE_STREAM_MAX_HZ: f64 = 100.0;

/// One stream's decimation: send when the source's time reaches `next`.
#[derive(Clone, Copy, Debug)]
struct Due {
    interval: f64,
    next: f64,
}

impl Due {
    /// Whether a message of time `t` is due; advances when it is.
    fn take(&mut self, t: f64) -> bool {
        // A hundredth of an interval of slack so that a 100 Hz source at 100 Hz sends every
        // sample despite rounding in the sample times.
        if t + 0.01 * self.interval < self.next {
            return false;
        }
        self.next += self.interval;
        if self.next < t {
            self.next = t + self.interval;
        }
        true
    }
}

/// A client's subscriptions.
#[derive(Clone, Debug, Default)]
pub struct Subscriptions {
    imu: Option<Due>,
    encoders: Option<Due>,
    motion: Option<Due>,
}

/// A subscription whose rate is not a positive number.
#[derive(Debug, thiserror::Error)]
#[error("{0:?}: rate_hz must be a positive number")]
pub struct BadRate(pub StreamKind);

impl Subscriptions {
    /// Adds or replaces subscriptions, each capped at its source's rate. All or nothing.
    pub fn subscribe(
        &mut self,
        subs: &[Subscription],
        imu_rate: f64,
        now: f64,
    ) -> Result<(), BadRate> {
        if let Some(bad) = subs
            .iter()
            .find(|s| !(s.rate_hz.is_finite() && s.rate_hz > 0.0))
        {
            return Err(BadRate(bad.stream));
        }
        for s in subs {
            let cap = match s.stream {
                StreamKind::Imu => imu_rate,
                StreamKind::Encoders | StreamKind::Motion => STATE_STREAM_MAX_HZ,
            };
            let due = Some(Due {
                interval: 1.0 / s.rate_hz.min(cap),
                next: now,
            });
            *self.slot(s.stream) = due;
        }
        Ok(())
    }

    pub fn unsubscribe(&mut self, streams: &[StreamKind]) {
        for s in streams {
            *self.slot(*s) = None;
        }
    }

    fn slot(&mut self, s: StreamKind) -> &mut Option<Due> {
        match s {
            StreamKind::Imu => &mut self.imu,
            StreamKind::Encoders => &mut self.encoders,
            StreamKind::Motion => &mut self.motion,
        }
    }

    /// Whether a message of `stream` at time `t` should go to this client now.
    pub fn due(&mut self, stream: StreamKind, t: f64) -> bool {
        self.slot(stream).as_mut().is_some_and(|d| d.take(t))
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_full_rate_subscription_gets_every_sample_and_half_rate_every_other() {
        let mut full = Subscriptions::default();
        let mut half = Subscriptions::default();
        let sub = |r| {
            [Subscription {
                stream: StreamKind::Imu,
                rate_hz: r,
            }]
        };
        full.subscribe(&sub(500.0), 100.0, 0.0).unwrap();
        half.subscribe(&sub(50.0), 100.0, 0.0).unwrap();
        let (mut a, mut b) = (0, 0);
        for k in 0..1000 {
            let t = k as f64 * 0.01;
            a += full.due(StreamKind::Imu, t) as usize;
            b += half.due(StreamKind::Imu, t) as usize;
        }
        assert_eq!(a, 1000);
        assert_eq!(b, 500);
        assert!(full.subscribe(&sub(f64::NAN), 100.0, 0.0).is_err());
        assert!(!full.due(StreamKind::Motion, 1.0));
    }
}
