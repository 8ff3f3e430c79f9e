//! What a calibration tells its driver: one event per pose, and the final report.

use super::Verdict;
use super::determinacy::{Joint, UndeterminedJoint, determined_part};
use crate::extended::ModelReport;
use crate::{Joints, Method, PoseMeasurement};
use serde::{Deserialize, Serialize};

/// The entries of `GRS` the paper tracks in its Table III. `r13`, `r23` need the full matrix.
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
pub struct SensorEntries {
    /// `R31`: the up direction's x in the sensor frame.
    pub r31: f64,
    /// `R32`: the up direction's y in the sensor frame.
    pub r32: f64,
    /// `R13`, with the full matrix only.
    pub r13: Option<f64>,
    /// `R23`, with the full matrix only.
    pub r23: Option<f64>,
    /// `R33`: the up direction's z in the sensor frame.
    pub r33: f64,
}

impl SensorEntries {
    /// The entries of a pose's mean measurement.
    pub fn of(m: &PoseMeasurement) -> Self {
        let (r13, r23) = match m.orientation {
            Some(o) => (Some(o[0][2]), Some(o[1][2])),
            None => (None, None),
        };
        SensorEntries {
            r31: m.up[0],
            r32: m.up[1],
            r13,
            r23,
            r33: m.up[2],
        }
    }
}

/// One pose measured, and what the method made of it.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct IterationEvent {
    /// Pose index: 0 is the start pose.
    pub iteration: usize,
    /// Mean encoders while sampling (radians).
    pub encoders: Joints,
    /// Table III's entries at this pose.
    pub entries: SensorEntries,
    /// Upright residual (head-frame up, first two components); zero when upright.
    pub residual: [f64; 2],
    /// The residual's Euclidean norm.
    pub residual_norm: f64,
    /// The method's current estimate of the offsets.
    pub estimate: Option<Joints>,
    /// Its 1-sigma uncertainty, where the method computes one.
    pub sigma: Option<Joints>,
    /// The Cramér-Rao bound's 1-sigma for the poses visited so far, at the estimate.
    pub bound: Option<Joints>,
    /// Where the method moves next, if anywhere.
    pub next: Option<Joints>,
    /// How the calibration stands after this pose.
    pub verdict: Verdict,
    /// Moves commanded so far.
    pub moves: usize,
    /// Driver's clock at the last sample.
    pub time: f64,
    /// Samples averaged at this pose.
    #[serde(default)]
    pub samples: usize,
    /// Robot-seconds spent so far: from the first input to this pose's last sample.
    #[serde(default)]
    pub robot_seconds: f64,
    /// Why `sigma` and `bound` are withheld (`None`) at this pose, when they are: too few
    /// poses for the parameters, or poses that do not separate them yet
    /// ([`uncertainty_withheld`](super::uncertainty_withheld)).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub uncertainty_withheld: Option<String>,
    /// Joints the poses so far cannot determine: their estimate means nothing yet.
    #[serde(default, skip_serializing_if = "Vec::is_empty")]
    pub undetermined: Vec<UndeterminedJoint>,
    /// Robot-seconds this pose waited for the head to be still after its move (the
    /// stillness gate; 0 without it).
    #[serde(default)]
    pub wait_s: f64,
}

/// The outcome of one calibration (serde: the console's download and the CLI's `--json`).
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct CalibrationReport {
    /// The method that ran.
    pub method: Method,
    /// How the calibration ended, with its reason.
    pub verdict: Verdict,
    /// Start-up offsets `theta0`: true angle = encoder + offset (radians). `None` when the
    /// procedure stopped before any estimate.
    pub offsets: Option<Joints>,
    /// 1-sigma uncertainty of the offsets, where the method computes one.
    pub sigma: Option<Joints>,
    /// The Cramér-Rao bound's 1-sigma for the poses visited, at the estimate.
    pub bound: Option<Joints>,
    /// Encoder displacement of the true zero pose (`-offsets`).
    pub zero_pose: Option<Joints>,
    /// The body's azimuth, when the full matrix was used.
    pub psi: Option<f64>,
    /// Poses measured (the start pose included).
    pub iterations: usize,
    /// Moves commanded (the chain check's excluded).
    pub moves: usize,
    /// IMU samples accepted.
    pub samples: usize,
    /// IMU samples refused by validation ([`Validation`](crate::Validation)).
    pub rejected_samples: usize,
    /// Driver's time from the first input to the last (robot time spent).
    pub robot_seconds: f64,
    /// Upright residual norm at each pose.
    pub residual_history: Vec<f64>,
    /// Every pose's averaged measurement, for replay.
    pub poses: Vec<PoseMeasurement>,
    /// The chain check before the method, when it ran (its poses are not in `poses`, its
    /// moves not in `moves`).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub chain_check: Option<super::ChainCheckReport>,
    /// With an extended model: the error sources with their sigmas, what the poses could
    /// and could not separate, what was not estimated, and the chest assumption's effect.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub model: Option<ModelReport>,
    /// Joints whose offset the data cannot determine: they must not be applied; the others
    /// can be, alone ([`CalibrationReport::applicable_offsets`]).
    #[serde(default, skip_serializing_if = "Vec::is_empty")]
    pub undetermined: Vec<UndeterminedJoint>,
    /// The run ended before its method finished (aborted, stopped by a fault, or out of
    /// budget): `offsets` and `sigma`, if any, are a partial result.
    #[serde(default)]
    pub partial: bool,
    /// Why `sigma` and `bound` are withheld (`None`), when they are (see
    /// [`IterationEvent::uncertainty_withheld`]).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub uncertainty_withheld: Option<String>,
    /// The 1-sigma on each offset the time-optimal design aimed for (radians), when it chose
    /// the poses ([`MethodConfig::time_optimal`](crate::MethodConfig::time_optimal)).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub target_sigma: Option<f64>,
}

impl CalibrationReport {
    /// Whether the data determine `joint`'s offset.
    pub fn is_determined(&self, joint: Joint) -> bool {
        !self.undetermined.iter().any(|u| u.joint == joint)
    }

    /// The offsets that may be applied: every undetermined joint's left at zero (its zero
    /// is not touched). `None` without offsets, or when no joint is determined.
    pub fn applicable_offsets(&self) -> Option<Joints> {
        determined_part(self.offsets?, &self.undetermined)
    }

    /// The undetermined joints in words, one sentence ("pan cannot be determined from these
    /// poses (…)"), or `None` when every joint is determined.
    pub fn undetermined_words(&self) -> Option<String> {
        (!self.undetermined.is_empty()).then(|| {
            self.undetermined
                .iter()
                .map(ToString::to_string)
                .collect::<Vec<_>>()
                .join("; ")
        })
    }
}

impl CalibrationReport {
    /// Robot-seconds the poses waited for the head to be still (the stillness gate), part
    /// of [`CalibrationReport::robot_seconds`].
    pub fn wait_seconds(&self) -> f64 {
        self.poses.iter().map(|p| p.wait_s).sum()
    }
}
