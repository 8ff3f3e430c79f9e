//! Small safety pieces of a connection: the message-rate limiter, the token, and its
//! comparison.

use std::time::Instant;

/// A token bucket: `rate` messages per second sustained, bursts up to `2 * rate`.
#[derive(Debug)]
pub struct RateLimiter {
    rate: f64,
    capacity: f64,
    tokens: f64,
    last: Instant,
}

impl RateLimiter {
    pub fn new(rate: f64) -> Self {
        let rate = if rate.is_finite() && rate > 0.0 {
            rate
        } else {
            1.0
        };
        RateLimiter {
            rate,
            capacity: 2.0 * rate,
            tokens: 2.0 * rate,
            last: Instant::now(),
        }
    }

    /// Whether one more message is allowed now.
    pub fn allow(&mut self, now: Instant) -> bool {
        let dt = now.saturating_duration_since(self.last).as_secs_f64();
        self.last = now;
        self.tokens = (self.tokens + dt * self.rate).min(self.capacity);
        if self.tokens >= 1.0 {
            self.tokens -= 1.0;
            true
        } else {
            false
        }
    }
}

/// Compares a presented token with the real one (the hub's comparison).
pub use headcal_hub::token_matches;

/// A fresh 128-bit control token in hex, from the OS's random source. Falls back to the
/// std hasher's per-process random keys mixed with the clock where `/dev/urandom` is
/// missing (the token guards a loopback port, not a bank).
pub fn new_token() -> String {
    use std::io::Read;
    let mut bytes = [0u8; 16];
    let from_os = std::fs::File::open("/dev/urandom")
        .and_then(|mut f| f.read_exact(&mut bytes))
        .is_ok();
    if !from_os {
        use std::hash::{BuildHasher, Hasher};
        for (i, chunk) in bytes.chunks_mut(8).enumerate() {
            let mut h = std::collections::hash_map::RandomState::new().build_hasher();
            h.write_usize(i);
            h.write_u128(
                std::time::SystemTime::now()
                    .duration_since(std::time::UNIX_EPOCH)
                    .map_or(0, |d| d.as_nanos()),
            );
            chunk.copy_from_slice(&h.finish().to_le_bytes());
        }
    }
    bytes.iter().map(|b| format!("{b:02x}")).collect()
}

#[cfg(test)]
mod tests {
    use super::*;
    use std::time::Duration;

    #[test]
    fn bucket_allows_bursts_then_the_rate() {
        let t0 = Instant::now();
        let mut r = RateLimiter::new(10.0);
        let burst = (0..100).filter(|_| r.allow(t0)).count();
        assert_eq!(burst, 20);
        assert!(r.allow(t0 + Duration::from_millis(150)));
    }

    #[test]
    fn tokens_compare_exactly() {
        let t = new_token();
        assert_eq!(t.len(), 32);
        assert!(token_matches(Some(&t), &t));
        assert!(!token_matches(Some("x"), &t));
        assert!(!token_matches(None, &t));
        assert_ne!(new_token(), t);
    }
}
