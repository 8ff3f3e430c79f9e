//! The robot thread's clock: robot seconds since the bridge started, and back to wall
//! instants, with no horizon (a robot's PC runs for weeks).

use std::time::{Duration, Instant};

/// The bridge clock: robot seconds since start.
#[derive(Clone, Copy)]
pub struct Clock {
    start: Instant,
    scale: f64,
}

impl Clock {
    /// A clock at robot time 0 at `start`, running `scale` robot seconds per wall second.
    pub fn new(start: Instant, scale: f64) -> Self {
        Clock { start, scale }
    }

    /// Robot time now.
    pub fn now(&self) -> f64 {
        self.now_at(Instant::now())
    }

    /// Robot time at the wall instant `wall`.
    pub fn now_at(&self, wall: Instant) -> f64 {
        wall.saturating_duration_since(self.start).as_secs_f64() * self.scale
    }

    /// The wall instant of robot time `t`, however long after the start; `None` when it
    /// lies beyond what an `Instant` can hold (never, in effect). A time before the start
    /// is the start.
    pub fn instant_of(&self, t: f64) -> Option<Instant> {
        let wall = Duration::try_from_secs_f64((t / self.scale).max(0.0)).ok()?;
        self.start.checked_add(wall)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// Robot times no `Instant` can hold are no wake-up (the tick's own then), not a panic.
    #[test]
    fn times_past_any_instant_are_no_wake_up() {
        let clock = Clock::new(Instant::now(), 1.0);
        assert_eq!(clock.instant_of(f64::INFINITY), None);
        assert_eq!(clock.instant_of(f64::MAX), None);
        assert_eq!(clock.instant_of(-5.0), Some(clock.start));
    }

    /// A robot's PC runs for weeks: thirty days after the clock started, a deadline half a
    /// second ahead is half a second ahead (the conversion used to stop at a day after the
    /// start, so every wake-up after 24 h was in the past and the robot thread spun).
    #[test]
    fn a_clock_started_30_days_ago_wakes_at_its_deadlines() {
        for scale in [1.0, 50.0] {
            let start = Instant::now();
            let clock = Clock::new(start, scale);
            let wall = start + Duration::from_secs(30 * 86_400);
            let deadline = clock.now_at(wall) + 0.5 * scale;
            let wake = clock.instant_of(deadline).expect("a wake-up");
            let ahead = wake.saturating_duration_since(wall).as_secs_f64();
            assert!((ahead - 0.5).abs() < 1e-6, "scale {scale}: {ahead} s ahead");
        }
    }
}
