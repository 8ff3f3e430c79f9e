//! Whether a chain has the form the paper's own methods need.
//!
//! The systematic method fits eqs 17-18, six coefficients per residual component, which
//! describe the upright residual exactly only when the tilt axis is horizontal and the pan
//! axis vertical at zero; both paper methods drive the residual of tilt and swing to zero,
//! which marks the true zero only when pan does not move gravity at zero (pan vertical), and
//! take pan from eqs 29-31 (generalised in `estimate::pan_least_squares`). The model-based
//! methods (`broyden-safe`, `designed`) fit the model itself and need none of this.

use super::HeadModel;
use crate::Joints;
use nalgebra::Vector3;

/// The largest deviation from orthogonal or vertical (radians) still taken as the paper's
/// form: official iCub models write pi/2 as 1.5708 (3.7e-6 short), which stays far inside.
pub const PAPER_FORM_TOLERANCE: f64 = 1e-4;

/// Why a chain is not of the paper's form (three orthogonal joints, the last vertical).
#[derive(Clone, Debug, PartialEq, thiserror::Error)]
pub enum ChainShapeError {
    /// Two joints' axes are not at right angles at zero.
    #[error(
        "the {first} and {second} axes are {degrees:.3} degrees apart, not 90: the paper's methods need three orthogonal joints (use broyden-safe or designed)"
    )]
    NotOrthogonal {
        /// The first joint's name (`tilt`, `swing`).
        first: &'static str,
        /// The second joint's name.
        second: &'static str,
        /// The angle between the two axes (degrees).
        degrees: f64,
    },
    /// The last joint (pan) does not turn about the vertical at zero.
    #[error(
        "the pan axis is {degrees:.3} degrees from the vertical at zero: the paper's methods need pan about the vertical (use broyden-safe or designed)"
    )]
    PanNotVertical {
        /// The pan axis's angle from the vertical with every joint at zero (degrees).
        degrees: f64,
    },
    /// The mount or the base is not a rotation, or two consecutive axes are parallel.
    #[error(
        "the chain is not a valid model (mount and base must be rotations, consecutive axes not parallel)"
    )]
    Invalid,
}

impl HeadModel {
    /// `Ok` when the chain has the paper's form within [`PAPER_FORM_TOLERANCE`]: three
    /// pairwise orthogonal joints, the last (pan) vertical at zero.
    pub fn paper_form(&self) -> Result<(), ChainShapeError> {
        if !self.is_valid() {
            return Err(ChainShapeError::Invalid);
        }
        let a = self.level_axes();
        for (i, j) in [(0, 1), (1, 2), (0, 2)] {
            let off = a[i].dot(&a[j]).clamp(-1.0, 1.0).asin().abs();
            if off > PAPER_FORM_TOLERANCE {
                return Err(ChainShapeError::NotOrthogonal {
                    first: Joints::NAMES[i],
                    second: Joints::NAMES[j],
                    degrees: a[i].dot(&a[j]).clamp(-1.0, 1.0).acos().to_degrees(),
                });
            }
        }
        let tilt = a[2].cross(&Vector3::z()).norm().clamp(0.0, 1.0).asin();
        if tilt > PAPER_FORM_TOLERANCE {
            return Err(ChainShapeError::PanNotVertical {
                degrees: a[2].angle(&Vector3::z()).to_degrees(),
            });
        }
        Ok(())
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::kinematics::{Axis, JointAxis, rot};
    use nalgebra::Matrix3;
    #[cfg(target_arch = "wasm32")]
    use wasm_bindgen_test::wasm_bindgen_test as test;

    #[test]
    fn the_paper_chain_and_its_signed_reorderings_have_the_paper_form() {
        assert_eq!(HeadModel::icub().paper_form(), Ok(()));
        let signed = HeadModel::new(
            [
                JointAxis::principal(Axis::X, true),
                JointAxis::principal(Axis::Y, false),
                JointAxis::principal(Axis::Z, true),
            ],
            rot(Axis::X, 0.3),
        );
        assert_eq!(signed.paper_form(), Ok(()));
        // A base that is the chest frame of a URDF (y up): pan about base y is vertical.
        let chest = HeadModel::new([Axis::X, Axis::Z, Axis::Y], Matrix3::identity())
            .with_base(rot(Axis::X, std::f64::consts::FRAC_PI_2));
        assert_eq!(chest.paper_form(), Ok(()));
    }

    #[test]
    fn skewed_or_tipped_chains_are_named() {
        let skew = HeadModel::new(
            [
                JointAxis::from(Axis::Y),
                JointAxis::new(Vector3::new(1.0, 0.2, 0.0)).unwrap(),
                JointAxis::from(Axis::Z),
            ],
            Matrix3::identity(),
        );
        assert!(matches!(
            skew.paper_form(),
            Err(ChainShapeError::NotOrthogonal {
                first: "tilt",
                second: "swing",
                ..
            })
        ));
        let tipped = HeadModel::icub().with_base(rot(Axis::Y, 0.1));
        match tipped.paper_form() {
            Err(ChainShapeError::PanNotVertical { degrees }) => {
                assert!((degrees - 0.1f64.to_degrees()).abs() < 1e-9)
            }
            other => panic!("{other:?}"),
        }
    }
}
