//! [`YarpLink`]: the iCub's head IMU and neck motors over YARP, as a robot link (the
//! bridge's `HeadLink` is implemented over it).
//!
//! Time is the caller's: every rule reads the `now` given to [`YarpLink::poll`] (moves,
//! staleness, reconnects), so the link runs the same on the bridge's clock and on a test's
//! virtual one. The only clock read is how long ago the reader threads received each
//! message, to place it on the caller's clock.
//!
//! Safety rules, in the order they are checked:
//! - A move outside the configured limits is refused before anything is sent; speeds are
//!   capped at the configured speed limit.
//! - Nothing is commanded from a stale idea of the head: a move needs a healthy link and an
//!   encoder reading younger than the stream timeout.
//! - A move is over when the board says so or the encoders settle at the target, as the
//!   configuration's `move_done` allows ([`super::motion`]).
//! - Any failure (a port that vanishes, a reply that is late or never comes, a stream that
//!   falls silent, malformed data, a move that does not finish in time) stops the head — on
//!   a fresh connection if the old one is in doubt — and makes the link *faulted*: every
//!   call then returns the error until a reconnect succeeds, and a reconnect never resumes
//!   a move. Why a reconnect fails is said once per change of reason.
//! - A refusal by the robot (`[fail]`, `[nak]`, a non-ok status, or a call answered by the
//!   carrier's ack alone, which the board could not read) stops the head and is returned;
//!   the link stays up.

use super::board::Stopped;
use super::board_v3::numbers;
use super::bottle::{Generation, Value};
use super::config::{HeadSpec, YarpConfig};
use super::error::{LinkError, YarpError};
use super::eyes::{EyeMotion, EyeMoveState, EyesSpec};
use super::imu;
use super::motion::{IDLE_WINDOW_S, IdleWatch, MotionTracker, MoveDoneRule, MoveEnd};
use super::notice::{NoticeSink, Notices};
use super::session::{Ports, Session};
use super::stream::StreamEvent;
use headcal_core::protocol::RobotDescription;
use headcal_core::{ImuKind, ImuReading, Joints, Observation};
use std::time::{Duration, Instant};

/// The iCub's head over YARP: connects through the name server, streams the encoders and
/// the IMU, and moves the neck under the safety rules above. Driven from one thread:
/// [`YarpLink::poll`] with the caller's time, then the other calls.
pub struct YarpLink {
    config: YarpConfig,
    spec: HeadSpec,
    generation: Generation,
    session: Option<Session>,
    encoders: Joints,
    /// When the encoders were last read from the stream (caller's clock): a move needs a
    /// fresh reading. `None` until the first reading of a session.
    encoders_at: Option<f64>,
    samples: Vec<(f64, Observation)>,
    motion: MotionTracker,
    /// The head moving while no move is commanded.
    idle: IdleWatch,
    fault: Option<LinkError>,
    /// The latest `now` given to `poll`; `None` before the first poll.
    now: Option<f64>,
    /// When the next reconnect may be tried.
    reconnect_at: f64,
    /// Seconds between reconnect attempts; doubles after each failed one (to 10x), so a
    /// robot that is off does not keep the robot thread in connect timeouts.
    reconnect_wait: f64,
    /// Counts connections, so each gets its own sender name.
    connections: u64,
    notices: Notices,
    /// The eyes' axes, limits and speeds; `None`: the eyes are never moved.
    eyes: Option<EyesSpec>,
    /// The eyes' encoders (degrees, tilt, version, vergence) and when they were read.
    eye_encoders: Option<(f64, [f64; 3])>,
    eye_motion: EyeMotion,
    /// This link has moved the eyes in this session: its stops name them too.
    eyes_commanded: bool,
}

impl YarpLink {
    /// Connects to the robot: finds its ports through the name server, detects the YARP
    /// generation (unless configured), opens the control board and both streams, and reads
    /// the encoders once. A robot that is not there is a clear [`LinkError::Disconnected`].
    pub fn connect(config: YarpConfig, spec: HeadSpec) -> Result<YarpLink, LinkError> {
        config.validate()?;
        spec.validate()?;
        let motion = MotionTracker::new(config.completion(spec.settle_s));
        let idle = IdleWatch::new(&config.completion(spec.settle_s));
        let mut link = YarpLink {
            generation: config.generation.unwrap_or(Generation::V3),
            config,
            spec,
            session: None,
            encoders: Joints::ZERO,
            encoders_at: None,
            samples: Vec::new(),
            motion,
            idle,
            fault: None,
            now: None,
            reconnect_at: 0.0,
            reconnect_wait: 0.0,
            connections: 0,
            notices: Notices::default(),
            eyes: None,
            eye_encoders: None,
            eye_motion: EyeMotion::default(),
            eyes_commanded: false,
        };
        link.open_session()?;
        Ok(link)
    }

    /// The YARP generation the robot speaks.
    pub fn generation(&self) -> Generation {
        self.generation
    }

    /// How the last move that ended did: the board's flag or the encoders settling.
    pub fn last_move_end(&self) -> Option<MoveEnd> {
        self.motion.last_end()
    }

    /// Sends the link's notices (why a reconnect fails, how moves end, fallbacks) to
    /// `sink`, starting with those said so far.
    pub fn set_notice_sink(&mut self, sink: NoticeSink) {
        self.notices.set_sink(sink);
    }

    /// The notices said while no sink was set, oldest first.
    pub fn take_notices(&mut self) -> Vec<String> {
        self.notices.take()
    }

    /// Whether the encoder stream has delivered a reading in this session (a move needs
    /// one).
    pub fn has_encoder_reading(&self) -> bool {
        self.encoders_at.is_some()
    }

    fn ports(&mut self) -> Ports<'_> {
        Ports {
            config: &self.config,
            connections: &mut self.connections,
        }
    }

    fn open_session(&mut self) -> Result<(), YarpError> {
        self.session = None; // closes the old connections first
        let (config, spec) = (&self.config, &self.spec);
        let mut ports = Ports {
            config,
            connections: &mut self.connections,
        };
        let session = ports.open_session(spec, &mut self.notices)?;
        self.encoders = self
            .to_joints(&session.encoders)
            .ok_or_else(|| YarpError::protocol("the control board", "encoder reply too short"))?;
        self.generation = session.generation;
        self.encoders_at = None;
        self.eye_encoders = None;
        self.eye_motion.stop();
        self.session = Some(session);
        self.motion = MotionTracker::new(self.config.completion(self.spec.settle_s));
        self.idle = IdleWatch::new(&self.config.completion(self.spec.settle_s));
        self.samples.clear();
        Ok(())
    }

    /// YARP degrees (all axes) to chain-order radians.
    fn to_joints(&self, deg: &[f64]) -> Option<Joints> {
        let mut q = [0.0; 3];
        for (i, v) in q.iter_mut().enumerate() {
            *v = self.config.signs[i] * deg.get(self.spec.axes[i])?.to_radians();
        }
        Some(Joints::from_array(q))
    }

    /// Stops the neck: on the current connection if it is sound, else on a fresh one.
    fn halt(&mut self) -> Result<(), YarpError> {
        let mut axes = self.spec.axes.to_vec();
        if let Some(e) = self.eyes.as_ref().filter(|_| self.eyes_commanded) {
            axes.extend(e.axes);
        }
        self.eye_motion.stop();
        let stopped = match self.session.as_mut() {
            Some(s) if s.board.is_open() => s.board.stop(&axes),
            _ => Err(YarpError::Closed("the control board".into())),
        };
        let stopped = match stopped {
            Ok(s) => s,
            Err(_) => {
                let generation = self.generation;
                self.ports().open_board(generation)?.stop(&axes)?
            }
        };
        if let Stopped::AllAxes(why) = stopped {
            self.notices.say(
                "stop",
                format!(
                    "the neck-only stop did not reach the board ({why}); every axis was \
                     stopped with stopAllRPC instead, the eyes too"
                ),
            );
        }
        Ok(())
    }

    /// Faults the link with `err`: the session is dropped and reconnects are scheduled.
    fn fault(&mut self, err: LinkError) {
        self.session = None;
        self.fault = Some(err);
        self.reconnect_wait = self.config.reconnect_s;
        self.reconnect_at = self.now.unwrap_or(f64::NEG_INFINITY) + self.reconnect_wait;
    }

    /// Handles a failure: stops the head, and unless the robot merely refused, faults the
    /// link. Returns the error to report, saying whether the stop was confirmed.
    fn fail(&mut self, e: YarpError) -> LinkError {
        // The robot refused, or could not read the call: it is there and in step.
        let refused = matches!(e, YarpError::Refused { .. } | YarpError::NoAnswer { .. });
        self.motion.stop();
        // If the RPC connection is the one that failed it is already closed, and `halt`
        // stops the head on a fresh one.
        let stop = match self.halt() {
            Ok(()) => "head stopped".to_string(),
            Err(s) => format!("could not confirm the head stopped: {s}"),
        };
        let err = match LinkError::from(e) {
            LinkError::Disconnected(m) => LinkError::Disconnected(format!("{m}; {stop}")),
            LinkError::Timeout(m) => LinkError::Timeout(format!("{m}; {stop}")),
            LinkError::Refused(m) => LinkError::Refused(format!("{m}; {stop}")),
            LinkError::Protocol(m) => LinkError::Protocol(format!("{m}; {stop}")),
            invalid @ LinkError::Invalid(_) => invalid,
        };
        if !refused {
            self.fault(err.clone());
        }
        err
    }

    /// A faulted link tries to reconnect when its wait is over; says why it cannot.
    fn try_reconnect(&mut self, now: f64) -> bool {
        if now < self.reconnect_at {
            return false;
        }
        match self.open_session() {
            Ok(()) => {
                self.notices.forget("reconnect");
                true
            }
            Err(e) => {
                self.notices.say(
                    "reconnect",
                    format!(
                        "cannot reconnect to the robot: {e} (retrying; said again only if \
                         the reason changes)"
                    ),
                );
                self.reconnect_wait =
                    (self.reconnect_wait * 2.0).min(10.0 * self.config.reconnect_s);
                self.reconnect_at = now + self.reconnect_wait;
                false
            }
        }
    }

    fn poll_streams(&mut self, now: f64) -> Result<(), YarpError> {
        let Some(s) = self.session.as_mut() else {
            return Err(YarpError::Closed("the robot link (no session)".into()));
        };
        // Merge both streams in arrival order, so each IMU sample carries the encoders
        // read just before it.
        let drained = Instant::now();
        let mut events: Vec<(bool, StreamEvent)> =
            s.state.drain().into_iter().map(|e| (true, e)).collect();
        events.extend(s.imu.drain().into_iter().map(|e| (false, e)));
        let state_name = s.state.what().to_string();
        let imu_name = s.imu.what().to_string();
        events.sort_by_key(|(_, e)| match e {
            StreamEvent::Data { at, .. } => *at,
            StreamEvent::Failed(_) => drained,
        });
        for (is_state, event) in events {
            let (at, items) = match event {
                StreamEvent::Data { at, items } => (at, items),
                StreamEvent::Failed(e) => return Err(e),
            };
            // On the caller's clock: `now`, less how long ago the message arrived.
            let t = now - drained.saturating_duration_since(at).as_secs_f64();
            if is_state {
                let deg = numbers(&state_name, &Value::List(items))?;
                self.encoders = self.to_joints(&deg).ok_or_else(|| {
                    YarpError::protocol(&state_name, format!("{} encoders only", deg.len()))
                })?;
                self.encoders_at = Some(t);
                self.motion.on_encoders(t, self.encoders);
                if let Some(e) = &self.eyes
                    && let [Some(a), Some(b), Some(c)] = e.axes.map(|a| deg.get(a).copied())
                {
                    self.eye_encoders = Some((t, [a, b, c]));
                    self.eye_motion.on_encoders(t, [a, b, c], e);
                }
                if !self.motion.is_moving()
                    && let Some(moved) = self.idle.on_encoders(t, self.encoders)
                {
                    self.notices.say(
                        "unasked",
                        format!(
                            "the head moved without a command from headcal ({:.1} degrees \
                             in {} s; another program, or a hand?): it counts as moving, \
                             and no sample is taken, until it is still again",
                            moved.to_degrees(),
                            IDLE_WINDOW_S
                        ),
                    );
                }
            } else {
                let a = imu::accelerometer(&items, self.config.imu_format).map_err(|e| {
                    YarpError::protocol(&imu_name, format!("{e} in ({})", imu::describe(&items)))
                })?;
                self.samples.push((
                    t,
                    Observation {
                        encoders: self.encoders,
                        imu: ImuReading::SpecificForce { force: a.force },
                    },
                ));
            }
        }
        Ok(())
    }

    fn poll_motion(&mut self, now: f64) -> Result<(), YarpError> {
        if let Some(e) = &self.eyes
            && let EyeMoveState::TimedOut { off_deg } = self.eye_motion.poll(now, e)
        {
            return Err(YarpError::protocol(
                "the eyes' move",
                format!(
                    "did not arrive within {} s ({off_deg:.2} deg from the target)",
                    e.timeout_s
                ),
            ));
        }
        if self.motion.wants_board_check(now) {
            let axes = self.spec.axes;
            let Some(s) = self.session.as_mut() else {
                return Err(YarpError::Closed("the robot link (no session)".into()));
            };
            match s.board.motion_done(&axes) {
                Ok(done) => self.motion.on_board(now, done),
                // A board that does not offer the check, or cannot read it: the encoders
                // still end the move.
                Err(e @ (YarpError::Refused { .. } | YarpError::NoAnswer { .. }))
                    if self.config.move_done == MoveDoneRule::BoardOrEncoders =>
                {
                    self.notices.say(
                        "check",
                        format!("{e}; moves end when the encoders settle at the target"),
                    );
                    self.motion.give_up_on_board();
                }
                Err(e) => return Err(e),
            }
        }
        if let Some(end) = self.motion.poll(now)? {
            // The commanded motion is over: what the encoders do next is the head's own.
            self.idle.reset();
            // One rule per session (motion.rs): this changes at most once, and is said so.
            let why = match end {
                MoveEnd::BoardDone => format!(
                    "the board reports moves done: moves end {} s after it says so",
                    self.spec.settle_s
                ),
                MoveEnd::EncodersSettled => format!(
                    "moves end by the encoders (within {}° of the target and still for {} \
                     s){}",
                    self.config.arrival_tolerance_deg,
                    self.spec.settle_s,
                    match self.config.move_done {
                        MoveDoneRule::Encoders => " as move_done = \"encoders\" says".into(),
                        _ => format!(
                            ": the board did not report them done (within {} s of the \
                             encoders settling, or does not offer the check)",
                            super::motion::BOARD_GRACE_S
                        ),
                    }
                ),
            };
            self.notices.say("move end", why);
        }
        Ok(())
    }

    fn command_move(&mut self, target: Joints, speed: Joints) -> Result<(), YarpError> {
        let axes = self.spec.axes;
        let signs = self.config.signs;
        let Some(s) = self.session.as_mut() else {
            return Err(YarpError::Closed("the robot link (no session)".into()));
        };
        for (i, &axis) in axes.iter().enumerate() {
            s.board.set_speed(axis, speed.get(i).to_degrees())?;
        }
        for (i, &axis) in axes.iter().enumerate() {
            s.board
                .move_to(axis, signs[i] * target.get(i).to_degrees())?;
        }
        Ok(())
    }

    fn state_name(&self) -> String {
        self.session
            .as_ref()
            .map_or("the encoder stream".to_string(), |s| {
                s.state.what().to_string()
            })
    }
}

/// The robot link's calls, in the order a driver makes them: [`YarpLink::poll`] with the
/// time, then reads and commands. Joint values are encoder displacements in radians, in
/// chain order (tilt, swing, pan), whatever the robot's own units and joint numbering.
impl YarpLink {
    /// What the robot is: chain, limits, speed limits, IMU kind and rate.
    pub fn description(&self) -> RobotDescription {
        RobotDescription {
            name: format!(
                "{} {} (YARP {})",
                self.spec.name,
                self.config.robot,
                match self.generation {
                    Generation::V3 => "3.x",
                    Generation::V4 => "4.x",
                }
            ),
            link: "yarp".into(),
            head: self.spec.head,
            limits: self.spec.limits,
            speed_limit: self.spec.speed_limit,
            imu: ImuKind::Accelerometer,
            imu_rate_hz: self.spec.imu_rate_hz,
            encoder_resolution: 0.0,
            noise: self.spec.noise,
            joint_names: self.spec.joint_names.clone(),
            max_offset: self.spec.max_offset,
            target_sigma: None,
        }
    }

    /// Advances the link to `now` (seconds on the caller's clock): drains what the
    /// streams received, ends moves, reconnects a faulted link when its wait is over.
    pub fn poll(&mut self, now: f64) -> Result<(), LinkError> {
        self.now = Some(now);
        if let Some(fault) = self.fault.clone() {
            if self.try_reconnect(now) {
                // Back, idle: nothing is resumed; the driver decides what comes next. The
                // fresh motion tracker knows nothing of what the board was doing, so its
                // "not moving" is no proof of rest: the hub stops the head and watches its
                // encoders before it calls it at rest.
                self.fault = None;
                return Ok(());
            }
            return Err(fault);
        }
        let result = self.poll_streams(now).and_then(|()| self.poll_motion(now));
        result.map_err(|e| self.fail(e))
    }

    /// IMU samples received since the last call, oldest first, each with its time and
    /// the encoders read with it.
    pub fn take_imu(&mut self) -> Vec<(f64, Observation)> {
        std::mem::take(&mut self.samples)
    }

    /// The latest encoder reading.
    pub fn encoders(&self) -> Joints {
        self.encoders
    }

    /// Starts a move to `target` at no more than `speed` (rad/s per joint), after the
    /// checks above. Returns at once.
    pub fn start_move(&mut self, target: Joints, speed: Joints) -> Result<(), LinkError> {
        if let Some(fault) = &self.fault {
            return Err(fault.clone());
        }
        self.spec
            .limits
            .check(target)
            .map_err(|e| LinkError::Refused(format!("move refused by the bridge: {e}")))?;
        if !speed.is_finite() || speed.to_array().iter().any(|&v| v <= 0.0) {
            return Err(LinkError::Refused(format!(
                "move refused by the bridge: speed {speed} must be positive"
            )));
        }
        let speed = speed.zip(self.spec.speed_limit, f64::min);
        let Some(now) = self.now else {
            return Err(LinkError::Refused(
                "move refused by the bridge: the link has not been polled yet".into(),
            ));
        };
        let Some(at) = self.encoders_at else {
            return Err(LinkError::Refused(format!(
                "move refused by the bridge: no encoder reading from {} yet",
                self.state_name()
            )));
        };
        let age = now - at;
        if age > self.config.stream_timeout_s {
            // The encoder stream has gone quiet: the head's position is not known, so
            // nothing is commanded.
            let what = self.state_name();
            return Err(self.fail(YarpError::Timeout {
                what,
                after: Duration::from_secs_f64(age),
            }));
        }
        match self.command_move(target, speed) {
            Ok(()) => {
                self.motion.start(now, target);
                self.idle.reset();
                Ok(())
            }
            Err(e) => Err(self.fail(e)),
        }
    }

    /// Whether a move is still in progress (settling included), or the head moves without
    /// a command from this link (another program's, a hand) and is not yet still again:
    /// either way its readings are not of a pose at rest.
    pub fn is_moving(&self) -> bool {
        self.motion.is_moving() || self.idle.is_moving()
    }

    /// Stops all motion now: on the current connection, or on a fresh one if it is in
    /// doubt.
    pub fn stop(&mut self) -> Result<(), LinkError> {
        self.motion.stop();
        self.idle.reset();
        match self.halt() {
            Ok(()) => Ok(()),
            Err(e) => {
                let err = LinkError::from(e);
                if self.fault.is_none() {
                    self.fault(err.clone());
                }
                self.session = None;
                Err(err)
            }
        }
    }
}

/// The eyes (head axes 3-5 on the same board): moved only with an [`EyesSpec`] that knows
/// their limits and speeds, under the same rules as the neck (fresh encoders, refusals
/// before anything is sent, a failure stops the head, the eyes included).
impl YarpLink {
    /// Lets the link move the eyes within `spec`. The spec's gaps are not an error here: a
    /// move is refused, in words, while a limit or a speed is unknown.
    pub fn set_eyes(&mut self, spec: EyesSpec) {
        self.eyes = Some(spec);
        self.eye_encoders = None;
    }

    /// The eyes' latest encoders (degrees: tilt, version, vergence) and when they were
    /// read (caller's clock); `None` before a reading or without [`YarpLink::set_eyes`].
    pub fn eye_encoders(&self) -> Option<(f64, [f64; 3])> {
        self.eye_encoders
    }

    /// Starts a move of the eyes to `target` (degrees: tilt, version, vergence) at each
    /// eye joint's declared speed. Refused, before anything is sent, when the link is
    /// faulted, the eyes' spec is missing or incomplete, the target is outside the limits,
    /// the neck is moving, or the eyes' encoders are stale.
    pub fn start_eye_move(&mut self, target: [f64; 3]) -> Result<(), LinkError> {
        if let Some(fault) = &self.fault {
            return Err(fault.clone());
        }
        let refused =
            |why: String| LinkError::Refused(format!("eye move refused by the bridge: {why}"));
        let Some(spec) = self.eyes.clone() else {
            return Err(refused(
                "the eyes' joints are not configured (their limits and speeds are unknown)".into(),
            ));
        };
        if let Some(why) = spec.refusal(target) {
            return Err(refused(why));
        }
        if self.motion.is_moving() {
            return Err(refused("the neck is moving".into()));
        }
        let (Some(now), Some((at, _))) = (self.now, self.eye_encoders) else {
            return Err(refused(format!(
                "no eye encoder reading from {} yet",
                self.state_name()
            )));
        };
        if now - at > self.config.stream_timeout_s {
            let what = self.state_name();
            return Err(self.fail(YarpError::Timeout {
                what,
                after: Duration::from_secs_f64(now - at),
            }));
        }
        let sent = (|| {
            let s = self
                .session
                .as_mut()
                .ok_or_else(|| YarpError::Closed("the robot link (no session)".into()))?;
            for k in 0..3 {
                let speed = spec.speed_deg_s[k].expect("checked by refusal");
                s.board.set_speed(spec.axes[k], speed)?;
            }
            for (axis, deg) in spec.axes.iter().zip(target) {
                s.board.move_to(*axis, deg)?;
            }
            Ok(())
        })();
        self.eyes_commanded = true;
        match sent {
            Ok(()) => {
                self.eye_motion.start(now, target);
                Ok(())
            }
            Err(e) => Err(self.fail(e)),
        }
    }

    /// Whether an eye move is in progress (settling included).
    pub fn eyes_moving(&self) -> bool {
        self.eye_motion.is_moving()
    }
}

impl Drop for YarpLink {
    /// A link dropped mid-move stops the head on its way out.
    fn drop(&mut self) {
        if self.is_moving() || self.eyes_moving() {
            let _ = self.halt();
        }
    }
}
