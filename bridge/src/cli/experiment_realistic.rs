//! `headcal experiment realistic`: the realistic iCub head with an IMU preset's error
//! sources, the paper's model beside the extended one and the time-optimal design. The head
//! is a URDF's chain (`--urdf`; by default the iCubGazeboV2_7 model, the current iCub
//! version's, of the official iCub models in headcal's cache, when it is there), else the
//! built-in iCub chain, with a note.

use super::experiment::{jobs, parallel};
use crate::robot::{ModelSection, read_urdf};
use anyhow::{Context, bail};
use headcal_core::experiment::realistic::{
    RealisticConfig, RealisticHead, RealisticMethod, RealisticResult, RealisticTally,
    realistic_head, run_trials,
};
use headcal_core::presets::ImuPreset;
use std::path::{Path, PathBuf};
use std::process::ExitCode;

/// The robot whose URDF the experiment uses by default, from the official iCub models: the
/// model of the current iCub version (v2.7), which icub-models 3.2.0 ships (it has no
/// iCubGenova09, the iCub 3).
pub const DEFAULT_ROBOT: &str = "iCubGazeboV2_7";

/// Where `scripts/setup.sh` unpacks the official iCub models (icub-models 3.2.0), and the
/// robots' folder inside.
const MODELS_CACHE: &str = "headcal/icub-models-3.2.0";
const ROBOTS: &str = "icub_models-3.2.0.data/data/share/iCub/robots";

/// The default URDF: [`DEFAULT_ROBOT`]'s `model.urdf` in the cache (`$XDG_CACHE_HOME`, else
/// `~/.cache`), whether or not it is there.
pub fn default_urdf() -> PathBuf {
    let cache = std::env::var_os("XDG_CACHE_HOME")
        .map(PathBuf::from)
        .or_else(|| std::env::var_os("HOME").map(|h| Path::new(&h).join(".cache")))
        .unwrap_or_else(|| PathBuf::from(".cache"));
    cache
        .join(MODELS_CACHE)
        .join(ROBOTS)
        .join(DEFAULT_ROBOT)
        .join("model.urdf")
}

/// The head the experiment runs on, and where it came from in words.
fn head(urdf: Option<&Path>) -> anyhow::Result<(RealisticHead, String)> {
    let (path, given) = match urdf {
        Some(p) => (p.to_path_buf(), true),
        None => (default_urdf(), false),
    };
    if !given && !path.is_file() {
        eprintln!(
            "note: {} is not there ({DEFAULT_ROBOT} of the official iCub models, which scripts/setup.sh caches): the built-in iCub chain is used; --urdf FILE gives a robot's",
            path.display()
        );
        return Ok((realistic_head(), "the built-in iCub chain".into()));
    }
    let urdf = read_urdf(&path, &ModelSection::default())
        .with_context(|| format!("the head of {}", path.display()))?;
    let head = RealisticHead::from_urdf(&urdf)
        .with_context(|| format!("the neck limits of {}", path.display()))?;
    Ok((head, format!("{} ({})", urdf.robot, path.display())))
}

#[derive(Debug, clap::Args)]
pub struct RealisticArgs {
    /// Trials per method.
    #[arg(long, default_value_t = 1000, value_parser = super::positive)]
    pub trials: usize,
    #[arg(long, default_value_t = 1)]
    pub seed: u64,
    /// IMU preset: bno055, xsens-mtx or paper.
    #[arg(long, default_value = "bno055")]
    pub preset: ImuPreset,
    /// K, the samples per pose of the fixed-K methods (and at the time-optimal one's start
    /// and verification).
    #[arg(long, default_value_t = 100, value_parser = super::positive)]
    pub samples: usize,
    /// Target 1-sigma on the head's zero, degrees: every method stops probing there.
    #[arg(long, default_value_t = 0.05)]
    pub target_deg: f64,
    /// Robot-seconds the time-optimal design may spend (default: no limit).
    #[arg(long)]
    pub time_budget: Option<f64>,
    /// Worker threads (default: the machine's cores).
    #[arg(long, value_parser = super::positive)]
    pub jobs: Option<usize>,
    /// The robot's URDF: its neck chain and joint limits (default: the iCubGazeboV2_7 model
    /// of the official iCub models in headcal's cache when present, else the built-in iCub
    /// chain).
    #[arg(long)]
    pub urdf: Option<PathBuf>,
    /// One JSON object on stdout instead of the table.
    #[arg(long)]
    pub json: bool,
}

pub fn run(a: RealisticArgs) -> anyhow::Result<ExitCode> {
    if !(a.target_deg.is_finite() && a.target_deg > 0.0) {
        bail!(
            "--target-deg must be a positive angle, got {}",
            a.target_deg
        );
    }
    if let Some(b) = a.time_budget
        && !(b.is_finite() && b > 0.0)
    {
        bail!("--time-budget must be a positive number of seconds, got {b}");
    }
    let (head, head_name) = head(a.urdf.as_deref())?;
    let cfg = RealisticConfig {
        head,
        trials: a.trials,
        seed: a.seed,
        preset: a.preset,
        samples_per_pose: a.samples,
        target_sigma: a.target_deg.to_radians(),
        time_budget_s: a.time_budget,
        ..RealisticConfig::default()
    };
    let chunk = a.trials.div_ceil(8).max(1);
    let mut tasks = Vec::new();
    for m in RealisticMethod::ALL {
        let mut lo = 0;
        while lo < a.trials {
            tasks.push((m, lo..(lo + chunk).min(a.trials)));
            lo += chunk;
        }
    }
    let tallies = parallel(tasks.clone(), jobs(a.jobs), |(m, range)| {
        run_trials(&cfg, m, range)
    });
    let results: Vec<RealisticResult> = RealisticMethod::ALL
        .iter()
        .map(|&m| {
            let mut t = RealisticTally::default();
            for ((tm, _), tally) in tasks.iter().zip(&tallies) {
                if *tm == m {
                    t.merge(tally);
                }
            }
            t.result(m)
        })
        .collect();
    if a.json {
        let out = serde_json::json!({
            "preset": cfg.preset,
            "head": head_name,
            "trials": cfg.trials,
            "seed": cfg.seed,
            "samples": cfg.samples_per_pose,
            "target": cfg.target_sigma,
            "results": results,
        });
        println!(
            "{}",
            serde_json::to_string(&out).context("serialising results")?
        );
    } else {
        print_table(&cfg, &head_name, &results);
    }
    Ok(ExitCode::SUCCESS)
}

fn deg3(j: headcal_core::Joints) -> String {
    let d = j.to_degrees();
    format!("{:.4} {:.4} {:.4}", d.tilt, d.swing, d.pan)
}

fn print_table(cfg: &RealisticConfig, head_name: &str, results: &[RealisticResult]) {
    let head = cfg.head;
    let l = head.limits();
    let spec = cfg.preset.spec();
    println!(
        "Realistic experiment: preset {} ({:?}), {} trials per method, K = {}, target {:.3} deg, seed {}",
        cfg.preset,
        spec.kind,
        cfg.trials,
        cfg.samples_per_pose,
        cfg.target_sigma.to_degrees(),
        cfg.seed
    );
    println!(
        "Head: {head_name}, commanded range tilt {:.0}..{:.0}, swing {:.0}..{:.0}, pan {:.0}..{:.0} deg; {:.0} deg/s; settle {:.1} s; start-up offsets up to {:.0} deg",
        l.min.tilt.to_degrees(),
        l.max.tilt.to_degrees(),
        l.min.swing.to_degrees(),
        l.max.swing.to_degrees(),
        l.min.pan.to_degrees(),
        l.max.pan.to_degrees(),
        head.timing.speed.tilt.to_degrees(),
        head.timing.settle_s,
        head.max_offset.to_degrees()
    );
    println!(
        "Error sources within ±{:.2} deg mount (x, y), ±{:.3} m/s² bias, ±{:.1}% scale. Errors of the head's zero in degrees.",
        spec.spreads.mount.to_degrees(),
        spec.spreads.bias,
        100.0 * spec.spreads.scale
    );
    println!(
        "\n{:<13} {:<9} {:>26} {:>26} {:>26} {:>17} {:>10} {:>9} {:>15} {:>6}",
        "method",
        "model",
        "RMSE tilt/swing/pan",
        "max tilt/swing/pan",
        "bound tilt/swing/pan",
        "RMSE/bound",
        "failures",
        "flagged",
        "robot s mean/max",
        "poses"
    );
    for r in results {
        let ratio = r
            .rmse
            .zip(r.bound, |a, b| if b > 0.0 { a / b } else { f64::NAN });
        println!(
            "{:<13} {:<9} {:>26} {:>26} {:>26} {:>17} {:>10} {:>9} {:>15} {:>6.1}",
            r.method,
            r.model,
            deg3(r.rmse),
            deg3(r.max),
            deg3(r.bound),
            format!("{:.2} {:.2} {:.2}", ratio.tilt, ratio.swing, ratio.pan),
            format!("{}/{}", r.failures, r.trials),
            format!("{}/{}", r.flagged, r.trials),
            format!("{:.1}/{:.1}", r.robot_seconds.mean, r.robot_seconds.max),
            r.mean_poses
        );
    }
}
