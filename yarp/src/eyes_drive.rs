//! Drives the core's eyes calibration ([`EyesRun`], sans-IO) on a robot over YARP: the
//! head moved through [`YarpLink`] (neck and eyes, the link's safety rules), each camera's
//! frames read from its port, the board's corners found with the core's detector.
//!
//! The clock is the caller's (`EyesDrive::origin`, the link's time is the seconds since it),
//! and each frame's arrival is placed on it; a frame counts only if it arrived after the head
//! settled and is not the first to do so (that one may have been begun before).

use super::LinkError;
use super::image::Image;
use super::link::YarpLink;
use super::stream::{StreamEvent, StreamReader};
use headcal_core::Joints;
use headcal_core::eyes::Eye;
use headcal_core::eyes::chain::HeadAngles;
use headcal_core::eyes::detect::{DetectOptions, detect_board};
use headcal_core::eyes::image::GrayImage;
use headcal_core::eyes::ini::BoardSpec;
use headcal_core::eyes::procedure::{EyesCommand, EyesRun};
use std::sync::atomic::{AtomicBool, Ordering};
use std::time::{Duration, Instant};

/// The two cameras' streams.
pub struct EyesCameraStreams {
    /// `{robot}/cam/left`.
    pub left: StreamReader<Image>,
    /// `{robot}/cam/right`.
    pub right: StreamReader<Image>,
}

/// Why the eyes' run stopped before its end.
#[derive(Debug, thiserror::Error)]
pub enum EyesDriveError {
    /// The link refused or failed (the head was stopped, as its rules say).
    #[error("{0}")]
    Link(#[from] LinkError),
    /// A camera's stream failed.
    #[error("the {eye} camera: {why}")]
    Camera {
        /// Which camera.
        eye: &'static str,
        /// What happened.
        why: String,
    },
    /// A step took longer than allowed (the head was stopped).
    #[error("{0} (the head was stopped)")]
    Timeout(String),
    /// Stopped by the operator (the head was stopped).
    #[error("stopped by the operator (the head was stopped)")]
    Stopped,
}

/// The grey image of a frame off the wire.
pub fn grey(image: &Image) -> GrayImage {
    GrayImage {
        width: image.width,
        height: image.height,
        data: image
            .to_grey()
            .into_iter()
            .map(|v| f32::from(v) / 255.0)
            .collect(),
    }
}

/// The head's encoders as the eyes' model takes them (rad), or `None` without an eye
/// reading. The neck's are the link's chain-order joints (the iCub's pitch, roll, yaw).
fn head_angles(link: &YarpLink) -> Option<HeadAngles> {
    let n = link.encoders();
    let (_, e) = link.eye_encoders()?;
    Some(HeadAngles {
        neck: [n.tilt, n.swing, n.pan],
        tilt: e[0].to_radians(),
        version: e[1].to_radians(),
        vergence: e[2].to_radians(),
    })
}

/// How the driver runs.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct EyesDrive {
    /// The board the cameras look at.
    pub board: BoardSpec,
    /// The detector's tuning.
    pub detect: DetectOptions,
    /// The neck's speed for the moves, rad/s per joint (the link caps it at its limit).
    pub neck_speed: Joints,
    /// How long one step (a move, a frame) may take before the head is stopped.
    pub step_timeout: Duration,
    /// The start of the link's clock: the caller's `now` is `origin.elapsed()` in seconds
    /// (the link must never see its time go back).
    pub origin: Instant,
}

/// Runs `run` to its end on `link` and `cameras`; `stop` (an operator's STOP) halts the
/// head within a poll (5 ms) and ends the run.
pub fn drive_eyes(
    link: &mut YarpLink,
    cameras: &EyesCameraStreams,
    run: &mut EyesRun,
    drive: &EyesDrive,
    stop: &AtomicBool,
) -> Result<(), EyesDriveError> {
    let origin = drive.origin;
    let now = || origin.elapsed().as_secs_f64();
    let (board, detect, neck_speed, step_timeout) = (
        &drive.board,
        &drive.detect,
        drive.neck_speed,
        drive.step_timeout,
    );
    let on_clock = |at: Instant| at.saturating_duration_since(origin).as_secs_f64();
    let halt = |link: &mut YarpLink, e: EyesDriveError| {
        let _ = link.stop();
        e
    };
    loop {
        if stop.load(Ordering::SeqCst) {
            return Err(halt(link, EyesDriveError::Stopped));
        }
        link.poll(now())?;
        match run.next() {
            EyesCommand::Finish => return Ok(()),
            EyesCommand::Move(q) => {
                link.start_move(Joints::new(q.neck[0], q.neck[1], q.neck[2]), neck_speed)?;
                let begun = Instant::now();
                while link.is_moving() {
                    wait_step(link, stop, begun, step_timeout, "the neck's move", &now)?;
                }
                link.start_eye_move([q.tilt, q.version, q.vergence].map(f64::to_degrees))?;
                while link.eyes_moving() {
                    wait_step(link, stop, begun, step_timeout, "the eyes' move", &now)?;
                }
                run.arrived(now());
            }
            EyesCommand::Grab { eye, after } => {
                let (reader, name) = match eye {
                    Eye::Left => (&cameras.left, "left"),
                    Eye::Right => (&cameras.right, "right"),
                };
                let begun = Instant::now();
                let mut seen_after = 0;
                let image = loop {
                    wait_step(link, stop, begun, step_timeout, "a camera frame", &now)?;
                    let mut got = None;
                    for event in reader.drain() {
                        match event {
                            StreamEvent::Data { at, items } if on_clock(at) >= after => {
                                seen_after += 1;
                                if seen_after >= 2 {
                                    got = Some(items);
                                }
                            }
                            StreamEvent::Data { .. } => {}
                            StreamEvent::Failed(e) => {
                                return Err(halt(
                                    link,
                                    EyesDriveError::Camera {
                                        eye: name,
                                        why: e.to_string(),
                                    },
                                ));
                            }
                        }
                    }
                    if let Some(image) = got {
                        break image;
                    }
                };
                let q = head_angles(link).ok_or_else(|| {
                    halt(
                        link,
                        EyesDriveError::Timeout("no eye encoder reading".into()),
                    )
                })?;
                let found = detect_board(&grey(&image), board, detect)
                    .map(|d| d.corners)
                    .map_err(|e| e.to_string());
                run.frame(q, found);
            }
        }
    }
}

/// One short wait inside a step: polls the link, honours a STOP, enforces the timeout.
fn wait_step(
    link: &mut YarpLink,
    stop: &AtomicBool,
    begun: Instant,
    timeout: Duration,
    what: &str,
    now: &dyn Fn() -> f64,
) -> Result<(), EyesDriveError> {
    if stop.load(Ordering::SeqCst) {
        let _ = link.stop();
        return Err(EyesDriveError::Stopped);
    }
    if begun.elapsed() > timeout {
        let _ = link.stop();
        return Err(EyesDriveError::Timeout(format!(
            "{what} took more than {} s",
            timeout.as_secs_f64()
        )));
    }
    std::thread::sleep(Duration::from_millis(5));
    link.poll(now())?;
    Ok(())
}
