//! The eyes' deltas held against the firmware's forward rule, simulated here without the
//! inverse the export uses: readings lowered by each delta, version and vergence formed as
//! `M2J ·` the motors' readings. Applying the exported change must make the robot read true
//! angles, for both couplings found in robots-configuration.

use super::*;
use crate::rng::Rng;

/// iCubGenova11 (and 20 others): version = (m4 + m5)/2, vergence = m5 − m4.
const GENOVA11: [[f64; 2]; 2] = [[0.5, 0.5], [-1.0, 1.0]];
/// iCubMoscow01 (and 5 others): vergence = (m5 − m4)/2.
const MOSCOW01: [[f64; 2]; 2] = [[0.5, 0.5], [-0.5, 0.5]];

/// What the robot reads (degrees: tilt, version, vergence) with deltas `d` (joints 3-5),
/// true angles `tilt`, motors `m`, and start-up biases `bt` (tilt) and `bm` (motors).
fn readings(
    types: [u8; 3],
    m2j: [[f64; 2]; 2],
    truth: (f64, [f64; 2]),
    bias: (f64, [f64; 2]),
    d: [f64; 3],
) -> [f64; 3] {
    let (tilt, m) = truth;
    let (bt, bm) = bias;
    let tilt_read = tilt + bt - d[0];
    if types[1] == 5 {
        // At the motors: each motor reads lower by its delta, then M2J forms the joints.
        let mr = [m[0] + bm[0] - d[1], m[1] + bm[1] - d[2]];
        [
            tilt_read,
            m2j[0][0] * mr[0] + m2j[0][1] * mr[1],
            m2j[1][0] * mr[0] + m2j[1][1] * mr[1],
        ]
    } else {
        // At the joints: the joints' true angles plus their own biases, minus the deltas.
        let j = [
            m2j[0][0] * m[0] + m2j[0][1] * m[1],
            m2j[1][0] * m[0] + m2j[1][1] * m[1],
        ];
        [tilt_read, j[0] + bm[0] - d[1], j[1] + bm[1] - d[2]]
    }
}

fn true_joints(m2j: [[f64; 2]; 2], truth: (f64, [f64; 2])) -> [f64; 3] {
    let (tilt, m) = truth;
    [
        tilt,
        m2j[0][0] * m[0] + m2j[0][1] * m[1],
        m2j[1][0] * m[0] + m2j[1][1] * m[1],
    ]
}

#[test]
fn the_exported_deltas_make_the_robot_read_true_angles() {
    let mut rng = Rng::new(21);
    for m2j in [GENOVA11, MOSCOW01] {
        for types in [[12, 5, 5], [12, 12, 12], [3, 5, 5]] {
            for _ in 0..200 {
                let mut u = |s: f64| rng.uniform(-s, s);
                let truth = (u(20.0), [u(25.0), u(25.0)]);
                let bias = (u(8.0), [u(8.0), u(8.0)]);
                let old = [u(10.0), u(10.0), u(10.0)];
                // headcal's offsets: q = e + θ, so θ = truth − reading (radians).
                let read = readings(types, m2j, truth, bias, old);
                let want = true_joints(m2j, truth);
                let th: [f64; 3] = std::array::from_fn(|k| (want[k] - read[k]).to_radians());
                let offsets = EyeOffsets {
                    tilt: th[0],
                    version: th[1],
                    vergence: th[2],
                };
                let calibration = EyeCalibration { types, m2j };
                let change = eye_delta_correction(offsets, &calibration).unwrap();
                let new: [f64; 3] = std::array::from_fn(|k| old[k] + change[k]);
                let after = readings(types, m2j, truth, bias, new);
                for k in 0..3 {
                    // The change is quantised to 0.001°; through M2J at most 2 of them add.
                    assert!(
                        (after[k] - want[k]).abs() < 2.5e-3,
                        "{types:?} {m2j:?} joint {}: reads {} for {}",
                        3 + k,
                        after[k],
                        want[k]
                    );
                }
            }
        }
    }
}

#[test]
fn a_version_offset_alone_moves_both_motors_alike_and_vergence_splits_them() {
    let calibration = EyeCalibration {
        types: [12, 5, 5],
        m2j: GENOVA11,
    };
    let deg = f64::to_radians;
    let c = eye_delta_correction(
        EyeOffsets {
            tilt: deg(1.0),
            version: deg(2.0),
            vergence: 0.0,
        },
        &calibration,
    )
    .unwrap();
    assert_eq!(c, [-1.0, -2.0, -2.0]);
    // Vergence = m5 − m4: a +1° vergence offset is the left motor (5) half a degree low and
    // the right (4) half a degree high.
    let c = eye_delta_correction(
        EyeOffsets {
            tilt: 0.0,
            version: 0.0,
            vergence: deg(1.0),
        },
        &calibration,
    )
    .unwrap();
    assert_eq!(c, [0.0, 0.5, -0.5]);
}

#[test]
fn what_cannot_be_exported_is_refused_with_its_reason() {
    let zero = EyeOffsets {
        tilt: 0.0,
        version: 0.0,
        vergence: 0.0,
    };
    let with = |types: [u8; 3], m2j: [[f64; 2]; 2]| {
        eye_delta_correction(zero, &EyeCalibration { types, m2j })
    };
    assert_eq!(
        with([12, 4, 4], GENOVA11),
        Err(EyeDeltaError::UncheckedType { joint: 4, kind: 4 })
    );
    assert_eq!(
        with([12, 5, 12], GENOVA11),
        Err(EyeDeltaError::MixedLevels(5, 12))
    );
    let singular = [[0.5, 0.5], [1.0, 1.0]];
    assert_eq!(
        with([12, 5, 5], singular),
        Err(EyeDeltaError::SingularCoupling(singular))
    );
    let nan = EyeOffsets {
        version: f64::NAN,
        ..zero
    };
    assert_eq!(
        eye_delta_correction(
            nan,
            &EyeCalibration {
                types: [12, 5, 5],
                m2j: GENOVA11
            }
        ),
        Err(EyeDeltaError::NotFinite)
    );
}

#[test]
fn the_mechanicals_matrix_is_read_as_the_file_writes_it() {
    // As iCubGenova11's head-eb21-j2_5-mec.xml lays it out (our own copy of the layout).
    let text = "
            1.000   0.000   0.000   0.000
            0.000   1.000   0.000   0.000
            0.000   0.000   0.500   0.500
            0.000   0.000  -1.000   +1.000   ";
    let m = parse_matrix(text).unwrap();
    assert_eq!(m.len(), 4);
    assert_eq!(m[2], [0.0, 0.0, 0.5, 0.5]);
    assert_eq!(m[3], [0.0, 0.0, -1.0, 1.0]);
    assert!(parse_matrix("1 0 0").unwrap_err().contains("3 numbers"));
    assert!(parse_matrix("1 x 0 1").unwrap_err().contains("\"x\""));
    assert!(parse_matrix("").is_err());
}
