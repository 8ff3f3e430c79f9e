//! IMU readings: the two kinds the core understands, their validation, and the average of
//! the K samples taken at one pose.

use crate::{JointLimits, Joints, LimitError};
use nalgebra::{Matrix3, Vector3};
use serde::{Deserialize, Serialize};

/// Which quantity an IMU reports.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum ImuKind {
    /// A full orientation matrix `GRS` (Xsens-like, as in the paper).
    #[default]
    Orientation,
    /// An accelerometer's specific force in the sensor frame; gives row 3 once normalised.
    Accelerometer,
}

/// One IMU sample.
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
#[serde(tag = "kind", rename_all = "snake_case")]
pub enum ImuReading {
    /// `GRS`, row-major.
    Orientation {
        /// The rows of `GRS` (dimensionless, a rotation up to noise).
        matrix: [[f64; 3]; 3],
    },
    /// Specific force in the sensor frame, m/s² (at rest: `+g` times the up direction).
    SpecificForce {
        /// The force along the sensor's x, y, z (m/s²).
        force: [f64; 3],
    },
}

impl ImuReading {
    /// An orientation reading from the matrix `GRS`.
    pub fn from_matrix(m: &Matrix3<f64>) -> Self {
        ImuReading::Orientation {
            matrix: [
                [m[(0, 0)], m[(0, 1)], m[(0, 2)]],
                [m[(1, 0)], m[(1, 1)], m[(1, 2)]],
                [m[(2, 0)], m[(2, 1)], m[(2, 2)]],
            ],
        }
    }

    /// The kind of IMU that gives this reading.
    pub fn kind(&self) -> ImuKind {
        match self {
            ImuReading::Orientation { .. } => ImuKind::Orientation,
            ImuReading::SpecificForce { .. } => ImuKind::Accelerometer,
        }
    }

    /// The up direction in the sensor frame (row 3 of `GRS`, or the normalised force).
    pub fn up(&self) -> Vector3<f64> {
        match self {
            ImuReading::Orientation { matrix } => Vector3::from(matrix[2]),
            ImuReading::SpecificForce { force } => Vector3::from(*force).normalize(),
        }
    }

    /// `GRS` as a matrix; `None` for an accelerometer's reading.
    pub fn matrix(&self) -> Option<Matrix3<f64>> {
        match self {
            ImuReading::Orientation { matrix } => Some(Matrix3::from_fn(|r, c| matrix[r][c])),
            ImuReading::SpecificForce { .. } => None,
        }
    }
}

/// A reading or observation that validation refuses. Each says what was wrong with the data;
/// none is the core's bug.
#[derive(Clone, Debug, PartialEq, thiserror::Error)]
pub enum ImuError {
    /// A component is NaN or infinite.
    #[error("IMU reading has a non-finite value")]
    NotFinite,
    /// The matrix is too far from a rotation to be one with noise.
    #[error(
        "IMU matrix is not a rotation: |RᵀR − I| = {orthogonality:.3} (tolerance {tolerance:.3}), det = {determinant:.3}"
    )]
    NotRotation {
        /// The Frobenius norm of `RᵀR − I`.
        orthogonality: f64,
        /// The matrix's determinant.
        determinant: f64,
        /// The largest orthogonality accepted ([`Validation::orthogonality_tolerance`]).
        tolerance: f64,
    },
    /// The specific force is too weak or too strong to be gravity at rest.
    #[error("implausible acceleration {magnitude:.3} m/s² (expected {min:.1} to {max:.1} at rest)")]
    ImplausibleAcceleration {
        /// The force's magnitude (m/s²).
        magnitude: f64,
        /// The smallest magnitude accepted (m/s², [`Validation::gravity_range`]).
        min: f64,
        /// The largest magnitude accepted (m/s²).
        max: f64,
    },
    /// The reading is of another kind than the procedure was configured for.
    #[error("expected a {expected:?} reading, got {got:?}")]
    WrongKind {
        /// The kind the procedure was configured for.
        expected: ImuKind,
        /// The kind of the reading.
        got: ImuKind,
    },
    /// The encoders that came with it are outside the joint limits or not finite.
    #[error("encoders: {0}")]
    Encoders(#[from] LimitError),
}

/// Tolerances of the validation. The defaults accept every sample of the paper's noise model
/// (variance 0.0034 per entry) and refuse what no noisy rotation can be.
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
pub struct Validation {
    /// Largest Frobenius norm of `RᵀR − I` accepted. Paper noise gives about 0.29 on average.
    pub orthogonality_tolerance: f64,
    /// Accepted range of the determinant.
    pub determinant_range: (f64, f64),
    /// Accepted range of the specific force's magnitude at rest, m/s².
    pub gravity_range: (f64, f64),
    /// Slack allowed on the encoders beyond the commanded limits (radians), for quantisation
    /// and tracking error.
    pub encoder_slack: f64,
}

impl Default for Validation {
    fn default() -> Self {
        Validation {
            orthogonality_tolerance: 0.9,
            determinant_range: (0.4, 1.6),
            gravity_range: (7.0, 12.5),
            encoder_slack: 0.05,
        }
    }
}

impl Validation {
    /// Checks one reading.
    pub fn check(&self, reading: &ImuReading) -> Result<(), ImuError> {
        match reading {
            ImuReading::Orientation { matrix } => {
                if matrix.iter().flatten().any(|v| !v.is_finite()) {
                    return Err(ImuError::NotFinite);
                }
                let m = Matrix3::from_fn(|r, c| matrix[r][c]);
                let orthogonality = (m.transpose() * m - Matrix3::identity()).norm();
                let determinant = m.determinant();
                let (lo, hi) = self.determinant_range;
                if orthogonality > self.orthogonality_tolerance || !(lo..=hi).contains(&determinant)
                {
                    return Err(ImuError::NotRotation {
                        orthogonality,
                        determinant,
                        tolerance: self.orthogonality_tolerance,
                    });
                }
            }
            ImuReading::SpecificForce { force } => {
                if force.iter().any(|v| !v.is_finite()) {
                    return Err(ImuError::NotFinite);
                }
                let magnitude = Vector3::from(*force).norm();
                let (min, max) = self.gravity_range;
                if !(min..=max).contains(&magnitude) {
                    return Err(ImuError::ImplausibleAcceleration {
                        magnitude,
                        min,
                        max,
                    });
                }
            }
        }
        Ok(())
    }

    /// Checks encoders against the limits, with the slack.
    pub fn check_encoders(&self, encoders: Joints, limits: &JointLimits) -> Result<(), ImuError> {
        let slack = Joints::splat(self.encoder_slack);
        let widened = JointLimits {
            min: limits.min - slack,
            max: limits.max + slack,
        };
        widened.check(encoders).map_err(ImuError::from)
    }
}

/// The average of the samples taken at one pose: what every estimator consumes.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct PoseMeasurement {
    /// Mean encoder displacement while sampling (radians).
    pub encoders: Joints,
    /// Mean up direction in the sensor frame (row 3 of `GRS`; unit-normalised for an
    /// accelerometer).
    pub up: [f64; 3],
    /// Mean `GRS`, row-major, when the IMU gives the full matrix.
    pub orientation: Option<[[f64; 3]; 3]>,
    /// Mean specific force (m/s², not normalised), when the IMU is an accelerometer: the
    /// extended model's bias and scale need the force itself, not only its direction.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub force: Option<[f64; 3]>,
    /// How many samples were averaged.
    pub samples: usize,
    /// RMS over the entries of the samples' standard deviation (0 for one sample).
    pub spread: f64,
    /// Time of the last sample (seconds, the driver's clock).
    pub time: f64,
    /// Seconds the pose waited, after its move ended, for the head to be still (the
    /// stillness gate; 0 without it).
    #[serde(default)]
    pub wait_s: f64,
}

impl PoseMeasurement {
    /// The mean up direction as a vector (sensor frame, unit length up to noise).
    pub fn up_vector(&self) -> Vector3<f64> {
        Vector3::from(self.up)
    }

    /// The mean `GRS` as a matrix, when the IMU gives the full matrix.
    pub fn orientation_matrix(&self) -> Option<Matrix3<f64>> {
        self.orientation.map(|m| Matrix3::from_fn(|r, c| m[r][c]))
    }

    /// A noiseless-style measurement built directly from values (used by tests and replays).
    pub fn new(encoders: Joints, reading: &ImuReading, time: f64) -> Self {
        let mut acc = PoseAccumulator::new(reading.kind());
        acc.push(encoders, reading, time);
        acc.finish().expect("one sample")
    }
}

/// Running sums of the samples at one pose.
#[derive(Clone, Debug)]
pub struct PoseAccumulator {
    kind: ImuKind,
    n: usize,
    encoders: Joints,
    sum: [f64; 9],
    sum_sq: [f64; 9],
    force_sum: [f64; 3],
    time: f64,
}

impl PoseAccumulator {
    /// An empty accumulator for readings of `kind`.
    pub fn new(kind: ImuKind) -> Self {
        PoseAccumulator {
            kind,
            n: 0,
            encoders: Joints::ZERO,
            sum: [0.0; 9],
            sum_sq: [0.0; 9],
            force_sum: [0.0; 3],
            time: 0.0,
        }
    }

    /// How many samples were pushed.
    pub fn len(&self) -> usize {
        self.n
    }

    /// Whether no sample was pushed yet.
    pub fn is_empty(&self) -> bool {
        self.n == 0
    }

    /// Adds a validated sample. Readings of the wrong kind are the caller's to refuse first.
    pub fn push(&mut self, encoders: Joints, reading: &ImuReading, time: f64) {
        let values: [f64; 9] = match reading {
            ImuReading::Orientation { matrix } => {
                let mut v = [0.0; 9];
                for (i, x) in matrix.iter().flatten().enumerate() {
                    v[i] = *x;
                }
                v
            }
            ImuReading::SpecificForce { force } => {
                for (sum, f) in self.force_sum.iter_mut().zip(force) {
                    *sum += f;
                }
                let up = reading.up();
                [0.0, 0.0, 0.0, 0.0, 0.0, 0.0, up.x, up.y, up.z]
            }
        };
        for ((sum, sum_sq), v) in self.sum.iter_mut().zip(&mut self.sum_sq).zip(values) {
            *sum += v;
            *sum_sq += v * v;
        }
        self.encoders = self.encoders + encoders;
        self.n += 1;
        self.time = time;
    }

    /// The mean; `None` with no samples.
    pub fn finish(&self) -> Option<PoseMeasurement> {
        if self.n == 0 {
            return None;
        }
        let n = self.n as f64;
        let mean: Vec<f64> = self.sum.iter().map(|s| s / n).collect();
        let entries: &[usize] = match self.kind {
            ImuKind::Orientation => &[0, 1, 2, 3, 4, 5, 6, 7, 8],
            ImuKind::Accelerometer => &[6, 7, 8],
        };
        let spread = if self.n > 1 {
            let var: f64 = entries
                .iter()
                .map(|&i| ((self.sum_sq[i] - n * mean[i] * mean[i]) / (n - 1.0)).max(0.0))
                .sum::<f64>()
                / entries.len() as f64;
            var.sqrt()
        } else {
            0.0
        };
        let mut up = [mean[6], mean[7], mean[8]];
        if self.kind == ImuKind::Accelerometer {
            let v = Vector3::from(up).normalize();
            up = [v.x, v.y, v.z];
        }
        let orientation = (self.kind == ImuKind::Orientation).then(|| {
            [
                [mean[0], mean[1], mean[2]],
                [mean[3], mean[4], mean[5]],
                [mean[6], mean[7], mean[8]],
            ]
        });
        let force = (self.kind == ImuKind::Accelerometer).then(|| self.force_sum.map(|f| f / n));
        Some(PoseMeasurement {
            encoders: self.encoders * (1.0 / n),
            up,
            orientation,
            force,
            samples: self.n,
            spread,
            time: self.time,
            wait_s: 0.0,
        })
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::rng::Rng;
    use crate::{HeadModel, NoiseModel};
    #[cfg(target_arch = "wasm32")]
    use wasm_bindgen_test::wasm_bindgen_test as test;

    #[test]
    fn paper_noise_passes_validation_and_garbage_does_not() {
        let v = Validation::default();
        let model = HeadModel::icub();
        let noise = NoiseModel::paper();
        let mut rng = Rng::new(11);
        let mut worst: f64 = 0.0;
        for _ in 0..100_000 {
            let q = Joints::new(rng.uniform(-1.0, 1.0), rng.uniform(-1.0, 1.0), 0.3);
            let m = noise.corrupt_matrix(&model.sensor_rotation(q, 0.5), &mut rng);
            let r = ImuReading::from_matrix(&m);
            let orth = (m.transpose() * m - Matrix3::identity()).norm();
            worst = worst.max(orth);
            assert!(v.check(&r).is_ok(), "noisy rotation refused: {orth}");
        }
        assert!(worst < v.orthogonality_tolerance);
        let scaled = ImuReading::from_matrix(&(Matrix3::identity() * 2.0));
        assert!(matches!(
            v.check(&scaled),
            Err(ImuError::NotRotation { .. })
        ));
        let reflection =
            ImuReading::from_matrix(&Matrix3::from_diagonal(&Vector3::new(1.0, 1.0, -1.0)));
        assert!(matches!(
            v.check(&reflection),
            Err(ImuError::NotRotation { .. })
        ));
        let mut nan = Matrix3::identity();
        nan[(1, 2)] = f64::NAN;
        assert_eq!(
            v.check(&ImuReading::from_matrix(&nan)),
            Err(ImuError::NotFinite)
        );
        let zero = ImuReading::SpecificForce {
            force: [0.0, 0.0, 0.0],
        };
        assert!(matches!(
            v.check(&zero),
            Err(ImuError::ImplausibleAcceleration { .. })
        ));
        let inf = ImuReading::SpecificForce {
            force: [0.0, f64::INFINITY, 9.8],
        };
        assert_eq!(v.check(&inf), Err(ImuError::NotFinite));
        let ok = ImuReading::SpecificForce {
            force: [0.1, -0.2, 9.8],
        };
        assert!(v.check(&ok).is_ok());
    }

    #[test]
    fn encoders_outside_limits_are_refused() {
        let v = Validation::default();
        let l = JointLimits::paper();
        assert!(v.check_encoders(Joints::new(1.02, 0.0, 0.0), &l).is_ok());
        assert!(v.check_encoders(Joints::new(1.2, 0.0, 0.0), &l).is_err());
        assert!(
            v.check_encoders(Joints::new(0.0, f64::NAN, 0.0), &l)
                .is_err()
        );
    }

    #[test]
    fn averaging_gives_mean_and_spread() {
        let mut acc = PoseAccumulator::new(ImuKind::Accelerometer);
        for z in [9.0, 10.0, 11.0] {
            acc.push(
                Joints::new(0.1, 0.0, 0.0),
                &ImuReading::SpecificForce {
                    force: [0.0, 0.0, z],
                },
                z,
            );
        }
        let m = acc.finish().unwrap();
        assert_eq!(m.samples, 3);
        assert_eq!(m.up, [0.0, 0.0, 1.0]);
        assert!((m.encoders.tilt - 0.1).abs() < 1e-15);
        assert!(m.orientation.is_none());
        assert_eq!(m.force, Some([0.0, 0.0, 10.0]));
        assert_eq!(m.time, 11.0);
    }
}
