//! The command line. Each subcommand lives in its own module; `anyhow` only at this edge.
//! Exit codes: 0 success, 1 runtime failure, 2 bad arguments (clap), 3 calibration did not
//! converge.

mod bench;
mod bench_accuracy;
mod bench_slow;
mod calibrate;
mod experiment;
mod experiment_realistic;
mod experiment_tables;
mod export;
mod figures;
mod format;
mod model;
pub mod progress;
mod replay;
mod serve;
mod table;

use clap::{Parser, Subcommand};
use std::process::ExitCode;

/// Vestibular calibration of a robot neck.
#[derive(Debug, Parser)]
#[command(name = "headcal", version, about, propagate_version = true)]
pub struct Cli {
    #[command(subcommand)]
    pub command: Command,
}

#[derive(Debug, Subcommand)]
pub enum Command {
    /// Serve the console and the WebSocket protocol, driving a robot link.
    Serve(serve::ServeArgs),
    /// Calibrate a robot headlessly (the simulator, or a robot through a bridge).
    Calibrate(calibrate::CalibrateArgs),
    /// Reproduce the paper's experiment, or map convergence basins.
    Experiment(experiment::ExperimentArgs),
    /// Print the neck chain headcal reads from a URDF (axes, mount, up, limits), and the
    /// up direction the IMU should report at given joint angles.
    Model(model::ModelArgs),
    /// Re-run an estimator on a recorded session.
    Replay(replay::ReplayArgs),
    /// Measure a running bridge: command latency and IMU streaming to many clients, or the
    /// accuracy of live calibrations against their stated sigma (`--calibrations`).
    Bench(bench::BenchArgs),
    /// Write a calibration's result into the robot's own configuration (iCub: head-calib.xml).
    Export(export::ExportArgs),
}

/// A count that must be at least 1 (clap reports a bad value with exit code 2).
pub fn positive(s: &str) -> Result<usize, String> {
    match s.parse::<usize>() {
        Ok(0) => Err("must be at least 1".into()),
        Ok(n) => Ok(n),
        Err(e) => Err(e.to_string()),
    }
}

pub fn run(cli: Cli) -> anyhow::Result<ExitCode> {
    match cli.command {
        Command::Serve(a) => serve::run(a),
        Command::Calibrate(a) => calibrate::run(a),
        Command::Experiment(a) => experiment::run(a),
        Command::Model(a) => model::run(a),
        Command::Replay(a) => replay::run(a),
        Command::Bench(a) => bench::run(a),
        Command::Export(a) => export::run(a),
    }
}
