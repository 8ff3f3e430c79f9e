//! `headcal experiment`: the paper's Tables I and II for every method, and basin maps;
//! with `--figures DIR`, their figures (see [`super::figures`]).

use super::experiment_tables::{print_basin, print_tables};
use super::figures::{self, Writer};
use super::progress::Progress;
use anyhow::{Context, bail};
use headcal_core::experiment::{
    self, BasinMap, ExperimentConfig, MethodResult, PAPER_CONFIGS, StartConfig, Tally, TrialOutcome,
};
use headcal_core::{Method, NoiseModel, SimConfig};
use std::path::{Path, PathBuf};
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
    /// The eyes' offsets (tilt, version, vergence) from simulated views of the board, the
    /// neck known to its sigma, against the Cramér-Rao bound.
    Eyes(super::experiment_eyes::EyesArgs),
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
    /// Write the figures into this folder: Figs. 2-5, the error distributions, Table III
    /// and one run as the console draws it (SVG, and PNG unless --no-png).
    #[arg(long, value_name = "DIR")]
    pub figures: Option<PathBuf>,
    /// With --figures: SVG only.
    #[arg(long, requires = "figures")]
    pub no_png: bool,
}

#[derive(Debug, clap::Args)]
pub struct BasinArgs {
    /// Methods to map, comma-separated. With several, --json prints {"maps": [...]}.
    #[arg(long, default_value = "broyden", value_delimiter = ',')]
    pub method: Vec<Method>,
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
    /// Write the maps as a heat-map figure into this folder (SVG, and PNG unless --no-png).
    #[arg(long, value_name = "DIR")]
    pub figures: Option<PathBuf>,
    /// With --figures: SVG only.
    #[arg(long, requires = "figures")]
    pub no_png: bool,
}

pub fn run(args: ExperimentArgs) -> anyhow::Result<ExitCode> {
    match args.which {
        Which::Paper(a) => run_paper(a),
        Which::Basin(a) => run_basin(a),
        Which::Realistic(a) => super::experiment_realistic::run(a),
        Which::Eyes(a) => super::experiment_eyes::run(a),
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
    let progress = Progress::trials(
        (exp.methods.len() * PAPER_CONFIGS.len() * a.trials) as u64,
        "experiment paper",
    );
    let keep = a.figures.is_some();
    let started = Instant::now();
    let chunks = parallel(tasks.clone(), jobs, |(m, ci, range)| {
        let (tilt, swing) = PAPER_CONFIGS[ci];
        let (start, mc) = (StartConfig { tilt, swing }, exp.method_config(m));
        let t0 = Instant::now();
        let n = range.len();
        let mut tally = Tally::default();
        let mut outcomes = Vec::new();
        for i in range {
            let sim = experiment::trial_sim_config(&exp, ci, start, i);
            let outcome = experiment::run_trial(m, &mc, sim);
            tally.add(&outcome);
            if keep {
                outcomes.push(outcome);
            }
            progress.inc(1);
        }
        (tally, outcomes, t0.elapsed().as_secs_f64(), n)
    });
    let wall = started.elapsed().as_secs_f64();
    progress.finish();
    let mut results: Vec<MethodResult> = Vec::new();
    let mut cpu_per_method: Vec<(Method, f64, usize)> = Vec::new();
    let mut outcomes: Vec<(Method, Vec<TrialOutcome>)> = Vec::new();
    for &m in &exp.methods {
        let (mut secs, mut n) = (0.0, 0);
        let mut all = Vec::new();
        for (ci, &(tilt, swing)) in PAPER_CONFIGS.iter().enumerate() {
            let mut merged = Tally::default();
            for ((tm, tci, _), (tally, o, s, k)) in tasks.iter().zip(&chunks) {
                if *tm == m && *tci == ci {
                    merged.merge(tally);
                    all.extend_from_slice(o);
                    secs += s;
                    n += k;
                }
            }
            results.push(merged.result(m, StartConfig { tilt, swing }));
        }
        cpu_per_method.push((m, secs, n));
        outcomes.push((m, all));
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
    if let Some(dir) = &a.figures {
        paper_figures(&exp, &a, dir, &outcomes)?;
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
    let cells: Vec<(Method, usize, usize)> = a
        .method
        .iter()
        .flat_map(|&m| (0..a.grid).flat_map(move |r| (0..a.grid).map(move |c| (m, r, c))))
        .collect();
    let progress = Progress::trials((cells.len() * a.trials) as u64, "experiment basin");
    let rates = parallel(cells, jobs(a.jobs), |(m, r, c)| {
        let rate = experiment::basin_cell(&exp, m, axis[c], axis[r], (r * a.grid + c) as u64);
        progress.inc(a.trials as u64);
        rate
    });
    progress.finish();
    let maps: Vec<BasinMap> = a
        .method
        .iter()
        .zip(rates.chunks(a.grid * a.grid))
        .map(|(&method, rates)| BasinMap {
            method,
            tilts: axis.clone(),
            swings: axis.clone(),
            trials_per_cell: a.trials,
            success: rates.chunks(a.grid).map(|row| row.to_vec()).collect(),
        })
        .collect();
    if a.json {
        let text = match maps.as_slice() {
            [one] => serde_json::to_string(one),
            all => serde_json::to_string(&serde_json::json!({ "maps": all })),
        };
        println!("{}", text.context("serialising the maps")?);
    } else {
        for map in &maps {
            print_basin(map);
        }
    }
    if let Some(dir) = &a.figures {
        let names: Vec<&str> = a.method.iter().map(|m| m.name()).collect();
        let command = format!(
            "headcal experiment basin --method {} --trials {} --grid {} --max {} --seed {} --samples {} --figures {}",
            names.join(","),
            a.trials,
            a.grid,
            a.max,
            a.seed,
            a.samples,
            dir.display()
        );
        let mut w = Writer::new(dir, !a.no_png)?;
        w.figure(
            "basin",
            &figures::basin::figure(&maps, &figures::made_by(&command)),
        )?;
        w.report();
    }
    Ok(ExitCode::SUCCESS)
}

/// Figs. 2-5 (trial 0 of each start configuration, for broyden, broyden-safe and designed
/// where they ran), the error distributions, Table III and one run as the console draws it.
fn paper_figures(
    exp: &ExperimentConfig,
    a: &PaperArgs,
    dir: &Path,
    outcomes: &[(Method, Vec<TrialOutcome>)],
) -> anyhow::Result<()> {
    use figures::paper;
    let methods = if a.methods.is_empty() {
        String::new()
    } else {
        let names: Vec<&str> = a.methods.iter().map(|m| m.name()).collect();
        format!(" --methods {}", names.join(","))
    };
    let command = format!(
        "headcal experiment paper --trials {} --seed {} --samples {}{methods} --figures {}",
        a.trials,
        a.seed,
        a.samples,
        dir.display()
    );
    let made_by = figures::made_by(&command);
    let mut w = Writer::new(dir, !a.no_png)?;
    let shown: Vec<Method> = [Method::Broyden, Method::BroydenSafe, Method::Designed]
        .into_iter()
        .filter(|m| exp.methods.contains(m))
        .collect();
    if !shown.is_empty() {
        for (ci, &(tilt, swing)) in PAPER_CONFIGS.iter().enumerate() {
            let start = StartConfig { tilt, swing };
            let traces: Vec<paper::Trace> = shown
                .iter()
                .map(|&m| {
                    let sim = experiment::trial_sim_config(exp, ci, start, 0);
                    paper::trace(m, &exp.method_config(m), sim)
                })
                .collect();
            let fig = paper::convergence(ci + 2, start, &traces, &made_by);
            w.figure(&format!("fig{}", ci + 2), &fig)?;
        }
    }
    w.figure("errors", &paper::errors(outcomes, exp.trials, &made_by))?;
    // Table III's run: broyden from the paper's start, on a head seeded by --seed.
    let sim = SimConfig {
        offsets: paper::TABLE_III_START,
        noise: exp.noise,
        ..SimConfig::random(exp.seed ^ 0x7AB1E3, 0.0)
    };
    let mc = exp.method_config(Method::Broyden);
    let run = paper::trace(Method::Broyden, &mc, sim.clone());
    let safe = paper::trace(
        Method::BroydenSafe,
        &exp.method_config(Method::BroydenSafe),
        sim,
    );
    w.figure("table3", &paper::table3(&[run, safe.clone()], &made_by))?;
    // The console's charts of the broyden-safe run (its floor: the method's own).
    let floor = exp.method_config(Method::BroydenSafe).noise_floor();
    w.figure("run", &paper::run(&safe, floor, &made_by))?;
    w.data(
        "run",
        &serde_json::json!({ "noise_floor": floor, "trace": safe }),
    )?;
    w.report();
    Ok(())
}
