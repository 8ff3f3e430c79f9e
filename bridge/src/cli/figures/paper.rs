//! The paper experiment's figures: Figs. 2-5 (tilt and swing along the iterations from each
//! start configuration), the error distributions against the bound, Table III as a figure,
//! and one calibration as the console draws it.

use super::config_label;
use headcal_core::experiment::{StartConfig, TrialOutcome};
use headcal_core::{Event, IterationEvent, Joints, Method, MethodConfig, SimConfig, experiment};
use headcal_plots::calibration::{self, JOINTS};
use headcal_plots::palette::{BOUND, NEUTRAL, method_color};
use headcal_plots::{Chart, Figure, Panel, Rule, Series, Size, Span};

/// One calibration's iterations, with the truth it ran against.
#[derive(Clone, Debug, serde::Serialize, serde::Deserialize)]
pub struct Trace {
    pub method: Method,
    /// The simulated head's true offsets (radians).
    pub truth: Joints,
    /// The body's azimuth (radians).
    pub psi: f64,
    pub iterations: Vec<IterationEvent>,
    /// How the run scored against the truth.
    pub outcome: TrialOutcome,
}

/// Runs `method` on `sim` and keeps every iteration.
pub fn trace(method: Method, config: &MethodConfig, sim: SimConfig) -> Trace {
    let (truth, psi) = (sim.offsets, sim.psi);
    let mut iterations = Vec::new();
    let outcome = experiment::run_trial_with(method, config, sim, |e| {
        if let Event::Iteration(it) = e {
            iterations.push(it.clone());
        }
    });
    Trace {
        method,
        truth,
        psi,
        iterations,
        outcome,
    }
}

/// The paper's Table III: the IMU rotation's r31, r32, r13, r23, r33 along Broyden's
/// iterations on the real iCub, from θ⁰ = (0.7561, 0.3047, 0.5927) rad (Section IV-C).
pub const TABLE_III: [[f64; 5]; 10] = [
    [0.448124, -0.565588, -0.365259, -0.622327, 0.692311],
    [0.404702, 0.03108, 0.220109, -0.34103, 0.91392],
    [0.030612, 0.262968, 0.250975, 0.084264, 0.964319],
    [-0.138035, 0.059402, -0.008302, 0.150045, 0.988644],
    [-0.064814, -0.097917, -0.116638, 0.013573, 0.993082],
    [0.054952, -0.052626, -0.019847, -0.073453, 0.997101],
    [0.042871, 0.023935, 0.041518, -0.02621, 0.998794],
    [0.003065, 0.041944, 0.038273, 0.017432, 0.999115],
    [-0.029368, -0.002641, -0.016464, 0.024462, 0.999565],
    [0.003777, -0.005103, -0.002637, -0.005775, 0.999998],
];

/// Table III's start offsets (radians).
pub const TABLE_III_START: Joints = Joints::new(0.7561, 0.3047, 0.5927);

const WIDE: Size = Size::new(640.0, 250.0);
const SMALL: Size = Size::new(320.0, 250.0);
const THIRD: Size = Size::new(420.0, 300.0);
/// The console's Convergence charts at the width the figure draws them.
pub const CONSOLE: Size = Size::new(560.0, 250.0);

/// Figs. 2-5: each joint's angle from its true zero (encoder + true offset) at every pose,
/// one line per method, tilt above swing.
pub fn convergence(number: usize, start: StartConfig, traces: &[Trace], made_by: &str) -> Figure {
    let panels = [0, 1]
        .iter()
        .map(|&k| {
            let series = traces
                .iter()
                .map(|t| {
                    let pts = t
                        .iterations
                        .iter()
                        .map(|i| {
                            let angle = i.encoders.get(k) + t.truth.get(k);
                            (i.iteration as f64, angle.to_degrees())
                        })
                        .collect();
                    Series::line(t.method.name(), method_color(t.method), pts)
                })
                .collect();
            let chart = Chart {
                title: Some(JOINTS[k].into()),
                x_label: "iteration (pose)".into(),
                y_label: format!("{} from its true zero (deg)", JOINTS[k]),
                integer_x: true,
                series,
                rules: vec![Rule {
                    value: 0.0,
                    label: "true zero".into(),
                    color: NEUTRAL.into(),
                }],
                empty: "no iterations".into(),
                ..Chart::default()
            };
            Panel {
                svg: chart.to_svg(WIDE),
                size: WIDE,
            }
        })
        .collect();
    let truth = traces.first().map(|t| (t.truth.pan, t.psi));
    Figure {
        title: format!(
            "Fig. {number}: tilt and swing along the iterations from {}",
            config_label(start.tilt, start.swing)
        ),
        caption: format!(
            "Each joint's angle from its true zero (encoder + true offset, degrees) at every pose \
             measured, trial 0 of this start configuration{}, the same simulated head for every \
             method. The paper's Fig. {number} shows broyden; broyden-safe and designed are this \
             project's methods. {made_by}",
            truth.map_or(String::new(), |(pan, psi)| format!(
                " (start pan {pan:.3} rad, body azimuth {psi:.3} rad)"
            )),
        ),
        columns: 1,
        panels,
    }
}

/// The errors of one method's trials as a histogram (degrees).
fn error_panel(method: Method, k: usize, outcomes: &[TrialOutcome]) -> Panel {
    let errors: Vec<f64> = outcomes
        .iter()
        .filter(|o| o.success)
        .filter_map(|o| o.error.map(|e| e.get(k).to_degrees()))
        .collect();
    let bounds: Vec<f64> = outcomes
        .iter()
        .filter_map(|o| o.bound.map(|b| b.get(k)))
        .collect();
    let sigma = if bounds.is_empty() {
        f64::NAN
    } else {
        (bounds.iter().map(|b| b * b).sum::<f64>() / bounds.len() as f64)
            .sqrt()
            .to_degrees()
    };
    let mut abs: Vec<f64> = errors.iter().map(|e| e.abs()).collect();
    abs.sort_by(f64::total_cmp);
    let p98 = abs
        .get((abs.len() as f64 * 0.98) as usize)
        .or(abs.last())
        .copied()
        .unwrap_or(1.0);
    let range = (if sigma.is_finite() { 4.0 * sigma } else { 0.0 })
        .max(p98)
        .max(1e-3);
    let bins = 25;
    let width = 2.0 * range / bins as f64;
    let mut counts = vec![0usize; bins];
    let mut beyond = 0;
    for e in &errors {
        let b = ((e + range) / width).floor();
        if (0.0..bins as f64).contains(&b) {
            counts[b as usize] += 1;
        } else {
            beyond += 1;
        }
    }
    let bars = counts
        .iter()
        .enumerate()
        .map(|(i, c)| (-range + (i as f64 + 0.5) * width, *c as f64))
        .collect();
    let mut series = vec![Series::bars(
        &format!(
            "{} trials{}",
            errors.len(),
            if beyond > 0 {
                format!(" ({beyond} off scale)")
            } else {
                String::new()
            }
        ),
        method_color(method),
        bars,
        width,
    )];
    let mut spans = Vec::new();
    if sigma.is_finite() && sigma > 0.0 {
        // The errors' density if they were at the bound, scaled to counts per bin.
        let n = errors.len() as f64;
        let curve = (0..=80)
            .map(|i| {
                let x = -range + 2.0 * range * i as f64 / 80.0;
                let pdf = (-0.5 * (x / sigma).powi(2)).exp()
                    / (sigma * (2.0 * std::f64::consts::PI).sqrt());
                (x, n * width * pdf)
            })
            .collect();
        series.push(Series::line("N(0, CRB²)", BOUND, curve).without_markers());
        spans.push(Span {
            lo: -sigma,
            hi: sigma,
            label: format!("CRB ±1σ = {sigma:.2}°"),
            color: BOUND.into(),
        });
    }
    let chart = Chart {
        title: Some(format!("{} — {}", method.name(), JOINTS[k])),
        x_label: format!("{} error (deg)", JOINTS[k]),
        y_label: "trials per bin (count)".into(),
        x_range: Some((-range, range)),
        series,
        spans,
        empty: "no successful trial".into(),
        ..Chart::default()
    };
    Panel {
        svg: chart.to_svg(SMALL),
        size: SMALL,
    }
}

/// The error distributions: one row per method, one column per joint, the successful
/// trials of all four start configurations pooled, beside the bound.
pub fn errors(outcomes: &[(Method, Vec<TrialOutcome>)], trials: usize, made_by: &str) -> Figure {
    let panels = outcomes
        .iter()
        .flat_map(|(m, o)| (0..3).map(move |k| error_panel(*m, k, o)))
        .collect();
    Figure {
        title: "Errors per method and joint, against the Cramér-Rao bound".into(),
        caption: format!(
            "Estimate minus truth (degrees) of the successful trials (every joint within 0.5 rad), \
             {trials} trials from each of the paper's four start configurations pooled. The red \
             band is ±1σ of the bound (the Cramér-Rao bound of the poses each trial visited, at \
             the truth, RMS over the trials) and the curve the normal density an estimator at \
             the bound would give. Bins span ±max(4σ, the 98th percentile of |error|). {made_by}"
        ),
        columns: 3,
        panels,
    }
}

/// Table III's rows from the paper, for [`calibration::entries_series`].
fn paper_rows() -> Vec<(usize, [Option<f64>; 5])> {
    TABLE_III
        .iter()
        .enumerate()
        .map(|(i, r)| (i, r.map(Some)))
        .collect()
}

/// Whether a run ended within 0.5 rad of the truth on every joint, and its error.
fn outcome(t: &Trace) -> String {
    match t.outcome.error {
        Some(e) if t.outcome.success => format!(
            "succeeded, error ({:.3}, {:.3}, {:.3}) rad",
            e.tilt, e.swing, e.pan
        ),
        Some(e) => format!(
            "failed, error ({:.2}, {:.2}, {:.2}) rad",
            e.tilt, e.swing, e.pan
        ),
        None => "failed, no estimate".into(),
    }
}

/// Table III as a figure: simulated runs' IMU entries beside the paper's real-robot ones,
/// on one shared axis.
pub fn table3(runs: &[Trace], made_by: &str) -> Figure {
    let rows: Vec<Vec<(usize, [Option<f64>; 5])>> = runs
        .iter()
        .map(|t| calibration::entries_rows(&t.iterations))
        .chain(std::iter::once(paper_rows()))
        .collect();
    let values = rows
        .iter()
        .flatten()
        .flat_map(|(_, e)| e.iter().flatten().copied());
    let range = headcal_plots::axis::extent(values).map(headcal_plots::axis::padded);
    let titles = runs
        .iter()
        .map(|t| format!("simulated: {}", t.method.name()))
        .chain(std::iter::once("paper: iCub, broyden".to_string()));
    let panels = titles
        .zip(&rows)
        .map(|(title, rows)| {
            let chart = Chart {
                title: Some(title),
                x_label: "iteration (pose)".into(),
                y_label: "IMU rotation entry (unitless)".into(),
                integer_x: true,
                y_range: range,
                series: calibration::entries_series(rows, false),
                rules: vec![Rule {
                    value: 0.0,
                    label: "upright: r31 = r32 = r13 = r23 = 0".into(),
                    color: NEUTRAL.into(),
                }],
                empty: "no iterations".into(),
                ..Chart::default()
            };
            Panel {
                svg: chart.to_svg(THIRD),
                size: THIRD,
            }
        })
        .collect();
    let outcomes: Vec<String> = runs
        .iter()
        .map(|t| format!("{} {}", t.method.name(), outcome(t)))
        .collect();
    Figure {
        title: "Table III: the IMU's orientation entries along the iterations".into(),
        caption: format!(
            "Entries r31, r32, r13, r23 (zero when the head is upright) and r33 (one) of the \
             IMU's rotation at each pose from Table III's start θ⁰ = (0.7561, 0.3047, 0.5927) \
             rad: the simulated head with the paper's noise (body azimuth {:.3} rad; {}), and \
             the values the paper measured with broyden on the iCub. {made_by}",
            runs.first().map_or(0.0, |t| t.psi),
            outcomes.join("; ")
        ),
        columns: rows.len(),
        panels,
    }
}

/// One calibration as the console's Convergence panel draws it (the same functions, the
/// same bytes for the same iterations and size).
pub fn run(trace: &Trace, noise_floor: f64, made_by: &str) -> Figure {
    Figure {
        title: format!(
            "The console's charts of one run: {} from Table III's start",
            trace.method.name()
        ),
        caption: format!(
            "Top: all three joints' encoders per pose (solid), and the zero pose the estimate \
             points at (dashed) within ±1σ of the Cramér-Rao bound for the poses so far (band), \
             degrees. Middle: each joint's estimate minus the latest one, in the bound's band, \
             on an axis of ±4 latest bounds. Bottom: the upright residual against the noise floor. Start offsets \
             ({:.4}, {:.4}, {:.4}) rad, body azimuth {:.3} rad; the run {}. The iterations are in \
             run.json. {made_by}",
            trace.truth.tilt,
            trace.truth.swing,
            trace.truth.pan,
            trace.psi,
            outcome(trace)
        ),
        columns: 1,
        panels: vec![
            Panel {
                svg: calibration::joints_chart(&trace.iterations, CONSOLE),
                size: CONSOLE,
            },
            Panel {
                svg: calibration::settling_chart(&trace.iterations, CONSOLE),
                size: CONSOLE,
            },
            Panel {
                svg: calibration::residual_chart(&trace.iterations, noise_floor, CONSOLE),
                size: CONSOLE,
            },
        ],
    }
}
