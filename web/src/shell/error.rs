//! Why a control of the page did not do what was pressed: the app's refusal, the link's,
//! the browser's. Said once, in the log, by [`super::Inner::ui`]; turned into a `JsValue`
//! only where a `#[wasm_bindgen]` function returns one.

use crate::app::AppError;
use crate::live::BridgeUrlError;
use crate::live::SessionError;

/// A control's failure.
#[derive(Clone, Debug, PartialEq, thiserror::Error)]
pub enum ShellError {
    /// The console's state refused it (see [`AppError`]).
    #[error(transparent)]
    App(#[from] AppError),
    /// The bridge's link refused it.
    #[error(transparent)]
    Link(#[from] SessionError),
    /// The bridge address typed cannot be a bridge's socket.
    #[error(transparent)]
    Url(#[from] BridgeUrlError),
    /// Connect without a control token.
    #[error(
        "no control token: paste the one `headcal serve` printed (its URL ends in ?token=…), or press Watch only to observe"
    )]
    NoToken,
    /// An export before any result.
    #[error("no report yet")]
    NoReport,
    /// The iCub file's download before the robot's file was chosen.
    #[error("choose the robot's head-calib.xml first")]
    NoCalibFile,
    /// The browser refused the download (its reason).
    #[error("download failed: {0}")]
    Download(String),
    /// The page has no window or document (not in a browser tab).
    #[error("no {0}")]
    NoPage(&'static str),
    /// A file the browser read is not text, or could not be read (its reason).
    #[error("{0}")]
    FileRead(String),
    /// A `data-action` the shell does not know (the template's bug).
    #[error("unknown action {0:?} (a button of the page names no action)")]
    UnknownAction(String),
}
