//! What `headcal serve` prints when it is up: its address, the control token and, with the
//! simulated robot, the simulator's truth. The bridge's tests and the end-to-end tests in
//! `tests/` read it from the same binary.

use serde_json::Value;
use std::sync::mpsc::Receiver;
use std::time::{Duration, Instant};

/// The three lines `headcal serve --robot sim` prints once it listens.
pub struct Banner {
    /// `headcal: listening on <addr>`.
    pub addr: String,
    /// `headcal: control token <token>`.
    pub token: String,
    /// `headcal: sim truth <json>`: `{"offsets":{…},"psi":…,"seed":…}`.
    pub truth: Value,
}

impl Banner {
    /// Reads stdout lines until all three have come; panics if they do not within `timeout`.
    pub fn wait(lines: &Receiver<String>, timeout: Duration) -> Banner {
        let (mut addr, mut token, mut truth) = (None, None, None);
        let deadline = Instant::now() + timeout;
        while addr.is_none() || token.is_none() || truth.is_none() {
            let left = deadline.saturating_duration_since(Instant::now());
            let line = lines
                .recv_timeout(left)
                .expect("headcal serve printed its address, token and truth");
            if let Some(a) = line.strip_prefix("headcal: listening on ") {
                addr = Some(a.trim().to_string());
            } else if let Some(t) = line.strip_prefix("headcal: control token ") {
                token = Some(t.trim().to_string());
            } else if let Some(t) = line.strip_prefix("headcal: sim truth ") {
                truth = Some(serde_json::from_str(t).expect("truth JSON"));
            }
        }
        Banner {
            addr: addr.unwrap(),
            token: token.unwrap(),
            truth: truth.unwrap(),
        }
    }
}
