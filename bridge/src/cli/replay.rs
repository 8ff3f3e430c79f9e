//! `headcal replay`: re-runs an estimator on a session recording (see `crate::replay`).

use super::format::{print_report, progress_line};
use crate::replay::{self, Recording};
use anyhow::Context;
use headcal_core::{Joints, Method};
use std::path::PathBuf;
use std::process::ExitCode;

#[derive(Debug, clap::Args)]
pub struct ReplayArgs {
    /// A recording written by `headcal serve` (data/session-*.jsonl).
    pub file: PathBuf,
    /// Re-run this method's procedure on the recorded observations (it follows the
    /// recording only as far as it asks for poses the recording visited). Without it: the
    /// model-based estimate from every recorded pose.
    #[arg(long)]
    pub method: Option<Method>,
    /// With --method: samples averaged per pose (as in the recorded session).
    #[arg(long, default_value_t = 1)]
    pub samples: usize,
    /// Print JSON on stdout.
    #[arg(long)]
    pub json: bool,
}

pub fn run(args: ReplayArgs) -> anyhow::Result<ExitCode> {
    let text = std::fs::read_to_string(&args.file)
        .with_context(|| format!("reading {}", args.file.display()))?;
    let rec =
        Recording::parse(&text).with_context(|| format!("parsing {}", args.file.display()))?;
    let samples: usize = rec.poses.iter().map(|p| p.observations.len()).sum();
    eprintln!(
        "recording {}: {} ({}), {} poses, {} samples{}{}",
        rec.session,
        rec.robot.name,
        rec.robot.link,
        rec.poses.len(),
        samples,
        if rec.chain_check_poses > 0 {
            format!(
                "; the chain check's {} poses before them left out",
                rec.chain_check_poses
            )
        } else {
            String::new()
        },
        if rec.truncated_at_zero {
            "; stops at an apply_zero (the encoder frame changed there)"
        } else {
            ""
        }
    );
    let recorded = rec.report.as_ref().and_then(|r| r.offsets);
    match args.method {
        None => {
            let r = replay::estimate(&rec)?;
            if args.json {
                let out = serde_json::json!({ "reestimate": r, "recorded_offsets": recorded });
                println!("{}", serde_json::to_string_pretty(&out)?);
            } else {
                println!("estimator      model-based (Levenberg-Marquardt) on every recorded pose");
                line("offsets", r.estimate.offsets);
                line("1-sigma", r.estimate.sigma);
                if let Some(b) = r.bound {
                    line("bound (CRB)", b);
                }
                if let Some(o) = recorded {
                    line("recorded", o);
                    line("difference", r.estimate.offsets - o);
                }
                println!(
                    "fit            chi-square {:.2} over {} degrees of freedom ({:.2} per dof), {} poses, {} samples",
                    r.estimate.chi_square,
                    r.estimate.dof,
                    r.estimate.fit_ratio(),
                    r.poses,
                    r.samples
                );
            }
            Ok(ExitCode::SUCCESS)
        }
        Some(method) => {
            let r = replay::rerun(&rec, method, args.samples.max(1), |e| {
                if let Some(l) = progress_line(e) {
                    eprintln!("{l}");
                }
            });
            if let Some(why) = &r.stopped_early {
                eprintln!("replay stopped early: {why}");
            }
            if args.json {
                println!("{}", serde_json::to_string_pretty(&r)?);
            } else {
                print_report(&r.report, None);
            }
            Ok(if r.report.verdict.is_success() {
                ExitCode::SUCCESS
            } else {
                ExitCode::from(3)
            })
        }
    }
}

fn line(label: &str, j: Joints) {
    let d = j.to_degrees();
    println!(
        "{label:<14} tilt {:>9.4} deg  swing {:>9.4} deg  pan {:>9.4} deg   ({:.5}, {:.5}, {:.5}) rad",
        d.tilt, d.swing, d.pan, j.tilt, j.swing, j.pan
    );
}
