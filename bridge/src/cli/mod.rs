//! The command line. Each subcommand lives in its own module; `anyhow` only at this edge.
//! Exit codes: 0 success, 1 runtime failure, 2 bad arguments (clap), 3 calibration did not
//! converge.

mod bench;
mod bench_accuracy;
mod bench_edge;
mod bench_slow;
mod calibrate;
mod calibrate_eyes;
mod docs;
mod experiment;
mod experiment_eyes;
mod experiment_realistic;
mod experiment_tables;
mod export;
mod export_can;
mod export_eyes;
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
    /// The subcommand.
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
    /// Measure the bridge's edge: start each given `headcal` binary as `serve --robot sim`
    /// and print one column of figures per binary (latency, IMU to many clients, new
    /// clients among slow ones, memory per idle connection, the edge's lines).
    BenchEdge(bench_edge::BenchEdgeArgs),
    /// Write a calibration's result into the robot's own configuration (iCub: head-calib.xml).
    Export(export::ExportArgs),
    /// Print a shell's completion script for headcal (bash, zsh, fish, elvish, powershell).
    Completions(docs::CompletionsArgs),
    /// Write headcal's man pages (headcal.1 and one per subcommand), or print headcal.1.
    Man(docs::ManArgs),
}

/// Why a command-line value was refused. clap prints it after the option's name and exits
/// with code 2, so each says what a good value looks like.
#[derive(Clone, Debug, PartialEq, Eq, thiserror::Error)]
pub enum ArgError {
    /// A count of 0 where at least one is needed.
    #[error("must be at least 1")]
    Zero,
    /// Not a whole number (a count, or a joint's index on the robot's board).
    #[error("{0:?} is not a whole number (0, 1, 2, ...)")]
    NotWhole(String),
    /// A joint sign other than +1 or -1.
    #[error("a sign is +1 or -1, not {0:?}")]
    NotSign(String),
    /// A list that is not three values, one per neck joint (tilt, swing, pan).
    #[error("three values separated by commas (tilt,swing,pan), not {0}")]
    NotThree(usize),
    /// Not a finite number.
    #[error("{0:?} is not a number")]
    NotNumber(String),
}

/// A count that must be at least 1 (clap reports a bad value with exit code 2).
pub fn positive(s: &str) -> Result<usize, ArgError> {
    match s.trim().parse::<usize>() {
        Ok(0) => Err(ArgError::Zero),
        Ok(n) => Ok(n),
        Err(_) => Err(ArgError::NotWhole(s.to_string())),
    }
}

/// Three comma-separated values, each read by `one`.
pub fn three<T>(s: &str, one: impl Fn(&str) -> Result<T, ArgError>) -> Result<[T; 3], ArgError> {
    let v: Vec<T> = s
        .split(',')
        .map(|x| one(x.trim()))
        .collect::<Result<_, _>>()?;
    v.try_into()
        .map_err(|v: Vec<T>| ArgError::NotThree(v.len()))
}

/// Runs the subcommand; the exit code says how it ended (module docs).
pub fn run(cli: Cli) -> anyhow::Result<ExitCode> {
    match cli.command {
        Command::Serve(a) => serve::run(a),
        Command::Calibrate(a) => calibrate::run(a),
        Command::Experiment(a) => experiment::run(a),
        Command::Model(a) => model::run(a),
        Command::Replay(a) => replay::run(a),
        Command::Bench(a) => bench::run(a),
        Command::BenchEdge(a) => bench_edge::run(a),
        Command::Export(a) => export::run(a),
        Command::Completions(a) => docs::completions(a),
        Command::Man(a) => docs::man(a),
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn counts_and_triples_say_what_is_wrong() {
        assert_eq!(positive("3"), Ok(3));
        assert_eq!(positive("0"), Err(ArgError::Zero));
        assert_eq!(positive("-1"), Err(ArgError::NotWhole("-1".into())));
        assert_eq!(three("1,2,3", positive), Ok([1, 2, 3]));
        assert_eq!(three("1,2", positive), Err(ArgError::NotThree(2)));
        assert_eq!(three("1,0,3", positive), Err(ArgError::Zero));
    }

    #[test]
    fn clap_reports_the_reason() {
        let err = Cli::try_parse_from(["headcal", "experiment", "paper", "--trials", "0"])
            .map(|_| ())
            .unwrap_err();
        assert_eq!(err.kind(), clap::error::ErrorKind::ValueValidation);
        assert!(err.to_string().contains("must be at least 1"), "{err}");
    }
}
