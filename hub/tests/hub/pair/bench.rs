//! A hub driven by hand, for the rules about the link's answers: the test plays the robot
//! link, answering (or not) each command itself.

use headcal_core::Joints;
use headcal_core::protocol::{ServerMessage, StatusState};
use headcal_hub::sim::sim_description;
use headcal_hub::{Hub, HubConfig, LinkCommand, LinkEvent, Transmit};

/// A hub driven by hand: the test plays the robot link, answering each command itself.
pub struct Bench {
    pub hub: Hub,
    pub now: f64,
    /// Every link command the hub asked for, in order.
    pub commands: Vec<LinkCommand>,
    pub out: Vec<Transmit>,
}

impl Bench {
    pub fn new() -> Bench {
        let (sim, _, _) = crate::pair::icub_sim(1);
        let description = sim_description("hand-driven head", &sim, Joints::splat(0.5), 100.0);
        let mut b = Bench {
            hub: Hub::new(HubConfig::new(), description, 0.0),
            now: 0.0,
            commands: Vec::new(),
            out: Vec::new(),
        };
        b.hub.join(0.0, 1, "console".into(), true);
        b.drain();
        b
    }

    pub fn drain(&mut self) {
        while let Some(c) = self.hub.poll_link_command() {
            self.commands.push(c);
        }
        while let Some(t) = self.hub.poll_outgoing() {
            self.out.push(t);
        }
    }

    /// A poll answered with the link's state (no IMU samples).
    pub fn state(&mut self, encoders: Joints, moving: bool) {
        self.hub
            .handle_link(self.now, LinkEvent::State { encoders, moving });
        self.hub.handle_link(self.now, LinkEvent::Polled);
        self.drain();
    }

    pub fn at(&mut self, t: f64) {
        self.now = t;
        self.hub.tick(t);
        self.drain();
    }

    pub fn link(&mut self, event: LinkEvent) {
        self.hub.handle_link(self.now, event);
        self.drain();
    }

    pub fn said_link_ok(&self) -> bool {
        self.out.iter().any(|t| {
            matches!(
                t.message,
                ServerMessage::Status {
                    state: StatusState::LinkOk,
                    ..
                }
            )
        })
    }
}
