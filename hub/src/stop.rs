//! Stops, and what the hub says of them: a stop goes to the link at once, and its `stopped`
//! answer says what is true: confirmed when the link took it, not confirmed when the link is
//! lost (answered at once; the stop is still handed to the link, and a confirmation told if
//! it reaches the robot) or did not answer within [`STOP_CONFIRM_S`]. A link that
//! comes back is stopped first and watched ([`Recovery`]) before the head is called at rest.

use crate::record::RecordEvent;
use crate::{
    Delivery, Hub, LinkCommand, REST_CHECK_S, REST_STILL_RAD, Recovery, STOP_CONFIRM_S, SessionId,
    StopNotice, StopWaiter, Transmit,
};
use headcal_core::Joints;
use headcal_core::protocol::{ServerMessage, StatusState};

impl Hub {
    /// Stops the head and tells everyone; `by` is the `stop` request's sender and id.
    pub(crate) fn stop_head(&mut self, by: Option<(SessionId, u64)>, reason: String) {
        self.stop_head_by(by, reason, None);
    }

    /// [`Hub::stop_head`], recording who stopped it when it was not the controller.
    pub(crate) fn stop_head_by(
        &mut self,
        by: Option<(SessionId, u64)>,
        reason: String,
        who: Option<String>,
    ) {
        if let Some(m) = self.motion.as_mut() {
            m.stopped = true;
        }
        let notice = StopNotice {
            by,
            reason,
            who,
            sent: self.now,
        };
        match (&self.link.lost, &self.link.recovery) {
            (Some(why), None) => {
                // Nothing is known to reach the robot: say so, now. The stop is still handed
                // to the link, which may reach the board on a fresh connection (YARP's
                // opens one for a stop), and a confirmation is told if it comes.
                let note = format!(
                    "NOT confirmed: the robot link is lost ({why}); the stop is still tried \
                     on a fresh connection; the head's state is unknown"
                );
                let sent = notice.sent;
                self.answer_stop(notice, false, Some(note));
                self.link_commands.push_back(LinkCommand::Stop);
                self.stops.push_back(StopWaiter::WhileLost(sent));
            }
            _ => {
                self.link_commands.push_back(LinkCommand::Stop);
                self.stops.push_back(StopWaiter::Answer(notice));
            }
        }
    }

    /// The shutdown's stop, which nobody waits for.
    pub(crate) fn stop_quietly(&mut self) {
        if self.link.lost.is_none() || self.link.recovery.is_some() {
            self.link_commands.push_back(LinkCommand::Stop);
            self.stops.push_back(StopWaiter::Quiet);
        }
    }

    /// The `stopped` message to the stop's sender (with its id) and to everyone else, and
    /// its line in the recording; `note` is added to the reason.
    fn answer_stop(&mut self, n: StopNotice, confirmed: bool, note: Option<String>) {
        let reason = match note {
            Some(note) => format!("{}; {note}", n.reason),
            None => n.reason,
        };
        let encoders = self.encoders();
        self.record(RecordEvent::Stopped {
            id: n.by.map(|(_, id)| id),
            encoders,
            reason: reason.clone(),
            by: n.who,
            confirmed,
        });
        if !confirmed {
            self.say(format!("stop not confirmed: {reason}"));
        }
        // The request's id goes only to the client that sent it: another client's ids are
        // its own.
        let sender = n.by.map(|(s, _)| s);
        if let Some((s, id)) = n.by {
            self.send(
                s,
                ServerMessage::Stopped {
                    id: Some(id),
                    encoders,
                    reason: reason.clone(),
                    stop_confirmed: confirmed,
                },
            );
        }
        let others: Vec<SessionId> = self
            .clients
            .keys()
            .copied()
            .filter(|c| Some(*c) != sender)
            .collect();
        if !others.is_empty() {
            self.transmits.push_back(Transmit {
                to: others,
                message: ServerMessage::Stopped {
                    id: None,
                    encoders,
                    reason,
                    stop_confirmed: confirmed,
                },
                delivery: Delivery::Reply,
            });
        }
    }

    /// The link took the oldest stop sent to it.
    pub(crate) fn on_stopped(&mut self) {
        match self.stops.pop_front() {
            Some(StopWaiter::Answer(n)) => self.answer_stop(n, true, None),
            Some(StopWaiter::Late(sent)) => {
                let after = (self.now - sent) / self.config.scale();
                let n = StopNotice {
                    by: None,
                    reason: format!("the robot confirmed the stop late, after {after:.2} s"),
                    who: None,
                    sent,
                };
                self.answer_stop(n, true, None);
            }
            Some(StopWaiter::WhileLost(sent)) => {
                let after = (self.now - sent) / self.config.scale();
                let n = StopNotice {
                    by: None,
                    reason: format!(
                        "the stop reached the robot on a fresh connection after {after:.2} s, \
                         though the robot link is lost"
                    ),
                    who: None,
                    sent,
                };
                self.answer_stop(n, true, None);
            }
            Some(StopWaiter::Recovery) => {
                if let Some(r) = self.link.recovery.as_mut() {
                    r.stopped = true;
                    // Still from now on counts: before the stop, the head may have moved.
                    r.since = r.since.max(self.now);
                }
            }
            Some(StopWaiter::Quiet) | None => {}
        }
    }

    /// The oldest stop sent to the link could not be carried out: its waiter is answered,
    /// not confirmed (the link's loss follows, [`Hub::stops_failed`]).
    pub(crate) fn on_stop_failed(&mut self, why: &str) {
        if let Some(StopWaiter::Answer(n)) = self.stops.pop_front() {
            let note =
                format!("NOT confirmed: the stop failed ({why}); the head's state is unknown");
            self.answer_stop(n, false, Some(note));
        }
    }

    /// The link failed: every stop waiting for it is answered now, not confirmed. Each
    /// stays in line for its own answer (the link answers its commands in order, so a
    /// stop sent after a failing poll is still carried out), then told as a confirmation.
    pub(crate) fn stops_failed(&mut self, why: &str) {
        let mut due = Vec::new();
        for w in self.stops.iter_mut() {
            if let StopWaiter::Answer(n) = w {
                let sent = n.sent;
                if let StopWaiter::Answer(n) = std::mem::replace(w, StopWaiter::Late(sent)) {
                    due.push(n);
                }
            }
        }
        for n in due {
            let note = format!(
                "NOT confirmed: the robot link failed ({why}); the head's state is unknown"
            );
            self.answer_stop(n, false, Some(note));
        }
    }

    /// When the oldest unanswered stop is answered unconfirmed.
    pub(crate) fn stop_deadline(&self) -> Option<f64> {
        self.stops.iter().find_map(|w| match w {
            StopWaiter::Answer(n) => Some(n.sent + STOP_CONFIRM_S * self.config.scale()),
            _ => None,
        })
    }

    /// Answers, unconfirmed, the stops the link has not confirmed by their deadline (they
    /// stay in line for the link's answer, which is then told as a late confirmation).
    pub(crate) fn expire_stops(&mut self) {
        let limit = STOP_CONFIRM_S * self.config.scale();
        let mut due = Vec::new();
        for w in self.stops.iter_mut() {
            if let StopWaiter::Answer(n) = w
                && self.now >= n.sent + limit
            {
                let sent = n.sent;
                if let StopWaiter::Answer(n) = std::mem::replace(w, StopWaiter::Late(sent)) {
                    due.push(n);
                }
            }
        }
        for n in due {
            let note = format!(
                "NOT confirmed: the robot has not answered the stop within {:.0} ms; the \
                 head's state is unknown",
                STOP_CONFIRM_S * 1000.0
            );
            self.answer_stop(n, false, Some(note));
        }
    }

    /// A lost link answers a poll again: it is sent a stop before anything else, and
    /// watched until the head is known to be at rest.
    pub(crate) fn begin_recovery(&mut self, encoders: Joints) {
        self.say("robot link answers again: stopping the head and checking it is still".into());
        self.link.recovery = Some(Recovery {
            stopped: false,
            anchor: encoders,
            since: self.now,
        });
        self.link_commands.push_back(LinkCommand::Stop);
        self.stops.push_back(StopWaiter::Recovery);
    }

    /// A poll of a link being checked: the head is at rest once its stop was confirmed and
    /// the encoders have been still for [`REST_CHECK_S`]; then the link is back.
    pub(crate) fn check_recovery(&mut self, encoders: Joints, moving: bool) {
        let tolerance = REST_STILL_RAD + self.raw.encoder_resolution.max(0.0);
        let now = self.now;
        let Some(r) = self.link.recovery.as_mut() else {
            return;
        };
        if moving || (encoders - r.anchor).max_abs() > tolerance {
            r.anchor = encoders;
            r.since = now;
            return;
        }
        if !(r.stopped && now >= r.since + REST_CHECK_S) {
            return;
        }
        self.link.recovery = None;
        self.link.lost = None;
        self.imu.last = self.now;
        self.status(
            StatusState::LinkOk,
            format!(
                "the robot link is back; the head was stopped and has been still for \
                 {REST_CHECK_S} s"
            ),
        );
        self.say("robot link is back; the head is at rest".into());
    }
}
