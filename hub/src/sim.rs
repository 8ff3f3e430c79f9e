//! A shell for a simulated robot on virtual time: the [`Hub`] and the core's [`TimedHead`],
//! stepped together from one event to the next (every IMU sample, every end of a move, every
//! deadline of the hub), so that each rule acts at the very time it should. The console's
//! offline robot runs on it (on the page's clock), and so do the hub's tests (on a clock
//! of their own, with no sleeps).

use crate::{Hub, HubConfig, InjectError, LinkCommand, LinkEvent, SessionId, Transmit};
use headcal_core::protocol::{ClientMessage, RobotDescription};
use headcal_core::timed_head::TimedHeadError;
use headcal_core::{Joints, SimConfig, TimedHead};

/// The description a simulated head gives of itself: `config`'s chain, limits, IMU and
/// encoders, the given speed limit and IMU rate.
pub fn sim_description(
    name: &str,
    config: &SimConfig,
    speed_limit: Joints,
    imu_rate_hz: f64,
) -> RobotDescription {
    RobotDescription {
        name: name.to_string(),
        link: "sim".into(),
        head: config.head,
        limits: config.limits,
        speed_limit,
        imu: config.imu,
        imu_rate_hz,
        encoder_resolution: config.encoder_resolution,
        noise: config.noise,
        joint_names: Joints::NAMES.map(String::from),
        // The simulator draws its offsets within ±30 degrees (`SimConfig::random`).
        max_offset: 30f64.to_radians(),
        target_sigma: None,
    }
}

/// The hub driving a timed simulated head (see the module docs).
pub struct SimRobot {
    hub: Hub,
    head: TimedHead,
    now: f64,
}

impl SimRobot {
    /// The hub with `config` over `head`, which `description` describes (raw values), at the
    /// head's time.
    pub fn new(config: HubConfig, description: RobotDescription, head: TimedHead) -> Self {
        let now = head.now();
        let mut robot = SimRobot {
            hub: Hub::new(config, description, now),
            head,
            now,
        };
        robot.step(now);
        robot
    }

    /// The hub, to read its state.
    pub fn hub(&self) -> &Hub {
        &self.hub
    }

    /// The hub, for its outputs ([`Hub::poll_outgoing`], [`Hub::poll_record`], ...). Inputs
    /// go through this shell's own methods, which advance the head first.
    pub fn hub_mut(&mut self) -> &mut Hub {
        &mut self.hub
    }

    /// The simulated head (its truth included), to read its state.
    pub fn head(&self) -> &TimedHead {
        &self.head
    }

    /// The shell's clock: the time of the last step.
    pub fn now(&self) -> f64 {
        self.now
    }

    /// The next message for clients.
    #[must_use]
    pub fn poll_outgoing(&mut self) -> Option<Transmit> {
        self.hub.poll_outgoing()
    }

    /// When something next happens by itself: an IMU sample, the end of a move, a
    /// deadline of the hub.
    pub fn next_time(&self) -> f64 {
        let deadline = self.hub.poll_timeout().unwrap_or(f64::INFINITY);
        self.head.next_event().min(deadline)
    }

    /// Runs robot and hub to `until`, through every event on the way in order.
    pub fn advance(&mut self, until: f64) {
        loop {
            let mut t = self.next_time();
            if t > until {
                break;
            }
            if t <= self.now {
                // A deadline that passed without effect: step past it rather than spin.
                t = self.now.next_up();
            }
            self.step(t);
        }
        if until > self.now {
            self.step(until);
        }
    }

    /// A client joins at `now` (see [`Hub::join`]).
    pub fn join(&mut self, now: f64, session: SessionId, client: &str, want_control: bool) {
        self.advance(now);
        self.hub
            .join(self.now, session, client.to_string(), want_control);
        self.run_link();
    }

    /// A client's message at `now` (see [`Hub::handle`]).
    pub fn handle(&mut self, now: f64, session: SessionId, message: ClientMessage) {
        self.advance(now);
        self.hub.handle(self.now, session, message);
        self.run_link();
    }

    /// A client leaves at `now` (see [`Hub::leave`]).
    pub fn leave(&mut self, now: f64, session: SessionId) {
        self.advance(now);
        self.hub.leave(self.now, session);
        self.run_link();
    }

    fn step(&mut self, t: f64) {
        self.now = t;
        self.hub.tick(t);
        self.run_link();
    }

    /// Carries out what the hub asks of the link, answering each command at once.
    fn run_link(&mut self) {
        let t = self.now;
        while let Some(command) = self.hub.poll_link_command() {
            match command {
                LinkCommand::Poll => match self.head.advance(t) {
                    Ok(()) => {
                        // The head was stepped to this very time: every sample it took is
                        // in the state it reports now, which therefore comes first.
                        let state = LinkEvent::State {
                            encoders: self.head.encoders(),
                            moving: self.head.is_moving(),
                        };
                        self.hub.handle_link(t, state);
                        for (time, observation) in self.head.take_imu() {
                            self.hub
                                .handle_link(t, LinkEvent::Imu { time, observation });
                        }
                        self.hub.handle_link(t, LinkEvent::Polled);
                    }
                    Err(e) => self.lost(e),
                },
                LinkCommand::Move { target, speed } => match self.head.start_move(target, speed) {
                    Ok(()) => self.hub.handle_link(t, LinkEvent::MoveStarted),
                    Err(TimedHeadError::Dropped) => self.lost(TimedHeadError::Dropped),
                    Err(e) => self.hub.handle_link(
                        t,
                        LinkEvent::MoveRefused {
                            reason: e.to_string(),
                        },
                    ),
                },
                LinkCommand::Stop => match self.head.stop() {
                    Ok(()) => self.hub.handle_link(t, LinkEvent::Stopped),
                    Err(e) => self.hub.handle_link(
                        t,
                        LinkEvent::StopFailed {
                            reason: e.to_string(),
                        },
                    ),
                },
                LinkCommand::Inject { fault } => {
                    let result = self.head.inject(fault, t).map_err(InjectError::from);
                    self.hub.handle_link(t, LinkEvent::FaultInjected { result });
                    if self.head.is_dropped() {
                        // The link is gone this very instant (and no poll will come by
                        // itself: a dropped head has no events).
                        self.lost(TimedHeadError::Dropped);
                    }
                }
            }
        }
    }

    fn lost(&mut self, e: TimedHeadError) {
        self.hub.handle_link(
            self.now,
            LinkEvent::Lost {
                reason: e.to_string(),
            },
        );
    }
}
