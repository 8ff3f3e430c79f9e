//! Frame timing, for `Console::stats()`, the end-to-end test and docs/benchmarks.md.

use std::collections::VecDeque;

/// The last frames' intervals and wasm work (ms), and every frame's while calibrating.
#[derive(Default)]
pub struct Stats {
    pub first_frame_ms: Option<f64>,
    last_frame: Option<f64>,
    intervals: VecDeque<f64>,
    work: VecDeque<f64>,
    calib_intervals: Vec<f64>,
    calib_work: Vec<f64>,
}

/// How many recent frames the rolling figures cover (10 s at 60 fps).
const WINDOW: usize = 600;

impl Stats {
    /// A frame began at `now_ms` and its wasm work took `work_ms`.
    pub fn record(&mut self, now_ms: f64, work_ms: f64, calibrating: bool) {
        if let Some(last) = self.last_frame {
            let dt = now_ms - last;
            self.intervals.push_back(dt);
            self.work.push_back(work_ms);
            while self.intervals.len() > WINDOW {
                self.intervals.pop_front();
                self.work.pop_front();
            }
            if calibrating {
                self.calib_intervals.push(dt);
                self.calib_work.push(work_ms);
            }
        }
        self.last_frame = Some(now_ms);
    }

    /// When the last frame began (page clock, ms).
    pub fn last_frame(&self) -> Option<f64> {
        self.last_frame
    }

    pub fn to_json(&self, backend: &str) -> serde_json::Value {
        let iv: Vec<f64> = self.intervals.iter().copied().collect();
        serde_json::json!({
            "backend": backend,
            "first_frame_ms": self.first_frame_ms,
            "frames": iv.len(),
            "frame_interval_ms_mean": mean(iv.iter().copied()),
            "frame_interval_ms_p95": p95(&iv),
            "frame_work_ms_mean": mean(self.work.iter().copied()),
            "calibration_frames": self.calib_intervals.len(),
            "calibration_frame_interval_ms_mean": mean(self.calib_intervals.iter().copied()),
            "calibration_frame_interval_ms_p95": p95(&self.calib_intervals),
            "calibration_frame_work_ms_mean": mean(self.calib_work.iter().copied()),
            "calibration_frame_work_ms_p95": p95(&self.calib_work),
        })
    }
}

fn mean(v: impl Iterator<Item = f64>) -> Option<f64> {
    let (s, n) = v.fold((0.0, 0usize), |(s, n), x| (s + x, n + 1));
    (n > 0).then(|| s / n as f64)
}

fn p95(v: &[f64]) -> Option<f64> {
    let mut s = v.to_vec();
    s.sort_by(f64::total_cmp);
    s.get(((s.len() as f64 * 0.95) as usize).min(s.len().saturating_sub(1)))
        .copied()
}
