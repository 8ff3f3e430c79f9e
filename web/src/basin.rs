//! The basin explorer: success rate over a grid of start (tilt, swing) offsets, computed a
//! trial at a time so the page can spread it over frames and never freeze.

use headcal_core::Method;
use headcal_core::experiment::{ExperimentConfig, basin_cell, linspace};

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

    /// The map as the shared heat map (`headcal-plots`), `width` CSS pixels wide: start
    /// offsets in degrees, success rate so far per cell, grey where no trial ran yet.
    pub fn to_svg(&self, width: f64) -> String {
        let w = if width.is_finite() && width >= 1.0 {
            width.round().clamp(240.0, 560.0)
        } else {
            440.0
        };
        headcal_plots::HeatMap {
            title: None,
            x_label: "start tilt offset (deg)".into(),
            y_label: "start swing offset (deg)".into(),
            columns: self.tilts.iter().map(|t| t.to_degrees().round()).collect(),
            rows: self.swings.iter().map(|s| s.to_degrees().round()).collect(),
            values: (0..self.swings.len())
                .map(|r| (0..self.tilts.len()).map(|c| self.rate(r, c)).collect())
                .collect(),
            scale_label: "success (%)".into(),
            unit: "°".into(),
        }
        .to_svg(headcal_plots::Size::new(w, (w * 0.8).round()))
    }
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
        let svg = job.to_svg(440.0);
        assert!(svg.contains("start tilt offset (deg)") && svg.contains("success (%)"));
        assert_eq!(svg.matches("data-value=").count(), 9);
    }
}
