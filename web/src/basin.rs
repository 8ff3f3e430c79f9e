//! The basin explorer: success rate over a grid of start (tilt, swing) offsets, computed a
//! trial at a time so the page can spread it over frames and never freeze.

use headcal_core::Method;
use headcal_core::experiment::{ExperimentConfig, basin_cell, linspace};
use std::fmt::Write;

pub struct BasinJob {
    pub method: Method,
    pub tilts: Vec<f64>,
    pub swings: Vec<f64>,
    pub trials: usize,
    exp: ExperimentConfig,
    /// Successes per cell, row-major (swing rows, tilt columns).
    successes: Vec<usize>,
    /// Trials done so far over the whole grid.
    done: usize,
}

impl BasinJob {
    /// A `n` x `n` grid over ±`half` radians, `trials` per cell.
    pub fn new(method: Method, n: usize, half: f64, trials: usize, seed: u64) -> Self {
        BasinJob {
            method,
            tilts: linspace(-half, half, n),
            swings: linspace(-half, half, n),
            trials: trials.max(1),
            exp: ExperimentConfig {
                trials: 1,
                seed,
                methods: vec![method],
                ..ExperimentConfig::default()
            },
            successes: vec![0; n * n],
            done: 0,
        }
    }

    pub fn total(&self) -> usize {
        self.tilts.len() * self.swings.len() * self.trials
    }

    pub fn is_done(&self) -> bool {
        self.done >= self.total()
    }

    pub fn progress(&self) -> f64 {
        self.done as f64 / self.total().max(1) as f64
    }

    /// Runs one trial; cells fill trial by trial so the map sharpens evenly.
    pub fn step(&mut self) {
        if self.is_done() {
            return;
        }
        let cells = self.successes.len();
        let cell = self.done % cells;
        let trial = self.done / cells;
        let (r, c) = (cell / self.tilts.len(), cell % self.tilts.len());
        let exp = ExperimentConfig {
            seed: self.exp.seed.wrapping_add(trial as u64 * 7919),
            ..self.exp.clone()
        };
        let ok = basin_cell(
            &exp,
            self.method,
            self.tilts[c],
            self.swings[r],
            cell as u64,
        );
        self.successes[cell] += (ok > 0.5) as usize;
        self.done += 1;
    }

    /// Runs trials until `budget` says stop (it is asked before each trial).
    pub fn run_while(&mut self, mut budget: impl FnMut() -> bool) -> usize {
        let mut n = 0;
        while !self.is_done() && budget() {
            self.step();
            n += 1;
        }
        n
    }

    /// The success rate of a cell, from the trials done so far.
    pub fn rate(&self, row: usize, col: usize) -> Option<f64> {
        let cells = self.successes.len();
        let cell = row * self.tilts.len() + col;
        let trials = self.done / cells + usize::from(cell < self.done % cells);
        (trials > 0).then(|| self.successes[cell] as f64 / trials as f64)
    }

    pub fn to_svg(&self) -> String {
        let n = self.tilts.len();
        let (l, t, size) = (46.0, 10.0, 260.0);
        let cw = size / n as f64;
        let mut s = format!(
            "<svg viewBox=\"0 0 360 {}\" class=\"chart\" role=\"img\" aria-label=\"basin map\" xmlns=\"http://www.w3.org/2000/svg\">",
            size + 44.0
        );
        for r in 0..self.swings.len() {
            for c in 0..n {
                let fill = match self.rate(r, c) {
                    Some(v) => heat(v),
                    None => "#2a2f3a".to_string(),
                };
                // Row 0 is the lowest swing: draw it at the bottom.
                let y = t + (self.swings.len() - 1 - r) as f64 * cw;
                let _ = write!(
                    s,
                    "<rect x=\"{:.1}\" y=\"{y:.1}\" width=\"{:.1}\" height=\"{:.1}\" fill=\"{fill}\" stroke=\"#171b22\" stroke-width=\"1\"><title>tilt {:.0}°, swing {:.0}°: {}</title></rect>",
                    l + c as f64 * cw,
                    cw + 0.3,
                    cw + 0.3,
                    self.tilts[c].to_degrees(),
                    self.swings[r].to_degrees(),
                    self.rate(r, c)
                        .map_or("pending".into(), |v| format!("{:.0}%", v * 100.0))
                );
            }
        }
        let (lo, hi) = (self.tilts[0].to_degrees(), self.tilts[n - 1].to_degrees());
        let _ = write!(
            s,
            "<text x=\"{l}\" y=\"{}\" class=\"tick\">{lo:.0}°</text><text x=\"{}\" y=\"{}\" class=\"tick\" text-anchor=\"end\">{hi:.0}°</text><text x=\"{}\" y=\"{}\" class=\"axis\" text-anchor=\"middle\">start tilt offset</text>",
            t + size + 14.0,
            l + size,
            t + size + 14.0,
            l + size / 2.0,
            t + size + 32.0
        );
        let _ = write!(
            s,
            "<text x=\"{}\" y=\"{}\" class=\"tick\" text-anchor=\"end\">{hi:.0}°</text><text x=\"{}\" y=\"{}\" class=\"tick\" text-anchor=\"end\">{lo:.0}°</text><text x=\"12\" y=\"{}\" class=\"axis\" transform=\"rotate(-90 12 {})\" text-anchor=\"middle\">start swing offset</text>",
            l - 4.0,
            t + 10.0,
            l - 4.0,
            t + size,
            t + size / 2.0,
            t + size / 2.0
        );
        // Colour key.
        for k in 0..=10 {
            let v = k as f64 / 10.0;
            let _ = write!(
                s,
                "<rect x=\"{}\" y=\"{:.1}\" width=\"14\" height=\"{:.1}\" fill=\"{}\"/>",
                l + size + 16.0,
                t + (1.0 - v) * (size - size / 11.0),
                size / 11.0 + 0.5,
                heat(v)
            );
        }
        let _ = write!(
            s,
            "<text x=\"{}\" y=\"{}\" class=\"tick\">100%</text><text x=\"{}\" y=\"{}\" class=\"tick\">0%</text></svg>",
            l + size + 34.0,
            t + 12.0,
            l + size + 34.0,
            t + size
        );
        s
    }
}

/// Red (0 %) through amber to green (100 %).
pub fn heat(v: f64) -> String {
    let v = v.clamp(0.0, 1.0);
    let (r, g, b) = if v < 0.5 {
        let k = v / 0.5;
        (200.0 + 40.0 * k, 60.0 + 120.0 * k, 60.0)
    } else {
        let k = (v - 0.5) / 0.5;
        (240.0 - 170.0 * k, 180.0 + 10.0 * k, 60.0 + 40.0 * k)
    };
    format!("#{:02x}{:02x}{:02x}", r as u8, g as u8, b as u8)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_small_map_fills_trial_by_trial() {
        let mut job = BasinJob::new(Method::Designed, 3, 0.5, 2, 1);
        assert_eq!(job.total(), 18);
        job.step();
        assert!(job.rate(0, 0).is_some() && job.rate(0, 1).is_none());
        let mut n = 0;
        job.run_while(|| {
            n += 1;
            n < 1000
        });
        assert!(job.is_done());
        let rates: Vec<f64> = (0..3)
            .flat_map(|r| (0..3).map(move |c| (r, c)))
            .map(|(r, c)| job.rate(r, c).unwrap())
            .collect();
        // Within ±0.5 rad the designed poses find the offsets.
        assert!(rates.iter().sum::<f64>() / 9.0 > 0.8, "{rates:?}");
        assert!(job.to_svg().contains("basin map"));
    }
}
