//! The console's export to the iCub itself: the robot's own `calibrators/head-calib.xml`,
//! chosen by the technician, patched by the core (`headcal_core::export::icub_calib`: the
//! neck's three values of `calibrationDelta`, every other byte kept), its diff shown, the
//! patched file downloaded. Plain Rust: the shell only reads the file and saves the result.
//!
//! The console maps the neck as the iCub does (indices 0, 1, 2 of the head part, every
//! joint sign +1); `headcal export icub` takes other indices and signs. The offsets must be
//! relative to the robot's own readings: the caller passes the zero the bridge had applied
//! during the run (protocol encoders = raw + zero), and the export adds it.

use headcal_core::export::icub_calib::{self, CalibPatch, IcubCalibError, NeckJoints};
use headcal_core::{CalibrationReport, Joints};

/// A calibrator file as the browser read it.
#[derive(Clone, Debug, PartialEq)]
pub struct CalibFile {
    /// The file's name as chosen (the download keeps it).
    pub name: String,
    pub text: String,
}

/// What the export shows for the current report and file.
#[derive(Clone, Debug, PartialEq)]
pub enum CalibView {
    /// No report yet.
    NoReport,
    /// The report cannot go to a robot (did not converge, or no offsets).
    Refused(IcubCalibError),
    /// A usable report, no file chosen yet: the correction, and what to do; `undetermined`
    /// names the joints left out of it (their values are kept as they are).
    NeedFile {
        correction_deg: [f64; 3],
        undetermined: Option<String>,
    },
    /// The file, patched.
    Patched {
        name: String,
        patch: Box<CalibPatch>,
        diff: String,
    },
    /// The chosen file cannot be patched.
    BadFile { name: String, error: IcubCalibError },
}

impl CalibView {
    /// Computes the view (no caching: see [`CalibExport`]); `zero` is the robot's zero
    /// during the run (the offsets are relative to it).
    pub fn of(
        report: Option<&CalibrationReport>,
        zero: Joints,
        file: Option<&CalibFile>,
    ) -> CalibView {
        let Some(report) = report else {
            return CalibView::NoReport;
        };
        let neck = NeckJoints::default();
        let correction_deg = match icub_calib::report_correction_over(report, zero, neck.signs) {
            Ok(c) => c,
            Err(e) => return CalibView::Refused(e),
        };
        let Some(file) = file else {
            return CalibView::NeedFile {
                correction_deg,
                undetermined: report.undetermined_words(),
            };
        };
        match icub_calib::patch_from_report_over(&file.text, report, zero, &neck) {
            Ok(patch) => {
                let diff = patch.diff(&file.text, &file.name);
                CalibView::Patched {
                    name: file.name.clone(),
                    patch: Box::new(patch),
                    diff,
                }
            }
            Err(error) => CalibView::BadFile {
                name: file.name.clone(),
                error,
            },
        }
    }

    /// The text the export panel shows (and Copy copies).
    pub fn text(&self) -> String {
        match self {
            CalibView::NoReport => {
                "The iCub's calibrationDelta correction appears here after a run.".into()
            }
            CalibView::Refused(e) => format!("Nothing to write into the robot: {e}."),
            CalibView::NeedFile {
                correction_deg: c,
                undetermined,
            } => format!(
                "iCub calibrationDelta: add to the neck's values (degrees; head joints 0 1 2 = tilt swing pan, signs +1)\n\
                 {:+.3} {:+.3} {:+.3}\n{}\
                 Choose the robot's calibrators/head-calib.xml: the console patches those three values \
                 (every other byte kept), shows the diff here and downloads the patched file.\n",
                c[0],
                c[1],
                c[2],
                undetermined.as_ref().map_or(String::new(), |u| format!(
                    "Left at 0 (its value in the file is kept): {u}.\n"
                ))
            ),
            CalibView::Patched { patch, diff, .. } => {
                let mut s = String::new();
                for w in &patch.warnings {
                    s.push_str(&format!("warning: {w}\n"));
                }
                s.push_str(diff);
                s.push_str(
                    "\nRestart yarprobotinterface after replacing the file. Use this result once: \
                     not again as headcal's applied zero, and not in a second export.\n",
                );
                s
            }
            CalibView::BadFile { name, error } => format!("{name}: not patched: {error}."),
        }
    }

    /// The file to download, when there is one: its name and bytes.
    pub fn download(&self) -> Option<(&str, &str)> {
        match self {
            CalibView::Patched { name, patch, .. } => Some((name, &patch.text)),
            _ => None,
        }
    }
}

/// The chosen file and the view for the last report, recomputed only when either changes.
#[derive(Clone, Debug, Default)]
pub struct CalibExport {
    file: Option<CalibFile>,
    cached: Option<(Key, CalibView)>,
}

/// What the view depends on: the file, and the report's verdict and offsets.
#[derive(Clone, Debug, PartialEq)]
struct Key {
    zero: [u64; 3],
    file: Option<(String, usize)>,
    report: Option<(bool, Option<[u64; 3]>, usize)>,
}

impl CalibExport {
    /// The technician chose a file.
    pub fn set_file(&mut self, file: CalibFile) {
        self.file = Some(file);
        self.cached = None;
    }

    pub fn file(&self) -> Option<&CalibFile> {
        self.file.as_ref()
    }

    /// The view for `report`, measured from the robot's `zero` (cached while the report,
    /// the zero and the file stay the same).
    pub fn view(&mut self, report: Option<&CalibrationReport>, zero: Joints) -> &CalibView {
        let key = Key {
            zero: zero.to_array().map(f64::to_bits),
            file: self.file.as_ref().map(|f| (f.name.clone(), f.text.len())),
            report: report.map(|r| {
                (
                    r.verdict.is_success(),
                    r.offsets.map(|o| o.to_array().map(f64::to_bits)),
                    r.iterations,
                )
            }),
        };
        if self.cached.as_ref().is_none_or(|(k, _)| *k != key) {
            let view = CalibView::of(report, zero, self.file.as_ref());
            self.cached = Some((key, view));
        }
        match &self.cached {
            Some((_, v)) => v,
            None => unreachable!("just filled"),
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use headcal_core::{Method, Verdict};

    /// The core's hand-written imitation of robots-configuration iCubGenova02's file.
    const CALIB: &str = include_str!("../../core/src/export/icub_calib/testdata/genova02.xml");

    fn report(converged: bool, offsets_deg: [f64; 3]) -> CalibrationReport {
        CalibrationReport {
            method: Method::Designed,
            verdict: if converged {
                Verdict::Converged {
                    reason: "upright".into(),
                }
            } else {
                Verdict::NotConverged {
                    reason: "residual high".into(),
                }
            },
            offsets: Some(Joints::from_array(offsets_deg.map(f64::to_radians))),
            sigma: None,
            bound: None,
            zero_pose: None,
            psi: None,
            iterations: 5,
            moves: 4,
            samples: 50,
            rejected_samples: 0,
            robot_seconds: 20.0,
            residual_history: vec![],
            poses: vec![],
            chain_check: None,
            model: None,
            undetermined: vec![],
            partial: false,
            uncertainty_withheld: None,
            target_sigma: None,
        }
    }

    fn file(text: &str) -> CalibFile {
        CalibFile {
            name: "head-calib.xml".into(),
            text: text.into(),
        }
    }

    #[test]
    fn without_a_file_it_says_the_correction_and_what_to_do() {
        let r = report(true, [1.5, -2.0, 0.25]);
        let v = CalibView::of(Some(&r), Joints::ZERO, None);
        assert_eq!(
            v,
            CalibView::NeedFile {
                correction_deg: [-1.5, 2.0, -0.25],
                undetermined: None,
            }
        );
        assert!(v.text().contains("-1.500 +2.000 -0.250"), "{}", v.text());
        assert!(v.text().contains("head-calib.xml"));
        assert_eq!(v.download(), None);
    }

    #[test]
    fn with_the_robots_file_it_shows_the_diff_and_offers_the_patched_file() {
        let r = report(true, [1.5, -2.0, 0.25]);
        let v = CalibView::of(Some(&r), Joints::ZERO, Some(&file(CALIB)));
        let (name, text) = v.download().expect("a patched file");
        assert_eq!(name, "head-calib.xml");
        let changed: Vec<_> = CALIB
            .lines()
            .zip(text.lines())
            .filter(|(a, b)| a != b)
            .collect();
        assert_eq!(changed.len(), 1);
        assert!(
            changed[0].1.contains(">      3.7       0.7         7.15 "),
            "{}",
            changed[0].1
        );
        assert!(
            v.text()
                .contains("--- head-calib.xml\n+++ head-calib.xml (headcal)\n"),
            "{}",
            v.text()
        );
    }

    /// Issue 20, point 1: a pan the data cannot determine is left out of the export: its
    /// value in the robot's file is kept, and the export says why.
    #[test]
    fn a_pan_the_data_cannot_determine_is_left_as_it_was() {
        let mut r = report(true, [1.5, -2.0, 64.7]);
        r.undetermined = headcal_core::procedure::UndeterminedJoint::from_sigma(
            Joints::new(0.001, 0.001, 1.9),
            "the method reads it from the start pose alone",
        );
        let v = CalibView::of(Some(&r), Joints::ZERO, None);
        let CalibView::NeedFile { correction_deg, .. } = &v else {
            panic!("{v:?}")
        };
        assert_eq!(correction_deg, &[-1.5, 2.0, 0.0]);
        assert!(
            v.text()
                .contains("pan cannot be determined from these poses"),
            "{}",
            v.text()
        );
        let v = CalibView::of(Some(&r), Joints::ZERO, Some(&file(CALIB)));
        let (_, text) = v.download().expect("tilt and swing are still written");
        let changed: Vec<_> = CALIB
            .lines()
            .zip(text.lines())
            .filter(|(a, b)| a != b)
            .collect();
        assert!(
            changed[0].1.contains(">      3.7       0.7         7.4 "),
            "pan's 7.4 kept: {}",
            changed[0].1
        );
        assert!(v.text().contains("is left as it was"), "{}", v.text());
        // Nothing determined: nothing written.
        r.undetermined = headcal_core::procedure::UndeterminedJoint::from_sigma(
            Joints::splat(f64::INFINITY),
            "x",
        );
        let v = CalibView::of(Some(&r), Joints::ZERO, Some(&file(CALIB)));
        assert!(
            matches!(v, CalibView::Refused(IcubCalibError::Undetermined { .. })),
            "{v:?}"
        );
    }

    #[test]
    fn refuses_a_report_that_did_not_converge_and_a_file_it_cannot_patch() {
        let bad = report(false, [1.0, 0.0, 0.0]);
        let v = CalibView::of(Some(&bad), Joints::ZERO, Some(&file(CALIB)));
        assert!(
            matches!(v, CalibView::Refused(IcubCalibError::NotConverged { .. })),
            "{v:?}"
        );
        assert!(v.text().contains("did not converge"));
        assert_eq!(v.download(), None);
        let r = report(true, [1.0, 0.0, 0.0]);
        let v = CalibView::of(Some(&r), Joints::ZERO, Some(&file("<devices></devices>")));
        assert!(matches!(v, CalibView::BadFile { .. }), "{v:?}");
        assert!(
            v.text()
                .starts_with("head-calib.xml: not patched: no <device"),
            "{}",
            v.text()
        );
        assert_eq!(CalibView::of(None, Joints::ZERO, None), CalibView::NoReport);
    }

    #[test]
    fn the_view_follows_the_report_and_the_file() {
        let mut e = CalibExport::default();
        let a = report(true, [1.0, 0.0, 0.0]);
        assert!(matches!(
            e.view(Some(&a), Joints::ZERO),
            CalibView::NeedFile { .. }
        ));
        e.set_file(file(CALIB));
        assert!(e.view(Some(&a), Joints::ZERO).download().is_some());
        let b = report(true, [2.0, 0.0, 0.0]);
        let (_, text) = e.view(Some(&b), Joints::ZERO).download().unwrap();
        assert!(text.contains(">      3.2 "), "a new report, a new patch");
        assert!(matches!(e.view(None, Joints::ZERO), CalibView::NoReport));
        // A run measured from an applied zero: the export adds it back.
        let zero = Joints::new(-1.0f64.to_radians(), 0.0, 0.0);
        let (_, text) = e.view(Some(&a), zero).download().unwrap();
        assert!(
            text.contains(">      5.2 "),
            "1 - 1 degree: the old delta stays"
        );
    }
}
