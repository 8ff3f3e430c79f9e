//! The eyes' offsets as the calibrator's `calibrationDelta` of head joints 3-5 (issue 21).
//!
//! An iCub head's joints 3, 4, 5 are eyes tilt, eyes version and eyes vergence, but version
//! and vergence are not motors: the board forms them from the two eye motors by the
//! coupling matrix of its mechanicals file, `<param name="matrixM2J">` (joints = M2J ·
//! motors; e.g. robots-configuration f3caa03b, `iCubGenova11/hardware/mechanicals/
//! head-eb21-j2_5-mec.xml`: version = (m4 + m5)/2, vergence = m5 − m4; 6 other robots, e.g.
//! `robots-icebox/iCubMoscow01`, have vergence = (m5 − m4)/2; read it, never assume it).
//!
//! **What a delta does, joint by joint** (the same chain of sources as the neck's, see
//! [`super::icub_calib`]): the calibrator adds `calibrationDelta` to `calibrationZero`
//! (icub-main 24c1a003, `parametricCalibratorEth.cpp`, `paramZero += …`), which
//! `embObjMotionControl.cpp` converts with joint `j`'s factor for every calibration type
//! (`calibrationZero = posA2E(paramZero, j)`). The firmware then applies it where the type
//! calibrates (icub-firmware b4299211, `embobj/plus/mc/JointSet.c`, `JointSet_calibrate`):
//! - type 12 (absolute sensor, the eyes' tilt and the neck): at the **joint**'s encoder,
//!   `zero += calibrationDelta`, `position = … − zero` (`AbsEncoder.c`);
//! - type 5 (hard stops, the eye motors: head-calib.xml's own comment "j4 is right-eye, j5
//!   is left-eye"): at **motor** `j`, `Motor_calibrate_moving2Hardstop(motor + j, …,
//!   final_pos − calibrationZero)`, and at the stop `pos_calib_offset = pos_fbk − zero`
//!   (`Motor.c`), so the motor then reads `final_pos − (calibrationZero + delta)`.
//!
//! Either way raising entry `j` by `d` lowers what `j` reads by `d`: joint `j`'s reading for
//! type 12, motor `j`'s for type 5. With motors, the joints read `M2J ·` the motors, so a
//! change `Δm` of the two motors' deltas changes the version and vergence readings by
//! `−M2J · Δm`.
//!
//! **headcal's result in those terms**: the eyes' chain angles are `q = e + θ` (`e` the
//! joints as the robot reads them, with sign +1), so their readings are `θ` short of the
//! truth; the reading must rise by `θ`. For tilt (type 12) the delta changes by `−θ`, as
//! the neck's; for the eye motors `−M2J · Δm = θ_vv`, so `Δm = −M2J⁻¹ · θ_vv`.

use super::number::quantise;

/// The calibration types whose delta acts at the joint (read in the firmware).
pub const JOINT_LEVEL_TYPES: [u8; 2] = [3, 12];
/// The calibration types whose delta acts at the motor (read in the firmware).
pub const MOTOR_LEVEL_TYPES: [u8; 1] = [5];

/// The eyes' start-up offsets in headcal's sense (`q = e + θ`), radians.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct EyeOffsets {
    /// Eyes tilt (head joint 3).
    pub tilt: f64,
    /// Eyes version (head joint 4).
    pub version: f64,
    /// Eyes vergence (head joint 5).
    pub vergence: f64,
}

/// How joints 3-5 are calibrated on this robot, read from its own files.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct EyeCalibration {
    /// `calibrationType` of head joints 3, 4 and 5 (head-calib.xml).
    pub types: [u8; 3],
    /// The block of `matrixM2J` that forms version and vergence (joints 4, 5) from the
    /// two eye motors (4, 5): `[[v_m4, v_m5], [g_m4, g_m5]]`.
    pub m2j: [[f64; 2]; 2],
}

/// Why the eyes' deltas cannot be computed. Nothing is written in any of these cases.
#[derive(Clone, Debug, PartialEq, thiserror::Error)]
pub enum EyeDeltaError {
    /// A calibration type whose use of the delta was not read in the firmware.
    #[error(
        "head joint {joint} has calibrationType {kind}, whose use of calibrationDelta headcal \
         has not checked in the firmware (joint-level: 3, 12; motor-level: 5)"
    )]
    UncheckedType {
        /// The head joint (3, 4 or 5).
        joint: usize,
        /// Its calibration type.
        kind: u8,
    },
    /// Version and vergence calibrated differently (one at the joint, one at the motor).
    #[error(
        "eyes version and vergence are calibrated differently (types {0} and {1}): headcal \
         cannot split their offsets between the motors"
    )]
    MixedLevels(u8, u8),
    /// The coupling cannot be inverted: the motors are not determined by the joints.
    #[error("the eyes' matrixM2J block {0:?} is singular or not finite")]
    SingularCoupling([[f64; 2]; 2]),
    /// An offset is not a finite number.
    #[error("the eyes' offsets are not finite")]
    NotFinite,
}

/// Reads `<param name="matrixM2J">`'s numbers (whitespace-separated, `+` allowed) as a
/// square matrix, row by row.
pub fn parse_matrix(text: &str) -> Result<Vec<Vec<f64>>, String> {
    let values: Vec<f64> = text
        .split_whitespace()
        .map(|t| {
            t.trim_start_matches('+')
                .parse::<f64>()
                .map_err(|_| format!("{t:?} is not a number"))
        })
        .collect::<Result<_, _>>()?;
    let n = (values.len() as f64).sqrt().round() as usize;
    if n == 0 || n * n != values.len() || values.iter().any(|v| !v.is_finite()) {
        return Err(format!(
            "{} numbers do not make a square matrix of finite numbers",
            values.len()
        ));
    }
    Ok(values.chunks(n).map(<[f64]>::to_vec).collect())
}

/// The change of `calibrationDelta` for head joints 3, 4, 5 (degrees, quantised to 0.001°
/// like the neck's) that makes the robot read the eyes' true angles.
pub fn eye_delta_correction(
    offsets: EyeOffsets,
    calibration: &EyeCalibration,
) -> Result<[f64; 3], EyeDeltaError> {
    let th = [offsets.tilt, offsets.version, offsets.vergence];
    if th.iter().any(|t| !t.is_finite()) {
        return Err(EyeDeltaError::NotFinite);
    }
    for (k, &kind) in calibration.types.iter().enumerate() {
        if !JOINT_LEVEL_TYPES.contains(&kind) && !MOTOR_LEVEL_TYPES.contains(&kind) {
            return Err(EyeDeltaError::UncheckedType { joint: 3 + k, kind });
        }
    }
    let deg = th.map(f64::to_degrees);
    let tilt = -deg[0];
    let [t4, t5] = [calibration.types[1], calibration.types[2]];
    let motor = |t: u8| MOTOR_LEVEL_TYPES.contains(&t);
    let (d4, d5) = match (motor(t4), motor(t5)) {
        // Both at the joints: each joint's own, as the neck's.
        (false, false) => (-deg[1], -deg[2]),
        (true, true) => {
            let m = calibration.m2j;
            let det = m[0][0] * m[1][1] - m[0][1] * m[1][0];
            if !det.is_finite() || det.abs() < 1e-9 {
                return Err(EyeDeltaError::SingularCoupling(m));
            }
            // Δm = −M2J⁻¹ · (version, vergence).
            let (v, g) = (deg[1], deg[2]);
            (
                -(m[1][1] * v - m[0][1] * g) / det,
                -(-m[1][0] * v + m[0][0] * g) / det,
            )
        }
        _ => return Err(EyeDeltaError::MixedLevels(t4, t5)),
    };
    Ok([quantise(tilt), quantise(d4), quantise(d5)])
}

#[cfg(test)]
mod tests;
