//! One driver for a calibration over a link to a robot, sans-IO: what to ask the robot next
//! and what its replies mean, with the robot's own clock. `headcal calibrate --connect`, the
//! console and the virtual-time driver ([`drive`](super::drive)) all run a calibration
//! through a [`LinkDriver`]; each only carries the requests and replies.
//!
//! The calibration's clock is the robot's: the time stamps on its replies (the bridge's
//! robot time, which a recording keeps as each line's `t`), never the driver's own, so a
//! replayed recording sees the times the live run saw. The driver's clock (`now`) is used
//! only for timeouts, shifted onto the robot's by the last reply.

use super::{Calibration, Command, Event};
use crate::protocol::ErrorCode;
use crate::{Joints, Observation};
use std::collections::VecDeque;

/// How many times in a row a `sample` refused because the IMU stalled is asked again before
/// the run is given up.
pub const STALLED_RETRIES: usize = 3;

/// What the driver asks the robot (the protocol's `move`, `sample` and `stop`; the link adds
/// the ids).
#[derive(Clone, Debug, PartialEq)]
pub enum LinkRequest {
    /// Move to this encoder displacement (radians) and answer when at rest.
    Move {
        /// The target (inside the configured limits).
        target: Joints,
    },
    /// Take this many IMU samples at rest (at most the link's `max_samples`).
    Sample {
        /// How many.
        count: usize,
    },
    /// Stop all motion now.
    Stop,
}

/// What the robot answered to the request in flight.
#[derive(Clone, Debug, PartialEq)]
pub enum LinkReply {
    /// The move ended at `encoders`, at `time` on the robot's clock (seconds).
    MoveDone {
        /// The robot's clock when the move ended.
        time: f64,
        /// The encoders at rest.
        encoders: Joints,
    },
    /// Samples for the `sample` in flight, each with the robot's clock when it was taken
    /// (all of them at once, or some at a time).
    Samples(Vec<(f64, Observation)>),
    /// A gyroscope sample (rad/s, sensor frame) at `time`, for the stillness gate.
    Gyro {
        /// The robot's clock when it was taken.
        time: f64,
        /// The rate.
        rate: [f64; 3],
    },
    /// The robot refused the request in flight.
    Refused {
        /// The protocol's error code.
        code: ErrorCode,
        /// Its words.
        message: String,
    },
}

/// Why a run over a link was given up before its method finished (the run is aborted and
/// its stop sent).
#[derive(Clone, Debug, PartialEq, thiserror::Error)]
pub enum LinkStop {
    /// The robot refused a move.
    #[error("the robot refused a move: {code:?}: {message}")]
    MoveRefused {
        /// The protocol's error code.
        code: ErrorCode,
        /// Its words.
        message: String,
    },
    /// The robot refused a `sample` (an IMU stall after [`STALLED_RETRIES`] retries, a
    /// lost link).
    #[error("the robot refused to sample: {code:?}: {message}")]
    SampleRefused {
        /// The protocol's error code.
        code: ErrorCode,
        /// Its words.
        message: String,
    },
    /// The calibration was not finished yet asked for nothing (a bug in the procedure).
    #[error("the procedure asked for nothing")]
    NothingAsked,
}

/// What the driver waits for.
#[derive(Clone, Copy, Debug, PartialEq)]
enum Waiting {
    Move,
    /// Samples still due for the `sample` in flight.
    Samples(usize),
}

/// The link side of a calibration run (see the [module docs](self)): it holds what is in
/// flight, never the calibration itself, which its owner passes to each call.
#[derive(Clone, Debug)]
pub struct LinkDriver {
    max_samples: usize,
    /// Samples of the calibration's last [`Command::Sample`] not asked of the robot yet.
    left: usize,
    waiting: Option<Waiting>,
    stalls: usize,
    /// The robot's clock minus the driver's, at the last reply.
    offset: f64,
    events: VecDeque<Event>,
    stopped: Option<LinkStop>,
}

impl LinkDriver {
    /// A driver for a link that takes at most `max_samples` per `sample` (the session's
    /// limit; at least 1).
    pub fn new(max_samples: usize) -> Self {
        LinkDriver {
            max_samples: max_samples.max(1),
            left: 0,
            waiting: None,
            stalls: 0,
            offset: 0.0,
            events: VecDeque::new(),
            stopped: None,
        }
    }

    /// The next request to send, if any: none while one is in flight (a stop is never held
    /// back by one: the calibration queues it first), nor once the run is finished.
    #[must_use = "a request the driver drops never reaches the robot (a dropped Stop leaves the head moving)"]
    pub fn poll_request(&mut self, cal: &mut Calibration) -> Option<LinkRequest> {
        if self.waiting.is_some() {
            // A stop the calibration owes goes out at once, whatever is in flight.
            if cal.has_ended() {
                return self.poll_stop(cal);
            }
            return None;
        }
        if self.left > 0 && !cal.has_ended() {
            return Some(self.ask_samples());
        }
        self.left = 0;
        loop {
            match cal.poll_command() {
                Some(Command::MoveTo { target }) => {
                    self.waiting = Some(Waiting::Move);
                    return Some(LinkRequest::Move { target });
                }
                Some(Command::Sample { count }) => {
                    self.left = count;
                    return Some(self.ask_samples());
                }
                Some(Command::Stop) => return Some(LinkRequest::Stop),
                None if cal.is_finished() => return None,
                None => {
                    // Not finished and nothing asked: cannot happen with the core's planners.
                    self.give_up(cal, LinkStop::NothingAsked);
                }
            }
        }
    }

    fn poll_stop(&mut self, cal: &mut Calibration) -> Option<LinkRequest> {
        while let Some(c) = cal.poll_command() {
            if c == Command::Stop {
                return Some(LinkRequest::Stop);
            }
        }
        None
    }

    fn ask_samples(&mut self) -> LinkRequest {
        let count = self.left.min(self.max_samples);
        self.left -= count;
        self.waiting = Some(Waiting::Samples(count));
        LinkRequest::Sample { count }
    }

    /// Aborts the run for `why` (its stop is the next request).
    fn give_up(&mut self, cal: &mut Calibration, why: LinkStop) {
        self.stopped.get_or_insert(why);
        self.left = 0;
        cal.abort();
    }

    /// Aborts the run from outside (an operator's stop, a link that failed): the next
    /// request is its stop.
    pub fn abort(&mut self, cal: &mut Calibration) {
        self.left = 0;
        cal.abort();
    }

    /// Whether a request is in flight.
    pub fn is_waiting(&self) -> bool {
        self.waiting.is_some()
    }

    /// Whether the run waits for a move to end.
    pub fn is_moving(&self) -> bool {
        self.waiting == Some(Waiting::Move)
    }

    /// What the robot answered, at `now` on the driver's clock. Replies to nothing in flight
    /// (a late one) change nothing and return `false`.
    pub fn handle_reply(&mut self, cal: &mut Calibration, now: f64, reply: LinkReply) -> bool {
        match (reply, self.waiting) {
            (LinkReply::MoveDone { time, encoders }, Some(Waiting::Move)) => {
                self.waiting = None;
                self.offset = time - now;
                // A refusal is the core's: it has said why and ended the run.
                let _ = cal.handle_motion_done(time, encoders);
            }
            (LinkReply::Samples(samples), Some(Waiting::Samples(due))) => {
                self.stalls = 0;
                let got = samples.len().min(due);
                self.waiting = (due > got).then_some(Waiting::Samples(due - got));
                if let Some((t, _)) = samples.last() {
                    self.offset = t - now;
                }
                for (t, obs) in samples.into_iter().take(got) {
                    if cal.has_ended() {
                        break;
                    }
                    // A refused sample is the core's to ask again (it said so once).
                    let _ = cal.handle_observation(t, obs);
                }
            }
            (LinkReply::Gyro { time, rate }, Some(Waiting::Samples(_))) => {
                cal.handle_gyro(time, rate)
            }
            (LinkReply::Refused { code, message }, Some(waiting)) => {
                self.waiting = None;
                match waiting {
                    Waiting::Samples(due)
                        if code == ErrorCode::ImuStalled && self.stalls < STALLED_RETRIES =>
                    {
                        self.stalls += 1;
                        self.left += due;
                        self.events.push_back(Event::Warning {
                            message: format!("{message}; asking again"),
                        });
                    }
                    Waiting::Move => {
                        self.events.push_back(Event::Warning {
                            message: format!("move refused ({code:?}): {message}; aborting"),
                        });
                        self.give_up(cal, LinkStop::MoveRefused { code, message });
                    }
                    Waiting::Samples(_) => {
                        self.events.push_back(Event::Warning {
                            message: format!("sample refused ({code:?}): {message}; aborting"),
                        });
                        self.give_up(cal, LinkStop::SampleRefused { code, message });
                    }
                }
            }
            _ => return false,
        }
        true
    }

    /// The robot's clock at `now` on the driver's: the last reply's stamp, run on.
    pub fn robot_time(&self, now: f64) -> f64 {
        now + self.offset
    }

    /// When to call [`LinkDriver::handle_timeout`] next (the driver's clock), if at all.
    pub fn poll_timeout(&self, cal: &Calibration) -> Option<f64> {
        cal.poll_timeout().map(|t| t - self.offset)
    }

    /// Lets the calibration see a stall at `now` (the driver's clock).
    pub fn handle_timeout(&mut self, cal: &mut Calibration, now: f64) {
        cal.handle_timeout(self.robot_time(now));
    }

    /// The next event to show: the driver's own (a refusal, a retry), then the
    /// calibration's.
    pub fn poll_event(&mut self, cal: &mut Calibration) -> Option<Event> {
        self.events.pop_front().or_else(|| cal.poll_event())
    }

    /// Why the run was given up, if the driver gave it up.
    pub fn stopped(&self) -> Option<&LinkStop> {
        self.stopped.as_ref()
    }
}
