//! What the console refuses, typed: a field that cannot be used, and an action that may not
//! happen now. Each says why in words (the page shows it as it is); none is a bug of the
//! page. The shell turns them into text only where it shows them.

use super::fields::{MAX_SEED, MAX_TARGET_DEG};
use headcal_core::LimitError;
use headcal_core::extended::ModelError;
use headcal_core::presets::UnknownPreset;
use headcal_core::protocol::MAX_SAMPLES_PER_REQUEST;

/// A typed field's text that cannot be used, with the range allowed.
#[derive(Clone, Debug, PartialEq, thiserror::Error)]
pub enum FieldError {
    /// A true offset that is not a number within ±`max` degrees.
    #[error("{text:?}: a number from -{max:.0} to {max:.0} (degrees), or empty for random")]
    Truth {
        /// The text typed.
        text: String,
        /// The largest offset taken (degrees).
        max: f64,
    },
    /// Samples per pose that are not a whole number from 1 to the bridge's largest request.
    #[error("{0:?}: a whole number from 1 to {MAX_SAMPLES_PER_REQUEST}")]
    Samples(String),
    /// A seed that is not a whole number from 0 to [`MAX_SEED`].
    #[error("{0:?}: a whole number from 0 to {MAX_SEED}")]
    Seed(String),
    /// A target that is not a number above 0 and at most [`MAX_TARGET_DEG`].
    #[error(
        "{0:?}: a number above 0 and at most {MAX_TARGET_DEG} (degrees), or empty for K samples at every pose"
    )]
    Target(String),
    /// An IMU preset the core does not know.
    #[error(transparent)]
    Preset(#[from] UnknownPreset),
    /// A model set that does not parse.
    #[error(transparent)]
    Model(#[from] ModelError),
}

/// Why the console did not do what was asked.
#[derive(Clone, Debug, PartialEq, thiserror::Error)]
pub enum AppError {
    /// Not allowed now: the check that refused it, in its words (not connected, only
    /// observing, the IMU not still, a confirmation missing, a result of another session).
    #[error("{0}")]
    Blocked(String),
    /// Something is under way (a run, a verify) that must finish or be aborted first.
    #[error("{0}")]
    Busy(&'static str),
    /// A move the page halted has not stopped yet.
    #[error("wait: the head is still stopping")]
    Stopping,
    /// A typed field in error.
    #[error("{field}: {error}")]
    Field {
        /// The field's name as the page shows it (`samples/pose`, `target`).
        field: &'static str,
        /// What is wrong with it.
        error: FieldError,
    },
    /// The model set cannot be fitted for this robot's IMU.
    #[error("model: {0}")]
    Model(#[from] ModelError),
    /// There is no estimate to verify or apply.
    #[error("no estimate to verify")]
    NoEstimate,
    /// The estimated zero pose is outside the joint limits: nothing moves there.
    #[error("the zero pose is outside the limits: {0}")]
    ZeroOutsideLimits(#[from] LimitError),
}
