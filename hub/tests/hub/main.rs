//! The hub's tests, one test binary: the rules about the robot ([`rules`]) and about
//! sessions ([`sessions`]) on virtual time, and live estimates against their stated sigma
//! ([`live_accuracy`] on the paper's head, [`urdf_accuracy`] on an official iCub URDF's,
//! [`tick_bias`] the encoder tick's share), all through the [`pair`] harness (the hub and the
//! timed simulated head on a virtual clock).

mod lease;
mod live_accuracy;
mod pair;
mod rules;
mod session_machine;
mod sessions;
mod stop;
mod tick_bias;
mod urdf_accuracy;
