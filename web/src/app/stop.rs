//! What the STOP button can do from this page, said beside it: a STOP that could not be
//! sent (no robot, no bridge) or that the bridge refused is shown loudly there, never only
//! in the log, and a link lost mid-run says that nothing stops the head now.

use super::{App, Connection, Level, Mode, StopAnswer};
use crate::robot::RobotRequest;

/// The advice when this page cannot stop the head.
pub const USE_THE_E_STOP: &str = "use the robot's e-stop";

/// The words for a lost bridge: a dead bridge stops nothing.
pub fn bridge_unreachable() -> String {
    format!("bridge unreachable: the head may still be moving; {USE_THE_E_STOP}")
}

/// The note beside the STOP button.
#[derive(Clone, Debug, PartialEq, Eq)]
pub struct StopNote {
    /// What it says (empty: nothing to say).
    pub text: String,
    /// Shown loudly (red): STOP did not, or cannot, reach the robot.
    pub loud: bool,
}

impl StopNote {
    fn quiet(text: &str) -> Self {
        StopNote {
            text: text.into(),
            loud: false,
        }
    }

    fn loud(text: String) -> Self {
        StopNote { text, loud: true }
    }
}

impl App {
    /// Why a STOP pressed now cannot reach any robot, if it cannot: no robot connected
    /// (the offline demo without its simulated head), or no link to the bridge.
    pub fn stop_unreachable(&self) -> Option<String> {
        if self.connection.is_connected() {
            return None;
        }
        Some(match (self.mode, &self.connection) {
            (Mode::Offline, _) => format!(
                "no robot is connected to this page, so it stops nothing; {USE_THE_E_STOP} (or the console that controls the robot)"
            ),
            (Mode::Live, Connection::Reconnecting { .. } | Connection::Failed { .. }) => {
                bridge_unreachable()
            }
            (Mode::Live, _) => format!(
                "this page is not connected to the bridge, so it stops nothing; {USE_THE_E_STOP}"
            ),
        })
    }

    /// A request the link could not send (`why`: the link's words). A STOP that was not sent
    /// is this page's loudest news: it is shown beside the button.
    pub fn not_sent(&mut self, now: f64, request: &RobotRequest, why: &str) {
        if *request == RobotRequest::Stop {
            // The advice once: the reasons from stop_unreachable already end with it.
            let text = if why.contains(USE_THE_E_STOP) {
                why.to_string()
            } else {
                format!("{why}; {USE_THE_E_STOP}")
            };
            self.say(now, Level::Error, format!("STOP NOT SENT: {text}"));
            self.stop_answer = Some(StopAnswer::NotSent(text));
        } else {
            self.say(now, Level::Error, format!("not sent ({why}): {request:?}"));
        }
    }

    /// The note beside the STOP button; `watching` when the live link only watches.
    pub fn stop_note(&self, watching: bool) -> StopNote {
        let observer = matches!(
            self.connection,
            Connection::Connected {
                controller: false,
                ..
            }
        );
        match &self.stop_answer {
            Some(StopAnswer::NotSent(why)) => {
                return StopNote::loud(format!("STOP NOT SENT: {why}"));
            }
            _ if self.mode == Mode::Live
                && matches!(
                    self.connection,
                    Connection::Reconnecting { .. } | Connection::Failed { .. }
                ) =>
            {
                // An answer from before the link was lost says nothing of the head now.
                return StopNote::loud(bridge_unreachable());
            }
            Some(StopAnswer::Refused(_)) => {
                return StopNote::loud(
                    "STOP REFUSED: this page only observes; Request control, or stop from the controlling console".into(),
                );
            }
            Some(StopAnswer::Unconfirmed(_)) => {
                return StopNote::loud(
                    "STOP NOT CONFIRMED: the robot did not take it; the head may still move; use the robot's e-stop".into(),
                );
            }
            Some(StopAnswer::Stopped) => return StopNote::quiet("STOP: head stopped"),
            None => {}
        }
        match (observer, watching) {
            (true, true) => StopNote::quiet("watching only: STOP asks the bridge to stop the head"),
            (true, false) => StopNote::quiet("observing: STOP asks the bridge to stop the head"),
            _ => StopNote::quiet(""),
        }
    }
}
