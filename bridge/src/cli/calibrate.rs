//! `headcal calibrate`: one headless calibration through the core's state machine, against
//! the simulated head (`--robot sim`) or a robot behind a bridge (`--connect`).

use super::format::{print_report, progress_line};
use anyhow::{Context, bail};
use headcal_core::sim::{self, SimConfig, SimTiming, SimulatedHead};
use headcal_core::{Calibration, ImuKind, Joints, Method, MethodConfig, NoiseModel};
use std::process::ExitCode;

#[derive(Debug, Clone, Copy, PartialEq, Eq, clap::ValueEnum)]
pub enum Robot {
    /// The core's simulated head on virtual time.
    Sim,
}

#[derive(Debug, clap::Args)]
pub struct CalibrateArgs {
    /// Which robot to calibrate (ignored with --connect).
    #[arg(long, value_enum, default_value = "sim")]
    pub robot: Robot,
    /// A bridge's WebSocket URL (ws://host:port/ws): calibrate the robot behind it.
    #[arg(long)]
    pub connect: Option<String>,
    /// The bridge's control token (printed by `headcal serve`).
    #[arg(long)]
    pub token: Option<String>,
    /// systematic, broyden, broyden-safe or designed.
    #[arg(long, default_value = "designed")]
    pub method: Method,
    /// Seed of the simulated head (truth and noise).
    #[arg(long, default_value_t = 1)]
    pub seed: u64,
    /// IMU samples averaged per pose.
    #[arg(long, default_value_t = 1, value_parser = super::positive)]
    pub samples: usize,
    /// The simulated head's true offsets in degrees, "tilt,swing,pan" (default: random
    /// within ±30 degrees from the seed).
    #[arg(long, value_parser = parse_degrees)]
    pub offsets: Option<Joints>,
    /// The simulated IMU.
    #[arg(long, value_enum, default_value = "orientation")]
    pub imu: ImuArg,
    /// Print the report as JSON on stdout.
    #[arg(long)]
    pub json: bool,
}

#[derive(Debug, Clone, Copy, PartialEq, Eq, clap::ValueEnum)]
pub enum ImuArg {
    Orientation,
    Accelerometer,
}

impl From<ImuArg> for ImuKind {
    fn from(a: ImuArg) -> Self {
        match a {
            ImuArg::Orientation => ImuKind::Orientation,
            ImuArg::Accelerometer => ImuKind::Accelerometer,
        }
    }
}

/// Parses "tilt,swing,pan" in degrees.
pub fn parse_degrees(s: &str) -> Result<Joints, String> {
    let v: Vec<f64> = s
        .split(',')
        .map(|p| p.trim().parse::<f64>().map_err(|e| format!("{p:?}: {e}")))
        .collect::<Result<_, _>>()?;
    match v.as_slice() {
        [t, sw, p] if v.iter().all(|x| x.is_finite()) => Ok(Joints::new(*t, *sw, *p).to_radians()),
        _ => Err(format!(
            "expected three finite numbers \"tilt,swing,pan\" in degrees, got {s:?}"
        )),
    }
}

pub fn run(args: CalibrateArgs) -> anyhow::Result<ExitCode> {
    if let Some(url) = &args.connect {
        bail!("calibrating through a bridge ({url}) is not implemented yet");
    }
    let mut sim_config = SimConfig::random(args.seed, 30f64.to_radians());
    if let Some(o) = args.offsets {
        sim_config.offsets = o;
    }
    sim_config.imu = args.imu.into();
    let config = MethodConfig {
        imu: sim_config.imu,
        noise: NoiseModel::paper(),
        samples_per_pose: args.samples,
        ..MethodConfig::default()
    };
    sim_config.limits = config.limits;
    let truth = sim_config.offsets;
    let mut head = SimulatedHead::new(sim_config);
    let mut calibration = Calibration::new(args.method, config);
    let report = sim::run_with(&mut calibration, &mut head, &SimTiming::default(), |e| {
        if let Some(line) = progress_line(e) {
            eprintln!("{line}");
        }
    });
    if args.json {
        let out = serde_json::json!({ "truth": truth, "report": report });
        println!(
            "{}",
            serde_json::to_string_pretty(&out).context("serialising the report")?
        );
    } else {
        print_report(&report, Some(truth));
    }
    Ok(if report.verdict.is_success() {
        ExitCode::SUCCESS
    } else {
        ExitCode::from(3)
    })
}
