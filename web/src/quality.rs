//! Dynamic resolution for the 3D view: where rasterising the canvas is what costs frames (a
//! software renderer, a weak GPU), draw fewer pixels and let the browser scale them up, so
//! the head still moves smoothly. Plain Rust, tested natively.
//!
//! The rule is deliberately simple: over windows of [`WINDOW`] frames, when the mean interval
//! misses 50 fps twice in a row *and* the page's own work is a small part of it (so pixels,
//! not the page, may be the cost), shrink the scale by about what the interval says (raster
//! time goes with pixels, scale squared), never below [`MIN_SCALE`]. A step that did not
//! make frames at least 10% faster is taken back and adapting stops: the cost was not the
//! pixels. It never grows back by itself (a reload starts again at 1); `?scale=` pins it.

/// Frames per decision window.
pub const WINDOW: usize = 45;
/// The smallest scale (a quarter of the pixels).
pub const MIN_SCALE: f64 = 0.5;
/// The frame interval aimed at (ms).
const TARGET_MS: f64 = 1000.0 / 60.0;
/// A window slower than this on average counts as slow (50 fps).
const SLOW_MS: f64 = 20.0;
/// Intervals longer than this are a hidden or throttled tab, not a frame rate.
const IGNORE_OVER_MS: f64 = 250.0;

/// What a frame changed.
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum ScaleChange {
    None,
    /// Drawn at fewer pixels from now on.
    Shrunk,
    /// The last step did not make frames faster: back to the scale before it, for good.
    Restored,
}

#[derive(Clone, Debug, PartialEq)]
pub struct RenderScale {
    scale: f64,
    pinned: bool,
    sum_interval: f64,
    sum_work: f64,
    frames: usize,
    slow_windows: u32,
    /// The scale and mean interval before the last step, until the next window judges it.
    last_step: Option<(f64, f64)>,
    /// Stopped adapting: a step did not help.
    settled: bool,
}

impl RenderScale {
    /// Adaptive from 1, or fixed at `pinned` (clamped to [MIN_SCALE, 1]).
    pub fn new(pinned: Option<f64>) -> Self {
        RenderScale {
            scale: pinned.map_or(1.0, |s| s.clamp(MIN_SCALE, 1.0)),
            pinned: pinned.is_some(),
            sum_interval: 0.0,
            sum_work: 0.0,
            frames: 0,
            slow_windows: 0,
            last_step: None,
            settled: false,
        }
    }

    pub fn scale(&self) -> f64 {
        self.scale
    }

    pub fn is_pinned(&self) -> bool {
        self.pinned
    }

    /// A frame came `interval_ms` after the previous one, and the page worked `work_ms` in
    /// it. Says whether, and how, the scale changed.
    pub fn frame(&mut self, interval_ms: f64, work_ms: f64) -> ScaleChange {
        if self.pinned
            || self.settled
            || self.scale <= MIN_SCALE
            || !(0.0..=IGNORE_OVER_MS).contains(&interval_ms)
        {
            return ScaleChange::None;
        }
        self.sum_interval += interval_ms;
        self.sum_work += work_ms.max(0.0);
        self.frames += 1;
        if self.frames < WINDOW {
            return ScaleChange::None;
        }
        let mean = self.sum_interval / self.frames as f64;
        let work = self.sum_work / self.frames as f64;
        (self.sum_interval, self.sum_work, self.frames) = (0.0, 0.0, 0);
        if let Some((before_scale, before_mean)) = self.last_step.take() {
            if mean > 0.9 * before_mean {
                self.scale = before_scale;
                self.settled = true;
                return ScaleChange::Restored;
            }
        }
        // Slow, and not because of the page's own work.
        if mean <= SLOW_MS || work > 0.5 * mean {
            self.slow_windows = 0;
            return ScaleChange::None;
        }
        self.slow_windows += 1;
        if self.slow_windows < 2 {
            return ScaleChange::None;
        }
        self.slow_windows = 0;
        let step = (TARGET_MS / mean).sqrt().clamp(0.7, 0.95);
        self.last_step = Some((self.scale, mean));
        self.scale = (self.scale * step).max(MIN_SCALE);
        ScaleChange::Shrunk
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// A canvas whose frame time is raster-bound: `full_ms` at scale 1, going with pixels,
    /// never faster than the display's 60 Hz.
    fn raster_bound(full_ms: f64, scale: f64) -> f64 {
        (full_ms * scale * scale).max(TARGET_MS)
    }

    #[test]
    fn a_raster_bound_view_shrinks_until_it_keeps_60_fps() {
        let mut q = RenderScale::new(None);
        for _ in 0..40 * WINDOW {
            let s = q.scale();
            q.frame(raster_bound(30.0, s), 3.0);
        }
        let s = q.scale();
        assert!(raster_bound(30.0, s) <= SLOW_MS, "scale {s}");
        assert!(s > 0.6 && s < 0.95, "no further than needed: {s}");
    }

    #[test]
    fn a_fast_view_stays_at_full_resolution() {
        let mut q = RenderScale::new(None);
        for _ in 0..20 * WINDOW {
            assert_eq!(q.frame(16.7, 3.0), ScaleChange::None);
        }
        assert_eq!(q.scale(), 1.0);
    }

    #[test]
    fn slow_frames_from_the_page_itself_do_not_shrink_the_view() {
        // The basin explorer or a busy core: the work is most of the interval.
        let mut q = RenderScale::new(None);
        for _ in 0..20 * WINDOW {
            q.frame(40.0, 30.0);
        }
        assert_eq!(q.scale(), 1.0);
    }

    #[test]
    fn one_slow_window_or_a_hidden_tab_does_not_shrink_it() {
        let mut q = RenderScale::new(None);
        for _ in 0..WINDOW {
            q.frame(40.0, 3.0);
        }
        for _ in 0..WINDOW {
            q.frame(16.7, 3.0);
        }
        for _ in 0..10 * WINDOW {
            q.frame(1000.0, 0.1);
        }
        assert_eq!(q.scale(), 1.0);
    }

    #[test]
    fn pinned_scales_never_move_and_stay_in_range() {
        let mut q = RenderScale::new(Some(1.0));
        for _ in 0..20 * WINDOW {
            q.frame(60.0, 1.0);
        }
        assert_eq!(q.scale(), 1.0);
        assert_eq!(RenderScale::new(Some(0.1)).scale(), MIN_SCALE);
        assert_eq!(RenderScale::new(Some(3.0)).scale(), 1.0);
    }

    #[test]
    fn never_below_the_minimum() {
        let mut q = RenderScale::new(None);
        for _ in 0..100 * WINDOW {
            let s = q.scale();
            q.frame(raster_bound(200.0, s), 1.0);
        }
        assert_eq!(q.scale(), MIN_SCALE);
    }

    #[test]
    fn a_step_that_does_not_help_is_taken_back() {
        // Slow for a reason other than pixels (compositing the page, say): 30 ms at any scale.
        let mut q = RenderScale::new(None);
        let mut changes = Vec::new();
        for _ in 0..40 * WINDOW {
            let c = q.frame(30.0, 3.0);
            if c != ScaleChange::None {
                changes.push(c);
            }
        }
        assert_eq!(q.scale(), 1.0);
        assert_eq!(
            changes,
            [ScaleChange::Shrunk, ScaleChange::Restored],
            "one step down, one back, then no more"
        );
    }

    #[test]
    fn partly_raster_bound_stops_where_steps_stop_paying() {
        // 12 ms that pixels cannot remove plus 20 ms of raster at full size.
        let mut q = RenderScale::new(None);
        for _ in 0..60 * WINDOW {
            let s = q.scale();
            q.frame((12.0 + 20.0 * s * s).max(TARGET_MS), 3.0);
        }
        assert!(q.scale() > MIN_SCALE && q.scale() < 0.9, "{}", q.scale());
    }
}
