//! `headcal experiment`'s tables for a person (stdout): Tables I and II per method beside
//! the paper's numbers, and basin maps. Columns line up ([`Table`]), units in the headers.

use super::table::Table;
use headcal_core::Joints;
use headcal_core::experiment::{BasinMap, ExperimentConfig, MethodResult, StartConfig, paper_row};

/// Tables I and II for every method of the experiment.
pub fn print_tables(exp: &ExperimentConfig, results: &[MethodResult]) {
    println!(
        "Paper experiment: noise variance {} per entry, {} trials per configuration, {} sample(s) per pose, seed {}",
        exp.noise.orientation_variance, exp.trials, exp.samples_per_pose, exp.seed
    );
    println!(
        "MAE and RMSE over successful trials; CRB = bound's 1-sigma (RMS over trials); each as tilt swing pan."
    );
    for &m in &exp.methods {
        println!("\n{} — {}", m.name(), m.description());
        let mut t = Table::new([
            "start (rad)",
            "MAE (rad)",
            "RMSE (rad)",
            "CRB (rad)",
            "RMSE/CRB (x)",
            "failed (n/N)",
            "flagged (n/N)",
            "moves (mean)",
            "paper MAE (rad)",
            "paper failed (n/N)",
        ]);
        for (ci, r) in results.iter().filter(|r| r.method == m).enumerate() {
            let ratio = r
                .rmse
                .zip(r.crb, |a, b| if b > 0.0 { a / b } else { f64::NAN });
            let (paper_mae, paper_failures) = paper_row(m, ci)
                .map(|p| (triple(p.mae), format!("{}/{}", p.failures, p.trials)))
                .unwrap_or(("—".into(), "—".into()));
            t.row([
                config_label(r.config),
                triple(r.mae),
                triple(r.rmse),
                triple(r.crb),
                format!("{:.2} {:.2} {:.2}", ratio.tilt, ratio.swing, ratio.pan),
                format!("{}/{}", r.failures, r.trials),
                format!("{}/{}", r.not_converged, r.trials),
                format!("{:.1}", r.mean_moves),
                paper_mae,
                paper_failures,
            ]);
        }
        print!("{}", t.render());
    }
}

fn triple(j: Joints) -> String {
    format!("{:.4} {:.4} {:.4}", j.tilt, j.swing, j.pan)
}

/// A start configuration as `(pi/6, pi/12)`, or in radians.
pub fn config_label(c: StartConfig) -> String {
    let f = |v: f64| {
        let k = std::f64::consts::PI / v;
        if (k - k.round()).abs() < 1e-9 {
            format!("pi/{}", k.round())
        } else {
            format!("{v:.3}")
        }
    };
    format!("({}, {})", f(c.tilt), f(c.swing))
}

/// One basin map: start swing down the rows (largest first), start tilt across.
pub fn print_basin(map: &BasinMap) {
    println!(
        "Basin map: {} — success rate (%) over {} trials per cell; rows: start swing, columns: start tilt (rad)",
        map.method, map.trials_per_cell
    );
    let mut t = Table::new(
        std::iter::once("swing \\ tilt (rad)".to_string())
            .chain(map.tilts.iter().map(|v| format!("{v:.2}"))),
    );
    for (r, row) in map.success.iter().enumerate().rev() {
        t.row(
            std::iter::once(format!("{:.2}", map.swings[r]))
                .chain(row.iter().map(|v| format!("{:.0}", 100.0 * v))),
        );
    }
    print!("{}", t.render());
}
