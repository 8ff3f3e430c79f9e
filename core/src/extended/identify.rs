//! The identifiability report: from the Fisher information of a design, its rank and
//! conditioning over the parameters asked for, and in words which combinations of them the
//! poses cannot separate.
//!
//! The information is first scaled to a correlation matrix (each parameter divided by its
//! own information), so that units do not matter; its eigenvectors with small eigenvalues
//! are the combinations the data hardly see. A parameter whose information is zero is not
//! seen at all; an eigenvalue under [`NOT_SEPARABLE`] of the largest marks combinations that
//! are not seen (rank deficiency), one under [`POORLY_SEPARATED`] combinations that are seen
//! only through a condition number above `1 / POORLY_SEPARATED`.

use super::model::M15;
use super::{Parameter, Unit};
use nalgebra::{DMatrix, SymmetricEigen};
use serde::{Deserialize, Serialize};

/// Relative eigenvalue under which a combination counts as not seen (condition above 1e10:
/// beyond what double precision and any realistic noise can resolve).
pub const NOT_SEPARABLE: f64 = 1e-10;
/// Relative eigenvalue under which a combination counts as poorly separated (condition above
/// 1e4: the combination's uncertainty is a hundred times what the parameters alone would have).
pub const POORLY_SEPARATED: f64 = 1e-4;
/// Share of an eigenvector (scaled) above which a parameter is named as part of it.
const PARTICIPATION: f64 = 0.2;

/// How bad a finding is.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum Severity {
    /// The parameter does not affect any reading of the design.
    NotSeen,
    /// A combination of the parameters does not affect any reading: the estimate cannot
    /// exist (rank deficiency).
    NotSeparable,
    /// A combination is seen only weakly: the estimate exists, with a large uncertainty on it.
    PoorlySeparated,
}

/// One combination the design cannot (or can hardly) tell apart.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct Finding {
    /// How bad it is: not seen, not separable, or poorly separated.
    pub severity: Severity,
    /// The parameters involved, largest share first.
    pub parameters: Vec<Parameter>,
    /// Largest eigenvalue over this combination's (infinite when not seen; JSON, which has
    /// no infinity, writes that as `null`).
    #[serde(with = "super::json_float::infinite")]
    pub condition: f64,
    /// In words, e.g. "mount z and pan offset: only their sum is seen".
    pub text: String,
}

/// The identifiability of a set of parameters at a design.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct Identifiability {
    /// The parameters examined.
    pub parameters: Vec<Parameter>,
    /// Rank of their (scaled) information matrix.
    pub rank: usize,
    /// Its condition number (largest over smallest eigenvalue; infinite when singular,
    /// `null` in JSON).
    #[serde(with = "super::json_float::infinite")]
    pub condition: f64,
    /// Every parameter not seen and every combination not (or hardly) separated.
    pub findings: Vec<Finding>,
}

impl Identifiability {
    /// Examines `parameters` in the information matrix `fisher` (every slot).
    pub fn of(fisher: &M15, parameters: &[Parameter]) -> Self {
        let n = parameters.len();
        let idx: Vec<usize> = parameters.iter().map(|p| p.index()).collect();
        let diag: Vec<f64> = idx.iter().map(|&i| fisher[(i, i)].max(0.0)).collect();
        let top = diag.iter().copied().fold(0.0, f64::max);
        let mut findings = Vec::new();
        let mut seen = Vec::new();
        for (k, &d) in diag.iter().enumerate() {
            if !d.is_finite() || d <= NOT_SEPARABLE * top {
                findings.push(Finding {
                    severity: Severity::NotSeen,
                    parameters: vec![parameters[k]],
                    condition: f64::INFINITY,
                    text: format!("{}: not seen by these poses", parameters[k]),
                });
            } else {
                seen.push(k);
            }
        }
        let m = seen.len();
        if m == 0 {
            return Identifiability {
                parameters: parameters.to_vec(),
                rank: 0,
                condition: f64::INFINITY,
                findings,
            };
        }
        let scaled = DMatrix::from_fn(m, m, |r, c| {
            let (a, b) = (idx[seen[r]], idx[seen[c]]);
            fisher[(a, b)] / (diag[seen[r]] * diag[seen[c]]).sqrt()
        });
        let eig = SymmetricEigen::new(scaled);
        let lmax = eig.eigenvalues.iter().copied().fold(0.0, f64::max);
        let lmin = eig
            .eigenvalues
            .iter()
            .copied()
            .fold(f64::INFINITY, f64::min);
        let mut order: Vec<usize> = (0..m).collect();
        order.sort_by(|&a, &b| eig.eigenvalues[a].total_cmp(&eig.eigenvalues[b]));
        let rel = |e: usize| eig.eigenvalues[e] / lmax;
        let null: Vec<usize> = order
            .iter()
            .copied()
            .filter(|&e| rel(e) < NOT_SEPARABLE)
            .collect();
        let rank = m - null.len();
        // The null space's eigenvectors are an arbitrary basis of it: reduce it to the
        // sparsest one (row echelon form), so that independent pairs are named apart.
        let basis = DMatrix::from_fn(null.len(), m, |r, c| eig.eigenvectors[(c, null[r])]);
        let mut directions: Vec<(Severity, f64, Vec<f64>)> = echelon(basis)
            .into_iter()
            .map(|v| (Severity::NotSeparable, f64::INFINITY, v))
            .collect();
        for &e in order
            .iter()
            .filter(|&&e| (NOT_SEPARABLE..POORLY_SEPARATED).contains(&rel(e)))
        {
            let v: Vec<f64> = eig.eigenvectors.column(e).iter().copied().collect();
            directions.push((Severity::PoorlySeparated, 1.0 / rel(e), v));
        }
        for (severity, condition, v) in directions {
            let vmax = v.iter().fold(0.0f64, |a, x| a.max(x.abs()));
            let mut members: Vec<(usize, f64, f64)> = (0..m)
                .filter(|&r| v[r].abs() >= PARTICIPATION * vmax)
                .map(|r| (seen[r], v[r] / diag[seen[r]].sqrt(), v[r].abs()))
                .collect();
            members.sort_by(|a, b| b.2.total_cmp(&a.2));
            let names: Vec<Parameter> = members.iter().map(|&(k, _, _)| parameters[k]).collect();
            let coefficients: Vec<(usize, f64)> = members.iter().map(|&(k, c, _)| (k, c)).collect();
            findings.push(Finding {
                severity,
                text: describe(severity, &names, &coefficients, condition),
                parameters: names,
                condition,
            });
        }
        Identifiability {
            parameters: parameters.to_vec(),
            rank,
            condition: if lmin > 0.0 && m == n && rank == m {
                lmax / lmin
            } else {
                f64::INFINITY
            },
            findings,
        }
    }

    /// Whether every parameter examined can be estimated (possibly poorly).
    pub fn identifiable(&self) -> bool {
        self.findings
            .iter()
            .all(|f| f.severity == Severity::PoorlySeparated)
    }

    /// The findings that make the estimate impossible.
    pub fn blocking(&self) -> impl Iterator<Item = &Finding> {
        self.findings
            .iter()
            .filter(|f| f.severity != Severity::PoorlySeparated)
    }

    /// One line: rank, condition, and the findings.
    pub fn summary(&self) -> String {
        let head = format!(
            "rank {} of {}, condition {:.1e}",
            self.rank,
            self.parameters.len(),
            self.condition
        );
        if self.findings.is_empty() {
            return format!("{head}: every parameter identifiable");
        }
        let texts: Vec<&str> = self.findings.iter().map(|f| f.text.as_str()).collect();
        format!("{head}: {}", texts.join("; "))
    }
}

/// Row echelon form with full pivoting of the rows of `b`: each row gets a pivot column with
/// value 1 that is zero in every other row.
fn echelon(mut b: DMatrix<f64>) -> Vec<Vec<f64>> {
    let (rows, cols) = b.shape();
    let mut used = vec![false; cols];
    for r in 0..rows {
        let Some(p) = (0..cols)
            .filter(|&c| !used[c])
            .max_by(|&a, &c| b[(r, a)].abs().total_cmp(&b[(r, c)].abs()))
        else {
            break;
        };
        let pivot = b[(r, p)];
        if pivot.abs() < 1e-12 {
            continue;
        }
        used[p] = true;
        for c in 0..cols {
            b[(r, c)] /= pivot;
        }
        for o in 0..rows {
            if o != r {
                let k = b[(o, p)];
                for c in 0..cols {
                    let v = b[(r, c)];
                    b[(o, c)] -= k * v;
                }
            }
        }
    }
    (0..rows)
        .map(|r| b.row(r).iter().copied().collect())
        .collect()
}

fn list(names: &[Parameter]) -> String {
    match names {
        [] => String::new(),
        [a] => a.to_string(),
        [a, b] => format!("{a} and {b}"),
        [rest @ .., last] => {
            let head: Vec<String> = rest.iter().map(|p| p.to_string()).collect();
            format!("{} and {last}", head.join(", "))
        }
    }
}

/// The words of a finding; `members` are (index, coefficient of the unseen direction).
fn describe(
    severity: Severity,
    names: &[Parameter],
    members: &[(usize, f64)],
    condition: f64,
) -> String {
    let who = list(names);
    if severity == Severity::PoorlySeparated {
        return format!("{who}: poorly separated (condition {condition:.0e})");
    }
    if let ([a, b], [(_, ca), (_, cb)]) = (names, members)
        && a.unit() == b.unit()
        && a.unit() != Unit::Ratio
    {
        let k = cb / ca;
        if (k + 1.0).abs() < 0.1 {
            return format!("{who}: only their sum is seen");
        }
        if (k - 1.0).abs() < 0.1 {
            return format!("{who}: only their difference is seen");
        }
    }
    if names.len() == 1 {
        return format!("{who}: not seen by these poses");
    }
    format!("{who}: cannot be separated (one combination of them is not seen)")
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::extended::ExtendedModel;
    use crate::extended::model::V15;
    use crate::{HeadModel, ImuKind, Joints, NoiseModel};
    #[cfg(target_arch = "wasm32")]
    use wasm_bindgen_test::wasm_bindgen_test as test;

    fn design() -> Vec<(Joints, f64)> {
        let mut v = vec![(Joints::ZERO, 100.0)];
        for k in 0..10 {
            let a = k as f64 * std::f64::consts::TAU / 10.0;
            v.push((
                Joints::new(0.4 * a.cos(), 0.2 * a.sin(), 0.7 * (2.0 * a).sin()),
                100.0,
            ));
        }
        v
    }

    #[test]
    fn names_mount_z_with_pan_and_chest_pitch_with_tilt() {
        let model = ExtendedModel::new(
            HeadModel::icub(),
            ImuKind::Accelerometer,
            &NoiseModel::paper(),
        );
        let f = model.fisher(&V15::zeros(), &design());
        let params = [
            Parameter::TiltOffset,
            Parameter::SwingOffset,
            Parameter::PanOffset,
            Parameter::MountX,
            Parameter::MountY,
            Parameter::MountZ,
            Parameter::ChestPitch,
        ];
        let id = Identifiability::of(&f, &params);
        assert!(!id.identifiable(), "{}", id.summary());
        assert_eq!(id.rank, 5, "{}", id.summary());
        let texts: Vec<&str> = id.findings.iter().map(|f| f.text.as_str()).collect();
        assert!(
            texts.contains(&"pan offset and mount z: only their sum is seen")
                || texts.contains(&"mount z and pan offset: only their sum is seen"),
            "{texts:?}"
        );
        assert!(
            texts.contains(&"tilt offset and chest pitch: only their sum is seen")
                || texts.contains(&"chest pitch and tilt offset: only their sum is seen"),
            "{texts:?}"
        );
        let ok = Identifiability::of(&f, &params[..5]);
        assert!(ok.identifiable(), "{}", ok.summary());
        assert_eq!(ok.rank, 5);
    }
}
