//! [`YarpLink`]: the iCub's head IMU and neck motors over YARP, as a [`HeadLink`].
//!
//! Safety rules, in the order they are checked:
//! - A move outside the configured limits is refused before anything is sent; speeds are
//!   capped at the configured speed limit.
//! - Nothing is commanded from a stale idea of the head: a move needs a healthy link.
//! - Any failure (a port that vanishes, a reply that is late or never comes, a stream that
//!   falls silent, malformed data, a move that takes too long) stops the head — on a fresh
//!   connection if the old one is in doubt — and makes the link *faulted*: every call then
//!   returns the error until a reconnect succeeds, and a reconnect never resumes a move.
//! - A refusal by the robot (`[fail]`) stops the head and is returned; the link stays up.

use super::super::{HeadLink, LinkError};
use super::board::Board;
use super::board_v3::numbers;
use super::bottle::{Generation, ListStyle, Value};
use super::config::{HeadSpec, YarpConfig, secs};
use super::error::YarpError;
use super::imu;
use super::name::{self, Contact};
use super::rpc::RpcPort;
use super::stream::{StreamEvent, StreamReader};
use headcal_core::protocol::RobotDescription;
use headcal_core::{ImuKind, ImuReading, Joints, Observation};
use std::net::{SocketAddr, ToSocketAddrs};
use std::time::Instant;

/// What a reconnect rebuilds: the RPC connection and both streams.
struct Session {
    board: Board,
    state: StreamReader,
    imu: StreamReader,
}

enum Motion {
    Idle,
    Moving {
        target: Joints,
        started: Instant,
        last_check: Instant,
    },
    /// The board says the move is done; the head is given the settling time before the
    /// move counts as over (IMU samples taken earlier would see it still swinging).
    Settling {
        until: Instant,
    },
}

pub struct YarpLink {
    config: YarpConfig,
    spec: HeadSpec,
    generation: Generation,
    session: Option<Session>,
    encoders: Joints,
    /// When the encoders were last read: a move needs a fresh reading.
    encoders_at: Instant,
    samples: Vec<(f64, Observation)>,
    motion: Motion,
    fault: Option<LinkError>,
    last_reconnect: Instant,
    /// Seconds until the next reconnect attempt; doubles after each failed one (to 10x),
    /// so a robot that is off does not keep the robot thread in connect timeouts.
    reconnect_wait: f64,
    /// Counts connections, so each gets its own sender name.
    connections: u64,
}

impl From<YarpError> for LinkError {
    fn from(e: YarpError) -> LinkError {
        let text = e.to_string();
        match e {
            YarpError::Unreachable { .. } | YarpError::NotRegistered(_) | YarpError::Closed(_) => {
                LinkError::Disconnected(text)
            }
            YarpError::Timeout { .. } => LinkError::Timeout(text),
            YarpError::Protocol { .. } => LinkError::Protocol(text),
            YarpError::Refused { .. } => LinkError::Refused(text),
        }
    }
}

impl YarpLink {
    /// Connects to the robot: finds its ports through the name server, detects the YARP
    /// generation (unless configured), opens the control board and both streams, and reads
    /// the encoders once. A robot that is not there is a clear [`LinkError::Disconnected`].
    pub fn connect(config: YarpConfig, spec: HeadSpec) -> Result<YarpLink, LinkError> {
        config
            .validate()
            .and_then(|()| spec.validate())
            .map_err(|e| LinkError::Refused(format!("invalid YARP configuration: {e}")))?;
        let mut link = YarpLink {
            generation: config.generation.unwrap_or(Generation::V3),
            config,
            spec,
            session: None,
            encoders: Joints::ZERO,
            encoders_at: Instant::now(),
            samples: Vec::new(),
            motion: Motion::Idle,
            fault: None,
            last_reconnect: Instant::now(),
            reconnect_wait: 0.0,
            connections: 0,
        };
        link.open_session()?;
        Ok(link)
    }

    /// The YARP generation the robot speaks.
    pub fn generation(&self) -> Generation {
        self.generation
    }

    fn name_server(&self) -> Result<SocketAddr, YarpError> {
        let ns = &self.config.name_server;
        ns.to_socket_addrs()
            .ok()
            .and_then(|mut a| a.next())
            .ok_or_else(|| YarpError::Unreachable {
                what: format!("the YARP name server {ns:?}"),
                reason: "not a host:port address".into(),
            })
    }

    fn lookup(&self, port: &str) -> Result<Option<Contact>, YarpError> {
        name::query(self.name_server()?, port, self.config.connect_timeout())
    }

    fn find(&self, port: &str) -> Result<Contact, YarpError> {
        self.lookup(port)?
            .ok_or_else(|| YarpError::NotRegistered(port.to_string()))
    }

    /// A fresh sender name (`/headcal/<pid>-<n>/<role>`).
    fn own_name(&mut self, role: &str) -> String {
        self.connections += 1;
        format!(
            "{}/{}-{}/{role}",
            self.config.local,
            std::process::id(),
            self.connections
        )
    }

    /// Which generation the robot speaks: which RPC port the name server knows.
    fn detect(&self) -> Result<Generation, YarpError> {
        if let Some(g) = self.config.generation {
            return Ok(g);
        }
        let (v4, v3) = (
            self.config.port(&self.config.rpc_v4),
            self.config.port(&self.config.rpc_v3),
        );
        if self.lookup(&v4)?.is_some() {
            return Ok(Generation::V4);
        }
        if self.lookup(&v3)?.is_some() {
            return Ok(Generation::V3);
        }
        Err(YarpError::NotRegistered(format!(
            "{v4} (YARP 4) nor {v3} (YARP 3): is the robot's yarprobotinterface running, and is \
             the robot prefix {:?} right?",
            self.config.robot
        )))
    }

    fn open_board(&mut self, generation: Generation) -> Result<Board, YarpError> {
        let (template, style) = match generation {
            Generation::V3 => (self.config.rpc_v3.clone(), ListStyle::Bottle),
            Generation::V4 => (self.config.rpc_v4.clone(), ListStyle::Wire),
        };
        let contact = self.find(&self.config.port(&template))?;
        let own = self.own_name("rpc");
        let port = RpcPort::open(
            &contact,
            &own,
            generation,
            style,
            self.config.connect_timeout(),
            self.config.reply_timeout(),
        )?;
        Ok(match generation {
            Generation::V3 => Board::V3(port),
            Generation::V4 => Board::V4(port),
        })
    }

    fn open_stream(&mut self, template: &str, role: &str) -> Result<StreamReader, YarpError> {
        let contact = self.find(&self.config.port(template))?;
        let own = self.own_name(role);
        StreamReader::open(
            &contact,
            &own,
            self.generation,
            self.config.connect_timeout(),
            self.config.stream_timeout(),
        )
    }

    fn open_session(&mut self) -> Result<(), YarpError> {
        self.session = None; // closes the old connections first
        self.generation = self.detect()?;
        let mut board = self.open_board(self.generation)?;
        let axes = board.axes()?;
        if let Some(&bad) = self.spec.axes.iter().find(|&&a| a >= axes) {
            return Err(YarpError::protocol(
                &self.config.port(&self.config.rpc_v3),
                format!("the board has {axes} axes, axis {bad} is configured"),
            ));
        }
        let encoders = board.encoders()?;
        self.encoders = self
            .to_joints(&encoders)
            .ok_or_else(|| YarpError::protocol("the control board", "encoder reply too short"))?;
        self.encoders_at = Instant::now();
        let state = self.open_stream(&self.config.state.clone(), "state")?;
        let imu = self.open_stream(&self.config.imu_port.clone(), "imu")?;
        self.session = Some(Session { board, state, imu });
        self.motion = Motion::Idle;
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
        let axes = self.spec.axes;
        if let Some(s) = self.session.as_mut() {
            if s.board.is_open() && s.board.stop(&axes).is_ok() {
                return Ok(());
            }
        }
        let mut board = self.open_board(self.generation)?;
        board.stop(&axes)
    }

    /// Handles a failure: stops the head, and unless the robot merely refused, marks the
    /// link faulted. Returns the error to report, saying whether the stop was confirmed.
    fn fail(&mut self, e: YarpError) -> LinkError {
        let refused = matches!(e, YarpError::Refused { .. });
        // If the RPC connection is the one that failed it is already closed, and `halt`
        // stops the head on a fresh one.
        self.motion = Motion::Idle;
        let stop = match self.halt() {
            Ok(()) => "head stopped".to_string(),
            Err(s) => format!("could not confirm the head stopped: {s}"),
        };
        let err = match LinkError::from(e) {
            LinkError::Disconnected(m) => LinkError::Disconnected(format!("{m}; {stop}")),
            LinkError::Timeout(m) => LinkError::Timeout(format!("{m}; {stop}")),
            LinkError::Refused(m) => LinkError::Refused(format!("{m}; {stop}")),
            LinkError::Protocol(m) => LinkError::Protocol(format!("{m}; {stop}")),
        };
        if !refused {
            self.session = None;
            self.fault = Some(err.clone());
            self.last_reconnect = Instant::now();
            self.reconnect_wait = self.config.reconnect_s;
        }
        err
    }

    fn poll_streams(&mut self, now: f64, instant: Instant) -> Result<(), YarpError> {
        let Some(s) = self.session.as_mut() else {
            return Err(YarpError::Closed("the robot link (no session)".into()));
        };
        // Merge both streams in arrival order, so each IMU sample carries the encoders
        // read just before it.
        let mut events: Vec<(bool, StreamEvent)> =
            s.state.drain().into_iter().map(|e| (true, e)).collect();
        events.extend(s.imu.drain().into_iter().map(|e| (false, e)));
        let state_name = s.state.what().to_string();
        let imu_name = s.imu.what().to_string();
        events.sort_by_key(|(_, e)| match e {
            StreamEvent::Data { at, .. } => *at,
            StreamEvent::Failed(_) => instant,
        });
        for (is_state, event) in events {
            let (at, items) = match event {
                StreamEvent::Data { at, items } => (at, items),
                StreamEvent::Failed(e) => return Err(e),
            };
            if is_state {
                let deg = numbers(&state_name, &Value::List(items))?;
                self.encoders = self.to_joints(&deg).ok_or_else(|| {
                    YarpError::protocol(&state_name, format!("{} encoders only", deg.len()))
                })?;
                self.encoders_at = at;
            } else {
                let a = imu::accelerometer(&items, self.config.imu_format).map_err(|e| {
                    YarpError::protocol(&imu_name, format!("{e} in ({})", imu::describe(&items)))
                })?;
                let t = now - instant.saturating_duration_since(at).as_secs_f64();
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

    fn poll_motion(&mut self, instant: Instant) -> Result<(), YarpError> {
        let axes = self.spec.axes;
        if let Motion::Settling { until } = self.motion {
            if instant >= until {
                self.motion = Motion::Idle;
            }
            return Ok(());
        }
        let Motion::Moving {
            target,
            started,
            last_check,
        } = &mut self.motion
        else {
            return Ok(());
        };
        let limit = secs(self.config.move_timeout_s);
        if instant.duration_since(*started) > limit {
            return Err(YarpError::Timeout {
                what: format!("the move to {target}"),
                after: limit,
            });
        }
        if instant.duration_since(*last_check) < secs(self.config.motion_check_s) {
            return Ok(());
        }
        *last_check = instant;
        let Some(s) = self.session.as_mut() else {
            return Err(YarpError::Closed("the robot link (no session)".into()));
        };
        if s.board.motion_done(&axes)? {
            self.motion = Motion::Settling {
                until: instant + secs(self.spec.settle_s),
            };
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
}

impl HeadLink for YarpLink {
    fn description(&self) -> RobotDescription {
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
        }
    }

    fn poll(&mut self, now: f64) -> Result<(), LinkError> {
        let instant = Instant::now();
        if let Some(fault) = self.fault.clone() {
            if instant.duration_since(self.last_reconnect) >= secs(self.reconnect_wait) {
                if self.open_session().is_ok() {
                    // Back, idle: nothing is resumed; the driver decides what comes next.
                    self.fault = None;
                    return Ok(());
                }
                self.last_reconnect = Instant::now();
                self.reconnect_wait =
                    (self.reconnect_wait * 2.0).min(10.0 * self.config.reconnect_s);
            }
            return Err(fault);
        }
        let result = self
            .poll_streams(now, instant)
            .and_then(|()| self.poll_motion(instant));
        result.map_err(|e| self.fail(e))
    }

    fn take_imu(&mut self) -> Vec<(f64, Observation)> {
        std::mem::take(&mut self.samples)
    }

    fn encoders(&self) -> Joints {
        self.encoders
    }

    fn start_move(&mut self, target: Joints, speed: Joints) -> Result<(), LinkError> {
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
        let age = self.encoders_at.elapsed();
        if age > self.config.stream_timeout() {
            // The encoder stream has gone quiet since the last poll: the head's position
            // is not known, so nothing is commanded.
            let what = self
                .session
                .as_ref()
                .map_or("the encoder stream".to_string(), |s| {
                    s.state.what().to_string()
                });
            return Err(self.fail(YarpError::Timeout { what, after: age }));
        }
        match self.command_move(target, speed) {
            Ok(()) => {
                let now = Instant::now();
                self.motion = Motion::Moving {
                    target,
                    started: now,
                    // Ask for completion only after one check interval.
                    last_check: now,
                };
                Ok(())
            }
            Err(e) => Err(self.fail(e)),
        }
    }

    fn is_moving(&self) -> bool {
        !matches!(self.motion, Motion::Idle)
    }

    fn stop(&mut self) -> Result<(), LinkError> {
        self.motion = Motion::Idle;
        match self.halt() {
            Ok(()) => Ok(()),
            Err(e) => {
                let err = LinkError::from(e);
                if self.fault.is_none() {
                    self.fault = Some(err.clone());
                    self.last_reconnect = Instant::now();
                    self.reconnect_wait = self.config.reconnect_s;
                }
                self.session = None;
                Err(err)
            }
        }
    }
}

impl Drop for YarpLink {
    /// A link dropped mid-move stops the head on its way out.
    fn drop(&mut self) {
        if self.is_moving() {
            let _ = self.halt();
        }
    }
}
