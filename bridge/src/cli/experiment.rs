//! `headcal experiment`: the paper's Tables I and II for every method, and basin maps.

use anyhow::{Context, bail};
use headcal_core::experiment::{
    self, BasinMap, ExperimentConfig, MethodResult, PAPER_CONFIGS, StartConfig, Tally, paper_row,
};
use headcal_core::{Method, NoiseModel};
use std::process::ExitCode;
use std::time::Instant;

#[derive(Debug, clap::Args)]
pub struct ExperimentArgs {
    #[command(subcommand)]
    pub which: Which,
}

#[derive(Debug, clap::Subcommand)]
pub enum Which {
    /// Tables I and II: four start configurations, every method, beside the paper's numbers.
    Paper(PaperArgs),
    /// Success rate over a tilt x swing grid of start configurations.
    Basin(BasinArgs),
    /// The realistic iCub head with an IMU preset's error sources: the paper's model, the
    /// extended one and the time-optimal design.
    Realistic(super::experiment_realistic::RealisticArgs),
}

#[derive(Debug, clap::Args)]
pub struct PaperArgs {
    /// Trials per configuration and method.
    #[arg(long, default_value_t = 1000, value_parser = super::positive)]
    pub trials: usize,
    #[arg(long, default_value_t = 1)]
    pub seed: u64,
    /// IMU samples averaged per pose (the paper: 1).
    #[arg(long, default_value_t = 1, value_parser = super::positive)]
    pub samples: usize,
    /// Methods to run, comma-separated (default: all four).
    #[arg(long, value_delimiter = ',')]
    pub methods: Vec<Method>,
    /// Worker threads (default: the machine's cores).
    #[arg(long, value_parser = super::positive)]
    pub jobs: Option<usize>,
    /// One JSON object on stdout instead of the tables.
    #[arg(long)]
    pub json: bool,
    /// Also time the calibrations: per-method time per calibration and trials per second.
    #[arg(long)]
    pub bench: bool,
}

#[derive(Debug, clap::Args)]
pub struct BasinArgs {
    #[arg(long, default_value = "broyden")]
    pub method: Method,
    /// Trials per cell.
    #[arg(long, default_value_t = 50, value_parser = super::positive)]
    pub trials: usize,
    /// Cells per axis.
    #[arg(long, default_value_t = 7, value_parser = super::positive)]
    pub grid: usize,
    /// Largest start tilt and swing (radians); the grid spans [0, max].
    #[arg(long, default_value_t = 1.0)]
    pub max: f64,
    #[arg(long, default_value_t = 1)]
    pub seed: u64,
    #[arg(long, default_value_t = 1, value_parser = super::positive)]
    pub samples: usize,
    #[arg(long, value_parser = super::positive)]
    pub jobs: Option<usize>,
    #[arg(long)]
    pub json: bool,
}

pub fn run(args: ExperimentArgs) -> anyhow::Result<ExitCode> {
    match args.which {
        Which::Paper(a) => run_paper(a),
        Which::Basin(a) => run_basin(a),
        Which::Realistic(a) => super::experiment_realistic::run(a),
    }
}

pub(super) fn jobs(requested: Option<usize>) -> usize {
    requested
        .unwrap_or_else(|| std::thread::available_parallelism().map_or(1, |n| n.get()))
        .max(1)
}

/// Runs `tasks` on `jobs` threads, keeping their order.
pub(super) fn parallel<T: Send, R: Send>(
    tasks: Vec<T>,
    jobs: usize,
    f: impl Fn(T) -> R + Sync,
) -> Vec<R> {
    let queue = std::sync::Mutex::new(tasks.into_iter().enumerate().collect::<Vec<_>>());
    let results = std::sync::Mutex::new(Vec::new());
    std::thread::scope(|s| {
        for _ in 0..jobs {
            s.spawn(|| {
                loop {
                    let Some((i, t)) = queue.lock().expect("queue").pop() else {
                        break;
                    };
                    let r = f(t);
                    results.lock().expect("results").push((i, r));
                }
            });
        }
    });
    let mut r = results.into_inner().expect("results");
    r.sort_by_key(|(i, _)| *i);
    r.into_iter().map(|(_, v)| v).collect()
}

fn run_paper(a: PaperArgs) -> anyhow::Result<ExitCode> {
    let exp = ExperimentConfig {
        trials: a.trials,
        seed: a.seed,
        samples_per_pose: a.samples,
        noise: NoiseModel::paper(),
        methods: if a.methods.is_empty() {
            Method::ALL.to_vec()
        } else {
            a.methods.clone()
        },
        ..ExperimentConfig::default()
    };
    let jobs = jobs(a.jobs);
    // One task per (method, configuration, chunk of trials), so both cores stay busy.
    let chunk = a.trials.div_ceil(4).max(1);
    let mut tasks = Vec::new();
    for &m in &exp.methods {
        for ci in 0..PAPER_CONFIGS.len() {
            let mut lo = 0;
            while lo < a.trials {
                tasks.push((m, ci, lo..(lo + chunk).min(a.trials)));
                lo += chunk;
            }
        }
    }
    let started = Instant::now();
    let tallies = parallel(tasks.clone(), jobs, |(m, ci, range)| {
        let (tilt, swing) = PAPER_CONFIGS[ci];
        let t0 = Instant::now();
        let n = range.len();
        let tally = experiment::run_configuration(&exp, m, ci, StartConfig { tilt, swing }, range);
        (tally, t0.elapsed().as_secs_f64(), n)
    });
    let wall = started.elapsed().as_secs_f64();
    let mut results: Vec<MethodResult> = Vec::new();
    let mut cpu_per_method: Vec<(Method, f64, usize)> = Vec::new();
    for &m in &exp.methods {
        let (mut secs, mut n) = (0.0, 0);
        for (ci, &(tilt, swing)) in PAPER_CONFIGS.iter().enumerate() {
            let mut merged = Tally::default();
            for ((tm, tci, _), (tally, s, k)) in tasks.iter().zip(&tallies) {
                if *tm == m && *tci == ci {
                    merged.merge(tally);
                    secs += s;
                    n += k;
                }
            }
            results.push(merged.result(m, StartConfig { tilt, swing }));
        }
        cpu_per_method.push((m, secs, n));
    }
    if a.json {
        let out = serde_json::json!({
            "noise_variance": exp.noise.orientation_variance,
            "trials": exp.trials,
            "seed": exp.seed,
            "samples": exp.samples_per_pose,
            "results": results,
        });
        println!(
            "{}",
            serde_json::to_string(&out).context("serialising results")?
        );
    } else {
        print_tables(&exp, &results);
    }
    if a.bench {
        eprintln!("\nbenchmark ({jobs} threads, wall {wall:.2} s):");
        for (m, secs, n) in &cpu_per_method {
            eprintln!(
                "  {:<13} {:>9.1} us per calibration  {:>9.0} trials/s per core",
                m.name(),
                1e6 * secs / *n as f64,
                *n as f64 / secs
            );
        }
        let total: usize = cpu_per_method.iter().map(|c| c.2).sum();
        eprintln!(
            "  all methods   {:>9.0} trials/s on {jobs} threads",
            total as f64 / wall
        );
    }
    Ok(ExitCode::SUCCESS)
}

fn print_tables(exp: &ExperimentConfig, results: &[MethodResult]) {
    println!(
        "Paper experiment: noise variance {} per entry, {} trials per configuration, {} sample(s) per pose, seed {}",
        exp.noise.orientation_variance, exp.trials, exp.samples_per_pose, exp.seed
    );
    println!(
        "Errors in radians: MAE and RMSE over successful trials; CRB = bound's 1-sigma (RMS over trials)."
    );
    for &m in &exp.methods {
        println!("\n{} — {}", m.name(), m.description());
        println!(
            "{:<12} {:>22} {:>22} {:>22} {:>16} {:>9} {:>9} {:>7}  {:>22} {:>6}",
            "config",
            "MAE tilt/swing/pan",
            "RMSE tilt/swing/pan",
            "CRB tilt/swing/pan",
            "RMSE/CRB",
            "failures",
            "flagged",
            "moves",
            "paper MAE",
            "paper"
        );
        for (ci, r) in results.iter().filter(|r| r.method == m).enumerate() {
            let label = config_label(r.config);
            let ratio = r
                .rmse
                .zip(r.crb, |a, b| if b > 0.0 { a / b } else { f64::NAN });
            let paper = paper_row(m, ci)
                .map(|p| {
                    (
                        format!("{:.4} {:.4} {:.4}", p.mae.tilt, p.mae.swing, p.mae.pan),
                        format!("{}/{}", p.failures, p.trials),
                    )
                })
                .unwrap_or(("—".into(), "—".into()));
            println!(
                "{:<12} {:>22} {:>22} {:>22} {:>16} {:>9} {:>9} {:>7.1}  {:>22} {:>6}",
                label,
                triple(r.mae),
                triple(r.rmse),
                triple(r.crb),
                format!("{:.2} {:.2} {:.2}", ratio.tilt, ratio.swing, ratio.pan),
                format!("{}/{}", r.failures, r.trials),
                format!("{}/{}", r.not_converged, r.trials),
                r.mean_moves,
                paper.0,
                paper.1
            );
        }
    }
}

fn triple(j: headcal_core::Joints) -> String {
    format!("{:.4} {:.4} {:.4}", j.tilt, j.swing, j.pan)
}

fn config_label(c: StartConfig) -> String {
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

fn run_basin(a: BasinArgs) -> anyhow::Result<ExitCode> {
    if !(a.max.is_finite() && a.max > 0.0 && a.max < std::f64::consts::FRAC_PI_2) {
        bail!(
            "--max must be a positive angle below pi/2 rad, got {}",
            a.max
        );
    }
    let exp = ExperimentConfig {
        trials: a.trials,
        seed: a.seed,
        samples_per_pose: a.samples,
        ..ExperimentConfig::default()
    };
    let axis = experiment::linspace(0.0, a.max, a.grid);
    let cells: Vec<(usize, usize)> = (0..a.grid)
        .flat_map(|r| (0..a.grid).map(move |c| (r, c)))
        .collect();
    let rates = parallel(cells, jobs(a.jobs), |(r, c)| {
        experiment::basin_cell(&exp, a.method, axis[c], axis[r], (r * a.grid + c) as u64)
    });
    let map = BasinMap {
        method: a.method,
        tilts: axis.clone(),
        swings: axis.clone(),
        trials_per_cell: a.trials,
        success: rates.chunks(a.grid).map(|row| row.to_vec()).collect(),
    };
    if a.json {
        println!(
            "{}",
            serde_json::to_string(&map).context("serialising the map")?
        );
        return Ok(ExitCode::SUCCESS);
    }
    println!(
        "Basin map: {} — success rate (%) over {} trials per cell; rows: start swing, columns: start tilt (rad)",
        a.method, a.trials
    );
    print!("{:>8}", "swing\\tilt");
    for t in &axis {
        print!("{t:>7.2}");
    }
    println!();
    for (r, row) in map.success.iter().enumerate().rev() {
        print!("{:>10.2}", axis[r]);
        for v in row {
            print!("{:>7.0}", 100.0 * v);
        }
        println!();
    }
    Ok(ExitCode::SUCCESS)
}
