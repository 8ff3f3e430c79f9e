//! What the live link tells the app and asks of it ([`crate::live::LiveSession`]): the
//! connection's state, the STOPs pressed here, when this page last spoke, and a control lease
//! the bridge ended.

use super::{App, Connection, Level};

impl App {
    /// The link's state (the live session, or the shell for the offline robot).
    pub fn set_connection(&mut self, connection: Connection) {
        self.connection = connection;
    }

    /// Whether the STOP being carried now was pressed on this page (the link matches the
    /// bridge's answer to those, not to the stops a run or a halt sends itself): counts it.
    pub fn take_pressed_stop(&mut self) -> bool {
        if self.stops_pressed > 0 {
            self.stops_pressed -= 1;
            true
        } else {
            false
        }
    }

    /// The link sent the bridge something at `now` (page time).
    pub fn record_sent(&mut self, now: f64) {
        self.last_sent = Some(now);
    }

    /// The bridge took control from this page (its lease ended: it heard nothing for that
    /// long): the page observes, a run ends with `why`, and nothing moves until the
    /// technician presses Request control.
    pub fn on_control_lost(&mut self, now: f64, why: String) {
        if let Connection::Connected { session, .. } = &self.connection {
            self.connection = Connection::Connected {
                session: session.clone(),
                controller: false,
            };
        }
        if self.is_busy() {
            // Said by it, and the run's stated end.
            self.fail_run(now, why);
        } else {
            self.say(now, Level::Error, why);
        }
    }
}
