//! The console's two robots behind one vocabulary: what the console asks of a robot
//! ([`RobotRequest`]) and what comes back ([`RobotInput`]). The live client maps these to the
//! bridge's protocol; [`OfflineRobot`] is the very same robot rules as the bridge's (the
//! sans-IO hub, `headcal-hub`) driving the core's timed simulated head on the page's clock,
//! so the demo refuses what a real robot would refuse (a move while moving, a move past a
//! limit) and moves as one would.

use headcal_core::protocol::{
    ClientMessage, RobotDescription, ServerMessage, StatusState, StreamKind, Subscription,
};
use headcal_core::sim::SimConfig;
use headcal_core::{HeadTiming, Joints, Observation, TimedHead};
use headcal_hub::sim::{SimRobot, sim_description};
use headcal_hub::{HubConfig, SessionId};
use std::collections::VecDeque;

/// Something the console asks the robot to do.
#[derive(Clone, Debug, PartialEq)]
pub enum RobotRequest {
    Move {
        target: Joints,
    },
    Sample {
        count: usize,
    },
    /// Stop all motion now (also the big red button).
    Stop,
    ApplyZero {
        offsets: Joints,
    },
}

/// Something the robot (or the link to it) reports.
// `Connected` carries the robot's description, once per connection: boxing it would only
// add an allocation.
#[allow(clippy::large_enum_variant)]
#[derive(Clone, Debug, PartialEq)]
pub enum RobotInput {
    Connected {
        session: String,
        robot: Option<RobotDescription>,
        controller: bool,
    },
    Disconnected {
        reason: String,
    },
    MoveDone {
        encoders: Joints,
        reached: bool,
        /// The robot's clock at the move's end (the bridge's stamp; `None` from older ones).
        time: Option<f64>,
    },
    Samples {
        samples: Vec<Observation>,
        /// The robot's clock when each was taken (empty from older bridges).
        times: Vec<f64>,
    },
    /// One sample of the continuous IMU stream (the stillness check and the 3D view).
    Imu {
        time: f64,
        observation: Observation,
    },
    Encoders(Joints),
    /// Control was granted (true) or lost to another client (false).
    Role {
        controller: bool,
    },
    /// The bridge's broadcast state (`imu_stalled`, `watchdog`, `link_lost`, ...).
    Status {
        state: StatusState,
        message: String,
    },
    Stopped {
        encoders: Joints,
        reason: String,
        /// Whether the robot took the stop (`false`: the head's state is unknown).
        confirmed: bool,
    },
    ZeroApplied {
        offsets: Joints,
    },
    Error {
        message: String,
    },
}

/// The page's one session with its robot.
const SESSION: SessionId = 1;
/// The demo's joint speed (rad/s): faster than a real neck so the demo does not drag.
pub const OFFLINE_SPEED: f64 = 1.2;
/// The demo's settling after each move (seconds).
pub const OFFLINE_SETTLE_S: f64 = 0.15;
/// The demo IMU's rate, and the rate of the stream the page watches (Hz).
pub const OFFLINE_IMU_HZ: f64 = 100.0;
pub const OFFLINE_STREAM_HZ: f64 = 20.0;
/// The robot's clock advances with the page's, at most this much per call: a sleeping tab
/// pauses the robot with the page (the page is its only client, so it cannot fall silent
/// while the robot moves on).
pub const MAX_STEP_S: f64 = 0.5;

/// The simulated head behind the hub, on the page's clock.
pub struct OfflineRobot {
    robot: SimRobot,
    /// The robot's clock (seconds) and the page time it was last set from.
    clock: f64,
    last_page: Option<f64>,
    next_id: u64,
    out: VecDeque<RobotInput>,
}

impl OfflineRobot {
    pub fn new(config: SimConfig) -> Self {
        let description = sim_description(
            "simulated head (offline demo)",
            &config,
            Joints::splat(OFFLINE_SPEED),
            OFFLINE_IMU_HZ,
        );
        let timing = HeadTiming {
            settle: OFFLINE_SETTLE_S,
            imu_rate_hz: OFFLINE_IMU_HZ,
        };
        let head = TimedHead::new(config, timing);
        let mut robot = SimRobot::new(HubConfig::new(), description, head);
        robot.join(0.0, SESSION, "headcal-web (offline)", true);
        robot.handle(
            0.0,
            SESSION,
            ClientMessage::Subscribe {
                id: 0,
                streams: vec![Subscription {
                    stream: StreamKind::Imu,
                    rate_hz: OFFLINE_STREAM_HZ,
                }],
            },
        );
        // The hello, the grant and the ack: the console knows it is connected and in control.
        while robot.poll_outgoing().is_some() {}
        OfflineRobot {
            robot,
            clock: 0.0,
            last_page: None,
            next_id: 1,
            out: VecDeque::new(),
        }
    }

    pub fn config(&self) -> &SimConfig {
        self.robot.head().config()
    }

    pub fn true_offsets(&self) -> Joints {
        self.robot.head().true_offsets()
    }

    pub fn is_moving(&self) -> bool {
        self.robot.head().is_moving()
    }

    /// What the encoders read now, mid-move included (in the applied zero's frame).
    pub fn encoders(&self, _now: f64) -> Joints {
        self.robot.head().encoders() + self.robot.hub().zero()
    }

    /// The robot's clock for page time `now`.
    fn clock_at(&mut self, now: f64) -> f64 {
        if let Some(last) = self.last_page {
            let dt = now - last;
            if dt.is_finite() && dt > 0.0 {
                self.clock += dt.min(MAX_STEP_S);
            }
        }
        if now.is_finite() {
            self.last_page = Some(now);
        }
        self.clock
    }

    pub fn handle(&mut self, now: f64, request: RobotRequest) {
        let t = self.clock_at(now);
        let id = self.next_id;
        self.next_id += 1;
        let message = match request {
            RobotRequest::Move { target } => ClientMessage::Move { id, target },
            RobotRequest::Sample { count } => ClientMessage::Sample { id, count },
            RobotRequest::Stop => ClientMessage::Stop { id },
            RobotRequest::ApplyZero { offsets } => ClientMessage::ApplyZero { id, offsets },
        };
        self.robot.handle(t, SESSION, message);
        self.collect();
    }

    /// Advances to `now`; returns what the robot reports.
    pub fn tick(&mut self, now: f64) -> Vec<RobotInput> {
        let t = self.clock_at(now);
        self.robot.advance(t);
        self.robot.hub_mut().heard(t, SESSION);
        self.collect();
        self.out.drain(..).collect()
    }

    /// The hub's messages to the page, as the console's inputs.
    fn collect(&mut self) {
        while let Some(t) = self.robot.poll_outgoing() {
            if let Some(input) = offline_input(t.message) {
                self.out.push_back(input);
            }
        }
        // The page is the only client: nothing to record, its log says what matters.
        let hub = self.robot.hub_mut();
        while hub.poll_record().is_some() {}
        while hub.poll_log().is_some() {}
    }
}

/// What a message from the hub means to the offline console; `None` for what only a
/// bridge's other clients need (acks, pongs, the lease) or the reply already said.
fn offline_input(message: ServerMessage) -> Option<RobotInput> {
    let message = match robot_news(message) {
        News::Robot(input) => return Some(input),
        News::Other(other) => other,
    };
    Some(match message {
        ServerMessage::Status {
            state: StatusState::ControlTaken | StatusState::ControlFree | StatusState::ZeroApplied,
            ..
        } => return None,
        ServerMessage::Status { state, message } => RobotInput::Status { state, message },
        ServerMessage::Error { message, .. } => RobotInput::Error { message },
        ServerMessage::Hello { .. }
        | ServerMessage::Role { .. }
        | ServerMessage::Ack { .. }
        | ServerMessage::Pong { .. } => return None,
        // The robot's news, read by `robot_news` above.
        ServerMessage::MoveDone { .. }
        | ServerMessage::Samples { .. }
        | ServerMessage::Stopped { .. }
        | ServerMessage::ZeroApplied { .. }
        | ServerMessage::Imu { .. }
        | ServerMessage::Encoders { .. }
        | ServerMessage::Motion { .. } => return None,
    })
}

/// A server message sorted by [`robot_news`].
// Sorted and consumed at once, never stored: its size is a message's.
#[allow(clippy::large_enum_variant)]
pub(crate) enum News {
    /// The robot's own news, as the console reads it.
    Robot(RobotInput),
    /// Anything else, handed back for the link to read its own way.
    Other(ServerMessage),
}

/// What the robot's own news means to the console, read the same live and offline: a
/// move's end, samples, a stop, the zero applied, the IMU and encoder streams.
pub(crate) fn robot_news(message: ServerMessage) -> News {
    News::Robot(match message {
        ServerMessage::MoveDone {
            encoders,
            reached,
            time,
            ..
        } => RobotInput::MoveDone {
            encoders,
            reached,
            time,
        },
        ServerMessage::Samples { samples, times, .. } => RobotInput::Samples { samples, times },
        ServerMessage::Stopped {
            encoders,
            reason,
            stop_confirmed,
            ..
        } => RobotInput::Stopped {
            encoders,
            reason,
            confirmed: stop_confirmed,
        },
        ServerMessage::ZeroApplied { offsets, .. } => RobotInput::ZeroApplied { offsets },
        ServerMessage::Imu { time, observation } => RobotInput::Imu { time, observation },
        ServerMessage::Encoders { encoders, .. } | ServerMessage::Motion { encoders, .. } => {
            RobotInput::Encoders(encoders)
        }
        other => return News::Other(other),
    })
}

#[cfg(test)]
mod tests {
    use super::*;

    fn moved(inputs: &[RobotInput]) -> bool {
        inputs
            .iter()
            .any(|i| matches!(i, RobotInput::MoveDone { .. }))
    }

    #[test]
    fn a_move_takes_time_then_reports_done() {
        let mut r = OfflineRobot::new(SimConfig::default());
        r.tick(0.0);
        r.handle(
            0.0,
            RobotRequest::Move {
                target: Joints::new(0.6, 0.0, 0.0),
            },
        );
        assert!(!moved(&r.tick(0.1)));
        r.tick(0.3);
        let mid = r.encoders(0.3).tilt;
        assert!(mid > 0.0 && mid < 0.6, "{mid}");
        // 0.6 rad at 1.2 rad/s, then 0.15 s of settling.
        assert!(!moved(&r.tick(0.6)));
        assert!(moved(&r.tick(0.7)));
        r.handle(0.7, RobotRequest::Sample { count: 5 });
        let s = r.tick(0.8);
        assert!(
            s.iter()
                .any(|i| matches!(i, RobotInput::Samples { samples, times } if samples.len() == 5 && times.len() == 5))
        );
    }

    #[test]
    fn a_move_while_moving_is_refused_as_the_bridge_refuses_it() {
        let mut r = OfflineRobot::new(SimConfig::default());
        r.tick(0.0);
        let target = Joints::new(0.6, 0.0, 0.0);
        r.handle(0.0, RobotRequest::Move { target });
        r.handle(
            0.2,
            RobotRequest::Move {
                target: Joints::ZERO,
            },
        );
        r.handle(0.2, RobotRequest::Sample { count: 5 });
        let errors: Vec<String> = r
            .tick(0.25)
            .into_iter()
            .filter_map(|i| match i {
                RobotInput::Error { message } => Some(message),
                _ => None,
            })
            .collect();
        assert_eq!(errors.len(), 2, "{errors:?}");
        assert!(
            errors[0].contains("moving") && errors[1].contains("rest"),
            "{errors:?}"
        );
        let m = r.tick(2.0);
        assert!(
            m.iter()
                .any(|i| matches!(i, RobotInput::MoveDone { encoders, reached: true, time: Some(_) } if (encoders.tilt - 0.6).abs() < 1e-9))
        );
        r.handle(
            2.0,
            RobotRequest::Move {
                target: Joints::new(5.0, 0.0, 0.0),
            },
        );
        assert!(r.tick(2.1).iter().any(
            |i| matches!(i, RobotInput::Error { message } if message.contains("move refused"))
        ));
    }

    #[test]
    fn the_imu_stream_keeps_its_rate_at_a_slow_frame_rate() {
        let mut r = OfflineRobot::new(SimConfig::default());
        let times = |inputs: Vec<RobotInput>| -> Vec<f64> {
            inputs
                .iter()
                .filter_map(|i| match i {
                    RobotInput::Imu { time, .. } => Some(*time),
                    _ => None,
                })
                .collect()
        };
        r.tick(0.0);
        r.tick(0.4);
        // Frames 0.4 s apart: each brings the 8 samples of its 0.4 s at 20 Hz, in order.
        let mut all = Vec::new();
        for k in 2..=6 {
            let got = times(r.tick(0.4 * k as f64));
            assert_eq!(got.len(), 8, "frame {k}: {got:?}");
            all.extend(got);
        }
        assert!(all.windows(2).all(|w| (w[1] - w[0] - 0.05).abs() < 1e-9));
        // A tab asleep for a minute: the robot slept with it, and no flood comes.
        assert_eq!(times(r.tick(62.0)).len(), 10);
        assert!(r.clock < 3.0, "the robot's clock: {}", r.clock);
    }

    #[test]
    fn stop_freezes_mid_move() {
        let mut r = OfflineRobot::new(SimConfig::default());
        r.tick(0.0);
        r.handle(
            0.0,
            RobotRequest::Move {
                target: Joints::new(0.6, 0.0, 0.0),
            },
        );
        r.tick(0.2);
        r.handle(0.2, RobotRequest::Stop);
        let stopped = r.tick(0.2);
        assert!(
            stopped
                .iter()
                .any(|i| matches!(i, RobotInput::Stopped { .. }))
        );
        r.tick(0.5);
        let here = r.encoders(0.5);
        assert!(!r.is_moving());
        assert!((here.tilt - 0.24).abs() < 1e-3, "{here}");
        r.tick(5.0);
        assert_eq!(r.encoders(5.0), here);
    }
}
