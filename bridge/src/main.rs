//! `headcal`: the robot bridge (`serve`) and the command-line jobs (`calibrate`,
//! `experiment`, `replay`, ...), all in [`headcal_bridge`].

use clap::Parser;
use std::process::ExitCode;

fn main() -> ExitCode {
    let args = headcal_bridge::Cli::parse();
    match headcal_bridge::run(args) {
        Ok(code) => code,
        Err(e) => {
            eprintln!("headcal: error: {e:#}");
            ExitCode::from(1)
        }
    }
}
