//! The command line run as a user runs it: a binary, its arguments, its output.

use serde_json::Value;
use std::path::Path;
use std::process::{Command, Output};

/// Runs `bin` with `args` to its end and returns what it printed and how it exited.
pub fn run(bin: impl AsRef<Path>, args: &[&str]) -> Output {
    Command::new(bin.as_ref())
        .args(args)
        .output()
        .expect("the binary runs")
}

/// The one JSON object a successful run printed on stdout; panics with the run's stderr if
/// it failed, or with stdout if that is not one JSON object.
pub fn json_of(out: &Output) -> Value {
    assert!(
        out.status.success(),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
    serde_json::from_slice(&out.stdout).unwrap_or_else(|e| {
        panic!(
            "stdout is not one JSON object ({e}):\n{}",
            String::from_utf8_lossy(&out.stdout)
        )
    })
}
