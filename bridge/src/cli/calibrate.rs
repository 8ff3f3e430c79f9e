//! `headcal calibrate`: one headless calibration through the core's state machine, against
//! the simulated head (`--robot sim`) or a robot behind a bridge (`--connect`).

use super::format::{print_report, progress_line};
use anyhow::{Context, bail};
use headcal_core::experiment::realistic::{RealisticConfig, RealisticMethod};
use headcal_core::extended::{ErrorModel, ParameterSet};
use headcal_core::presets::ImuPreset;
use headcal_core::sim::{self, SimConfig, SimTiming, SimulatedHead};
use headcal_core::{Calibration, ImuKind, Joints, Method, MethodConfig, NoiseModel};
use std::path::PathBuf;
use std::process::ExitCode;

use crate::client::{self, BridgeClient};
use crate::client_stream::Trust;
use headcal_core::protocol::{ClientMessage, Role};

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
    #[arg(
        long,
        value_enum,
        default_value = "orientation",
        conflicts_with = "preset"
    )]
    pub imu: ImuArg,
    /// A realistic simulated head: the iCub in its real neck range at 10 deg/s, with this
    /// IMU preset (bno055, xsens-mtx or paper) and error sources drawn from the seed within
    /// the preset's spreads.
    #[arg(long)]
    pub preset: Option<ImuPreset>,
    /// The error sources estimated beside the offsets: offsets, offsets+mount,
    /// offsets+mount+bias+scale, ... (default: offsets; with --preset, what the IMU needs).
    #[arg(long)]
    pub model: Option<ParameterSet>,
    /// Time-optimal design: poses and K per pose to bring every offset's 1-sigma to this
    /// (degrees) in the fewest robot-seconds. With --connect the time-optimal design is the
    /// default, toward the robot's `target_sigma_deg`, else a third of its encoder tick.
    #[arg(long)]
    pub target_deg: Option<f64>,
    /// With --target-deg: the robot-seconds the design may spend.
    #[arg(long, requires = "target_deg")]
    pub time_budget: Option<f64>,
    /// Print the report as JSON on stdout.
    #[arg(long)]
    pub json: bool,
    /// With --connect: on success, set the bridge's encoder zero from the result.
    #[arg(long)]
    pub apply_zero: bool,
    /// With a wss:// --connect: trust the certificates in this PEM file (a self-signed
    /// bridge's own certificate, or the lab's CA) instead of the system's store.
    #[arg(long)]
    pub tls_ca: Option<PathBuf>,
    /// Calibrate the eyes' zero, after the neck's: over YARP (--yarp), with the neck's
    /// result given (--neck-offsets-deg, --neck-sigma-deg).
    #[arg(long)]
    pub eyes: bool,
    #[command(flatten)]
    pub eyes_args: super::calibrate_eyes::EyesCalibArgs,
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

/// Parses "tilt,swing,pan" in degrees (for clap).
pub fn parse_degrees(s: &str) -> Result<Joints, headcal_core::ParseJointsError> {
    Joints::parse_degrees(s)
}

pub fn run(args: CalibrateArgs) -> anyhow::Result<ExitCode> {
    if args.eyes {
        return super::calibrate_eyes::run(&args.eyes_args, args.json);
    }
    if let Some(url) = &args.connect {
        return run_connected(url, &args);
    }
    check_target_args(&args)?;
    let (sim_config, mut config) = match args.preset {
        Some(preset) => {
            let realistic = RealisticConfig {
                seed: args.seed,
                preset,
                samples_per_pose: args.samples,
                ..RealisticConfig::default()
            };
            let mut sim_config = realistic.trial_head(0);
            if let Some(o) = args.offsets {
                sim_config.offsets = o;
            }
            (
                sim_config,
                realistic.method_config(RealisticMethod::Extended),
            )
        }
        None => {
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
            (sim_config, config)
        }
    };
    apply_model_args(&mut config, &args);
    let timing = SimTiming::from_motion(&config.timing);
    let truth = sim_config.offsets;
    let sources = sim_config.sources;
    let mut head = SimulatedHead::new(sim_config);
    let mut calibration = Calibration::new(args.method, config);
    let report = sim::run_with(&mut calibration, &mut head, &timing, |e| {
        if let Some(line) = progress_line(e) {
            eprintln!("{line}");
        }
    });
    if args.json {
        let out = serde_json::json!({ "truth": truth, "sources": sources, "report": report });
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

/// Refuses a `--target-deg` or `--time-budget` that is not positive.
fn check_target_args(args: &CalibrateArgs) -> anyhow::Result<()> {
    if let Some(t) = args.target_deg
        && !(t.is_finite() && t > 0.0)
    {
        bail!("--target-deg must be a positive angle, got {t}");
    }
    if let Some(b) = args.time_budget
        && !(b.is_finite() && b > 0.0)
    {
        bail!("--time-budget must be a positive number of seconds, got {b}");
    }
    Ok(())
}

/// `--model` and `--target-deg` (with `--time-budget`) on a method configuration.
fn apply_model_args(config: &mut MethodConfig, args: &CalibrateArgs) {
    if let Some(set) = args.model {
        config.model = ErrorModel {
            set,
            ..ErrorModel::default()
        };
    }
    if let Some(t) = args.target_deg {
        config.target_sigma = t.to_radians();
        config.time_optimal = true;
        config.time_budget_s = args.time_budget;
        config.max_moves = config.max_moves.max(40);
    }
}

/// `--connect`: the same procedure with the bridge as the robot. The method is configured
/// from the robot the bridge describes (limits, IMU, noise, speeds) and, when the bridge
/// names the robot's IMU preset, with the extended model that IMU needs; `--model` and
/// `--target-deg` apply as in a simulated run. `--seed`, `--offsets`, `--imu` and
/// `--preset` describe a simulated head and do not apply.
fn run_connected(url: &str, args: &CalibrateArgs) -> anyhow::Result<ExitCode> {
    if args.preset.is_some() {
        bail!(
            "--preset describes a simulated head: with --connect the bridge's robot configuration names its IMU (`[imu] preset`)"
        );
    }
    let token = args
        .token
        .as_deref()
        .context("--connect needs --token (printed by `headcal serve`)")?;
    let trust = Trust {
        ca: args.tls_ca.clone(),
    };
    let mut bridge = BridgeClient::connect(url, Role::Control, Some(token), &trust)
        .with_context(|| format!("connecting to {url}"))?;
    if bridge.session.role != Role::Control {
        bail!("another client controls the robot behind {url}");
    }
    bridge.on_status = Some(Box::new(|state, message| {
        eprintln!("bridge: {state}: {message}");
    }));
    eprintln!(
        "connected to {} ({}, session {}): calibrating by {}",
        bridge.session.robot.name, bridge.session.robot.link, bridge.session.session, args.method
    );
    if bridge.session.zero != Joints::ZERO {
        eprintln!(
            "note: the bridge has a zero applied ({:.4} rad): the offsets found are relative to it",
            bridge.session.zero
        );
    }
    let mut config = client::session_config(&bridge.session, args.samples);
    check_target_args(args)?;
    apply_model_args(&mut config, args);
    if config.time_optimal {
        eprintln!(
            "design: time-optimal toward a 1-sigma of {:.4} deg on each offset ({})",
            config.target_sigma.to_degrees(),
            if args.target_deg.is_some() {
                "--target-deg"
            } else if bridge.session.robot.target_sigma.is_some() {
                "the robot's target_sigma_deg"
            } else {
                "a third of the encoder tick"
            }
        );
    }
    eprintln!(
        "model {}{}",
        config.model.set,
        match bridge.session.imu_preset {
            Some(p) => format!(" (the robot's IMU preset: {p})"),
            None => String::new(),
        }
    );
    let report = client::calibrate_with(&mut bridge, args.method, config, |e| {
        if let Some(line) = progress_line(e) {
            eprintln!("{line}");
        }
    })
    .context("calibrating through the bridge")?;
    let report_msg = report.clone();
    bridge
        .request_ack(|id| ClientMessage::Report {
            id,
            report: Box::new(report_msg),
        })
        .context("storing the report in the bridge's recording")?;
    if args.apply_zero {
        match report.applicable_offsets() {
            Some(offsets) if report.verdict.is_success() => {
                bridge
                    .request_ack(|id| ClientMessage::ApplyZero { id, offsets })
                    .context("applying the zero")?;
                match report.undetermined_words() {
                    Some(why) => eprintln!(
                        "zero applied to the determined joints only ({why}: its zero is untouched)"
                    ),
                    None => eprintln!("zero applied: the encoders now read true angles"),
                }
            }
            _ if !report.verdict.is_success() => {
                eprintln!("not applying the zero: the calibration did not converge")
            }
            _ => eprintln!(
                "not applying the zero: {}",
                report
                    .undetermined_words()
                    .unwrap_or_else(|| "the report holds no offsets".into())
            ),
        }
    }
    bridge.close();
    if args.json {
        let out = serde_json::json!({ "report": report });
        println!(
            "{}",
            serde_json::to_string_pretty(&out).context("serialising the report")?
        );
    } else {
        print_report(&report, None);
    }
    Ok(if report.verdict.is_success() {
        ExitCode::SUCCESS
    } else {
        ExitCode::from(3)
    })
}
