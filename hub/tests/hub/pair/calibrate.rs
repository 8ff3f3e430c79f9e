//! A controlling client that runs the core's `Calibration` through the hub, as
//! `headcal calibrate --connect` does over a socket (bridge/src/client.rs): moves wait for
//! `move_done` with pings to feed the watchdog, samples come in requests of at most the
//! session's `max_samples`.

use super::Pair;
use headcal_core::protocol::{ClientMessage, ServerMessage};
use headcal_core::{
    Calibration, CalibrationReport, Command, Method, MethodConfig, ObservationError,
};

/// Runs one calibration by `method` with `config` from session `session` (the controller);
/// returns its report.
pub fn calibrate_with(
    p: &mut Pair,
    session: u64,
    method: Method,
    config: MethodConfig,
) -> CalibrationReport {
    let mut calibration = Calibration::new(method, config);
    loop {
        while calibration.poll_event().is_some() {}
        if calibration.is_finished() {
            break;
        }
        calibration.handle_timeout(p.now());
        let Some(command) = calibration.poll_command() else {
            calibration.abort();
            continue;
        };
        match command {
            Command::MoveTo { target } => {
                let (t, encoders, _) = p.move_to(session, target);
                let _ = calibration.handle_motion_done(t, encoders);
            }
            Command::Sample { count } => {
                let (mut taken, mut refused) = (0, 0);
                while taken < count && !calibration.has_ended() {
                    assert!(refused <= 10 * count + 100, "every sample refused");
                    let n = (count - taken).min(100);
                    let reply = p.request(session, |id| ClientMessage::Sample { id, count: n });
                    let ServerMessage::Samples { samples, .. } = reply.message else {
                        panic!("sample refused: {:?}", reply.message);
                    };
                    for obs in samples {
                        match calibration.handle_observation(reply.t, obs) {
                            Ok(()) => taken += 1,
                            Err(ObservationError::Finished) => break,
                            Err(_) => refused += 1,
                        }
                    }
                }
            }
            Command::Stop => {
                p.request(session, |id| ClientMessage::Stop { id });
            }
        }
    }
    calibration.report().cloned().expect("a report")
}
