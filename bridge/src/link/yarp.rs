//! `--robot yarp`: the iCub over YARP ([`headcal_yarp`]) as one of the bridge's robot links.
//! The link and its safety rules live in that crate; this is the [`HeadLink`] over it.

use super::{HeadLink, LinkError};
use headcal_core::protocol::RobotDescription;
use headcal_core::{Joints, Observation};
pub use headcal_yarp::{HeadSpec, YarpConfig, YarpLink};

impl From<headcal_yarp::LinkError> for LinkError {
    fn from(e: headcal_yarp::LinkError) -> LinkError {
        use headcal_yarp::LinkError as Y;
        match e {
            Y::Disconnected(m) => LinkError::Disconnected(m),
            Y::Timeout(m) => LinkError::Timeout(m),
            Y::Refused(m) => LinkError::Refused(m),
            Y::Protocol(m) => LinkError::Protocol(m),
            invalid @ Y::Invalid(_) => LinkError::Refused(invalid.to_string()),
        }
    }
}

impl HeadLink for YarpLink {
    fn description(&self) -> RobotDescription {
        YarpLink::description(self)
    }

    fn poll(&mut self, now: f64) -> Result<(), LinkError> {
        Ok(YarpLink::poll(self, now)?)
    }

    fn take_imu(&mut self) -> Vec<(f64, Observation)> {
        YarpLink::take_imu(self)
    }

    fn encoders(&self) -> Joints {
        YarpLink::encoders(self)
    }

    fn start_move(&mut self, target: Joints, speed: Joints) -> Result<(), LinkError> {
        Ok(YarpLink::start_move(self, target, speed)?)
    }

    fn is_moving(&self) -> bool {
        YarpLink::is_moving(self)
    }

    fn stop(&mut self) -> Result<(), LinkError> {
        Ok(YarpLink::stop(self)?)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn each_yarp_failure_keeps_its_kind_and_text() {
        for (y, want) in [
            (
                headcal_yarp::LinkError::Disconnected("gone".into()),
                LinkError::Disconnected("gone".into()),
            ),
            (
                headcal_yarp::LinkError::Timeout("late".into()),
                LinkError::Timeout("late".into()),
            ),
            (
                headcal_yarp::LinkError::Refused("no".into()),
                LinkError::Refused("no".into()),
            ),
            (
                headcal_yarp::LinkError::Protocol("junk".into()),
                LinkError::Protocol("junk".into()),
            ),
        ] {
            let text = y.to_string();
            let got = LinkError::from(y);
            assert_eq!(got.to_string(), text);
            assert_eq!(got, want);
        }
        // A link that never started is a refusal, saying what to fix.
        let invalid =
            headcal_yarp::LinkError::Invalid(headcal_yarp::ConfigError::Signs([1.0, 2.0, 1.0]));
        let got = LinkError::from(invalid);
        assert!(
            matches!(&got, LinkError::Refused(m) if m.contains("[link] signs")),
            "{got}"
        );
    }
}
