//! A controlling client that runs the core's `Calibration` through the hub, as
//! `headcal calibrate --connect` does over a socket (bridge/src/client.rs): moves wait for
//! `move_done` with pings to feed the watchdog, samples come in requests of at most the
//! session's `max_samples`.

use super::Pair;
use headcal_core::procedure::{LinkDriver, LinkReply, LinkRequest};
use headcal_core::protocol::{ClientMessage, ServerMessage};
use headcal_core::{Calibration, CalibrationReport, Method, MethodConfig};

/// Runs one calibration by `method` with `config` from session `session` (the controller),
/// through the core's [`LinkDriver`] as the CLI does, on the hub's stamps; returns its
/// report.
pub fn calibrate_with(
    p: &mut Pair,
    session: u64,
    method: Method,
    config: MethodConfig,
) -> CalibrationReport {
    let mut calibration = Calibration::new(method, config);
    let mut link = LinkDriver::new(100);
    loop {
        while link.poll_event(&mut calibration).is_some() {}
        if calibration.is_finished() {
            break;
        }
        link.handle_timeout(&mut calibration, p.now());
        let Some(request) = link.poll_request(&mut calibration) else {
            continue;
        };
        match request {
            LinkRequest::Move { target } => {
                let (t, encoders, _) = p.move_to(session, target);
                link.handle_reply(
                    &mut calibration,
                    t,
                    LinkReply::MoveDone { time: t, encoders },
                );
            }
            LinkRequest::Sample { count } => {
                let reply = p.request(session, |id| ClientMessage::Sample { id, count });
                let ServerMessage::Samples { samples, times, .. } = reply.message else {
                    panic!("sample refused: {:?}", reply.message);
                };
                assert_eq!(times.len(), samples.len(), "every sample stamped");
                let stamped = times.into_iter().zip(samples).collect();
                link.handle_reply(&mut calibration, reply.t, LinkReply::Samples(stamped));
            }
            LinkRequest::Stop => {
                p.request(session, |id| ClientMessage::Stop { id });
            }
        }
    }
    calibration.report().cloned().expect("a report")
}
