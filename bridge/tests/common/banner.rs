//! What `headcal serve` prints when it is up: its address, the control token and, with the
//! simulated robot, the simulator's truth. Shared (by `#[path]`) with the end-to-end tests
//! in `tests/`, which start the same binary.

use serde_json::Value;
use std::sync::mpsc::Receiver;
use std::time::{Duration, Instant};

pub struct Banner {
    pub addr: String,
    pub token: String,
    /// `{"offsets":{…},"psi":…,"seed":…}`.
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
