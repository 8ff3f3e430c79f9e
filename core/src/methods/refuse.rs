//! A planner that refuses to run: the configuration asks for what its method cannot do. The
//! procedure fails with the reason before anything moves ([`Planner::refusal`]); driven
//! directly, it finishes at the first pose (the start, where the head already is).

use super::{Plan, Planner, Step};
use crate::{Method, PoseMeasurement, Verdict};

/// Refuses with a reason at the first pose.
#[derive(Clone, Debug)]
pub struct Refuse {
    method: Method,
    reason: String,
}

impl Refuse {
    /// A planner of `method` that fails at the first pose with `reason`.
    pub fn new(method: Method, reason: String) -> Self {
        Refuse { method, reason }
    }
}

impl Planner for Refuse {
    fn method(&self) -> Method {
        self.method
    }

    fn refusal(&self) -> Option<&str> {
        Some(&self.reason)
    }

    fn plan(&mut self, _poses: &[PoseMeasurement], _moves: usize) -> Plan {
        Plan {
            step: Step::Finish,
            estimate: None,
            verdict: Verdict::Failed {
                reason: format!("refused: {}", self.reason),
            },
        }
    }
}
