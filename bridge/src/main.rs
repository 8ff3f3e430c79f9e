//! `headcal`: the robot bridge (`serve`) and the command-line jobs (`calibrate`,
//! `experiment`, `replay`).

mod cli;
mod client;
mod client_stream;
mod link;
mod replay;
mod robot;
mod server;

use clap::Parser;
use std::process::ExitCode;

fn main() -> ExitCode {
    let args = cli::Cli::parse();
    match cli::run(args) {
        Ok(code) => code,
        Err(e) => {
            eprintln!("headcal: error: {e:#}");
            ExitCode::from(1)
        }
    }
}
