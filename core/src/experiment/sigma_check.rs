//! Estimates against the sigma they state: the figures of many calibrations with a known
//! truth, per joint. An honest sigma gives an RMS(error/sigma) near 1 (the live-accuracy
//! benchmark, `headcal bench --calibrations`, and the hub's accuracy tests).

use crate::Joints;
use std::fmt;

/// Sums of many runs' errors and stated sigmas, per joint (radians in, degrees out).
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct SigmaCheck {
    runs: usize,
    z2: [f64; 3],
    e2: [f64; 3],
    s2: [f64; 3],
    worst: [f64; 3],
}

impl SigmaCheck {
    /// Adds one run: its error (estimate minus truth) and the sigma it stated.
    pub fn add(&mut self, error: Joints, sigma: Joints) {
        for i in 0..3 {
            let z = error.get(i) / sigma.get(i);
            self.z2[i] += z * z;
            self.e2[i] += error.get(i).powi(2);
            self.s2[i] += sigma.get(i).powi(2);
            self.worst[i] = self.worst[i].max(z.abs());
        }
        self.runs += 1;
    }

    /// The runs added.
    pub fn runs(&self) -> usize {
        self.runs
    }

    fn n(&self) -> f64 {
        self.runs.max(1) as f64
    }

    /// RMS(error/sigma) per joint: 1 when the stated sigma is honest.
    pub fn ratio(&self) -> [f64; 3] {
        self.z2.map(|z| (z / self.n()).sqrt())
    }

    /// The standard error of [`SigmaCheck::ratio`]: about ratio / sqrt(2N) (the RMS of N
    /// standard normals).
    pub fn ratio_std_error(&self) -> [f64; 3] {
        let n = self.n();
        self.ratio().map(|r| r / (2.0 * n).sqrt())
    }

    /// RMS error per joint, degrees.
    pub fn rms_error_deg(&self) -> [f64; 3] {
        self.e2.map(|x| (x / self.n()).sqrt().to_degrees())
    }

    /// RMS stated sigma per joint, degrees.
    pub fn rms_sigma_deg(&self) -> [f64; 3] {
        self.s2.map(|x| (x / self.n()).sqrt().to_degrees())
    }

    /// The largest |error|/sigma per joint.
    pub fn worst(&self) -> [f64; 3] {
        self.worst
    }
}

/// `RMS error a/b/c deg, RMS sigma …, RMS(error/sigma) … (± …), worst |error|/sigma …`.
impl fmt::Display for SigmaCheck {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        let [e, s, r, se, w] = [
            self.rms_error_deg(),
            self.rms_sigma_deg(),
            self.ratio(),
            self.ratio_std_error(),
            self.worst,
        ];
        write!(
            f,
            "RMS error {:.3}/{:.3}/{:.3} deg, RMS sigma {:.3}/{:.3}/{:.3} deg, RMS(error/sigma) {:.2}/{:.2}/{:.2} (± {:.2}/{:.2}/{:.2}), worst |error|/sigma {:.1}/{:.1}/{:.1}",
            e[0],
            e[1],
            e[2],
            s[0],
            s[1],
            s[2],
            r[0],
            r[1],
            r[2],
            se[0],
            se[1],
            se[2],
            w[0],
            w[1],
            w[2]
        )
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn errors_of_exactly_their_sigma_give_one_and_the_figures_are_rms() {
        let mut c = SigmaCheck::default();
        let sigma = Joints::new(0.01, 0.02, 0.04);
        c.add(Joints::new(0.01, -0.02, 0.0), sigma);
        c.add(Joints::new(-0.01, 0.02, 0.08), sigma);
        assert_eq!(c.runs(), 2);
        let r = c.ratio();
        assert!(
            (r[0] - 1.0).abs() < 1e-12 && (r[1] - 1.0).abs() < 1e-12,
            "{r:?}"
        );
        assert!((r[2] - 2f64.sqrt()).abs() < 1e-12, "{r:?}");
        assert!((c.worst()[2] - 2.0).abs() < 1e-12);
        assert!((c.rms_sigma_deg()[1] - 0.02f64.to_degrees()).abs() < 1e-12);
        assert!((c.ratio_std_error()[0] - 0.5).abs() < 1e-12);
        assert!(
            c.to_string().contains("RMS(error/sigma) 1.00/1.00/1.41"),
            "{c}"
        );
    }
}
