//! `[model]`: the head's chain from the robot's URDF, the limits and speed that follow from
//! it, and where each of the chain, the limits and the speed came from.
//!
//! The facts the defaults rest on:
//! - the official iCub models (`icub-models` 3.2.0, the v2.5 to v2.7 heads) give the neck
//!   `neck_pitch` -0.698..0.384 rad (-40..22 degrees), `neck_roll` ±0.349 (±20), `neck_yaw`
//!   ±0.873 (±50); the older models' ranges are wider, so these bound every iCub;
//! - the iCub calibrators move the head at 10 deg/s (robots-configuration,
//!   `iCubGenova09/calibrators/head-calib.xml`: `velocityHome` 10 on every head joint,
//!   `startupVelocity` 10 on neck pitch and roll, 20 on yaw).

use headcal_core::urdf::{ChainSpec, Urdf, UrdfError, UrdfHead, UrdfLimitError};
use headcal_core::{JointLimits, Joints};
use serde::{Deserialize, Serialize};
use std::collections::BTreeMap;
use std::path::{Path, PathBuf};

/// The iCub calibrators' head speed (deg/s): the default speed limit.
pub const ICUB_SPEED_DEG_S: f64 = 10.0;
/// The neck's range in the official iCub models (degrees, true angles), pitch, roll, yaw.
pub const ICUB_NECK_RANGE_DEG: [[f64; 2]; 3] = [[-40.0, 22.0], [-20.0, 20.0], [-50.0, 50.0]];
/// The default margin kept inside a joint's range (degrees).
pub const DEFAULT_MARGIN_DEG: f64 = 2.0;
/// The default largest start-up offset expected (degrees).
pub const DEFAULT_MAX_OFFSET_DEG: f64 = 5.0;

/// Where the chain comes from (`[model]` in the robot configuration).
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct ModelSection {
    /// The robot's URDF, relative to the configuration file. An iCub's is
    /// `share/iCub/robots/<robot>/model.urdf` of the icub-models package.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub urdf: Option<PathBuf>,
    /// The link the neck sits on.
    pub base_link: String,
    /// The URDF's names of the three neck joints, in chain order (tilt, swing, pan). Their
    /// numbering on the robot's board stays in `joints.indices`.
    pub joints: [String; 3],
    /// The IMU's link (default: `head_imu_0`, else `imu_frame`).
    #[serde(skip_serializing_if = "Option::is_none")]
    pub imu_link: Option<String>,
    /// Angles (radians) of the joints between the URDF's root and the base link (the
    /// iCub's torso), where they are not at zero; the root's +z is up (REP 103).
    pub base_angles: BTreeMap<String, f64>,
    /// Margin kept inside the URDF's joint limits (radians; default 2 degrees).
    pub limit_margin: f64,
    /// The largest start-up offset expected on any joint (radians; default 5 degrees): the
    /// limits shrink by it too, so a head that far off stays inside its range.
    pub max_offset: f64,
}

impl Default for ModelSection {
    fn default() -> Self {
        let spec = ChainSpec::default();
        ModelSection {
            urdf: None,
            base_link: spec.base_link,
            joints: spec.joints,
            imu_link: None,
            base_angles: BTreeMap::new(),
            limit_margin: DEFAULT_MARGIN_DEG.to_radians(),
            max_offset: DEFAULT_MAX_OFFSET_DEG.to_radians(),
        }
    }
}

impl ModelSection {
    /// The chain this section asks of a URDF.
    pub fn chain_spec(&self) -> ChainSpec {
        ChainSpec {
            base_link: self.base_link.clone(),
            joints: self.joints.clone(),
            imu_link: self.imu_link.clone(),
            base_angles: self
                .base_angles
                .iter()
                .map(|(k, v)| (k.clone(), *v))
                .collect(),
        }
    }

    /// The built-in limits: the iCub's neck range shrunk by the margin and the offset.
    pub fn icub_limits(&self) -> JointLimits {
        let shrink = self.limit_margin + self.max_offset;
        let r = ICUB_NECK_RANGE_DEG
            .map(|[lo, hi]| [lo.to_radians() + shrink, hi.to_radians() - shrink]);
        JointLimits {
            min: Joints::new(r[0][0], r[1][0], r[2][0]),
            max: Joints::new(r[0][1], r[1][1], r[2][1]),
        }
    }
}

/// Where a value the bridge uses came from.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, Serialize)]
#[serde(rename_all = "lowercase")]
pub enum Source {
    /// headcal's built-in default (the paper's chain; the iCub's limits and speed).
    #[default]
    Builtin,
    /// Written in the configuration file.
    Config,
    /// From the URDF.
    Urdf,
}

/// What the configuration resolved to.
#[derive(Clone, Debug, Default, PartialEq)]
pub struct Resolved {
    /// The URDF read and the chain found in it.
    pub urdf: Option<(PathBuf, UrdfHead)>,
    /// The simulated head's own chain (`[sim] urdf`), when it differs from the model's.
    pub sim_head: Option<headcal_core::HeadModel>,
    pub head: Source,
    pub limits: Source,
    pub speed: Source,
    /// What the robot's own files gave (`icub_config`, `--icub-config`).
    pub icub: Option<Box<super::FromIcub>>,
}

/// Why `[model]` could not be resolved.
#[derive(Debug, thiserror::Error)]
pub enum ModelError {
    #[error("reading the URDF {path}: {error}")]
    Read { path: String, error: std::io::Error },
    #[error("the URDF {path}: {error}")]
    Urdf { path: String, error: UrdfError },
    #[error("limits from the URDF {path}: {error}")]
    Limits { path: String, error: UrdfLimitError },
    #[error("give the chain either as [model] urdf or as mount and joints.axes, not both")]
    Conflict,
    #[error(
        "{joint} limits [{min:.4}, {max:.4}] rad go past the URDF's {urdf_joint} range shrunk by the margin and the largest start-up offset, [{lo:.4}, {hi:.4}] rad"
    )]
    LimitsBeyondUrdf {
        joint: &'static str,
        urdf_joint: String,
        min: f64,
        max: f64,
        lo: f64,
        hi: f64,
    },
    #[error("[model] limit_margin and max_offset must be finite and within [0, 1] rad")]
    BadShrink,
}

/// Reads the URDF `path` and finds the chain `section` asks for.
pub fn read_urdf(path: &Path, section: &ModelSection) -> Result<UrdfHead, ModelError> {
    let shown = path.display().to_string();
    let text = std::fs::read_to_string(path).map_err(|error| ModelError::Read {
        path: shown.clone(),
        error,
    })?;
    Urdf::parse(&text)
        .and_then(|u| u.head_chain(&section.chain_spec()))
        .map_err(|error| ModelError::Urdf { path: shown, error })
}

/// The limits and speed a URDF head gives, checked against explicit ones: explicit limits
/// must stay inside the URDF's (shrunk); `None` where the configuration gave its own.
pub fn urdf_limits(
    head: &UrdfHead,
    path: &Path,
    section: &ModelSection,
    explicit: Option<&JointLimits>,
) -> Result<Option<JointLimits>, ModelError> {
    let derived = head.calibration_limits(section.limit_margin, section.max_offset);
    match (explicit, derived) {
        (None, d) => d.map(Some).map_err(|error| ModelError::Limits {
            path: path.display().to_string(),
            error,
        }),
        // The URDF gives no usable range (continuous joint): the explicit limits stand.
        (Some(_), Err(_)) => Ok(None),
        (Some(e), Ok(d)) => {
            for i in 0..3 {
                let (min, max) = (e.min.get(i), e.max.get(i));
                let (lo, hi) = (d.min.get(i), d.max.get(i));
                if min < lo - 1e-12 || max > hi + 1e-12 {
                    return Err(ModelError::LimitsBeyondUrdf {
                        joint: Joints::NAMES[i],
                        urdf_joint: head.joints[i].name.clone(),
                        min,
                        max,
                        lo,
                        hi,
                    });
                }
            }
            Ok(None)
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_built_in_limits_are_the_icub_range_shrunk() {
        let l = ModelSection::default().icub_limits();
        let deg = |j: Joints| j.to_degrees().to_array().map(|v| (v * 1e6).round() / 1e6);
        assert_eq!(deg(l.min), [-33.0, -13.0, -43.0]);
        assert_eq!(deg(l.max), [15.0, 13.0, 43.0]);
    }
}
