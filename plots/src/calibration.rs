//! The charts of one calibration, from its iteration events: the console's Convergence
//! panel, and the command line's figure of the same run.

use crate::chart::{Chart, Key, Rule, Series, Size};
use crate::palette::{BOUND, JOINT_COLORS, MORE, NEUTRAL};
use headcal_core::IterationEvent;

/// The joints' names, in the order of [`headcal_core::Joints::get`].
pub const JOINTS: [&str; 3] = ["tilt", "swing", "pan"];

/// All three joints' encoders per iteration (solid), and the zero pose the estimate points
/// at (dashed: minus the estimated offsets) inside a band of ±1σ of the Cramér-Rao bound for
/// the poses visited so far; degrees.
pub fn joints_chart(its: &[IterationEvent], size: Size) -> String {
    let mut series = Vec::new();
    for (k, name) in JOINTS.iter().enumerate() {
        let enc = its
            .iter()
            .map(|i| (i.iteration as f64, i.encoders.get(k).to_degrees()))
            .collect();
        series.push(Series::line(name, JOINT_COLORS[k], enc));
    }
    for (k, name) in JOINTS.iter().enumerate() {
        let zero: Vec<(f64, f64)> = its
            .iter()
            .filter_map(|i| {
                i.estimate
                    .map(|e| (i.iteration as f64, -e.get(k).to_degrees()))
            })
            .collect();
        let band = its
            .iter()
            .filter_map(|i| {
                let (e, b) = (i.estimate?, i.bound?);
                let (z, s) = (-e.get(k).to_degrees(), b.get(k).to_degrees());
                Some((i.iteration as f64, z - s, z + s))
            })
            .collect();
        series.push(
            Series::dashed(&format!("{name} zero"), JOINT_COLORS[k], zero)
                .with_band(band)
                .unlisted(),
        );
    }
    Chart {
        x_label: "iteration (pose)".into(),
        y_label: "angle (deg)".into(),
        integer_x: true,
        series,
        keys: vec![Key {
            label: "zero estimate ± CRB 1σ".into(),
            color: NEUTRAL.into(),
            dashed: true,
            band: true,
        }],
        empty: "no iterations yet".into(),
        ..Chart::default()
    }
    .to_svg(size)
}

/// The upright residual's norm per iteration on a log axis, against the noise floor.
pub fn residual_chart(its: &[IterationEvent], floor: f64, size: Size) -> String {
    Chart {
        x_label: "iteration (pose)".into(),
        y_label: "upright residual (unitless)".into(),
        log_y: true,
        integer_x: true,
        series: vec![Series::line(
            "residual",
            JOINT_COLORS[2],
            its.iter()
                .map(|i| (i.iteration as f64, i.residual_norm))
                .collect(),
        )],
        rules: if its.is_empty() {
            vec![]
        } else {
            vec![Rule {
                value: floor,
                label: "noise floor".into(),
                color: BOUND.into(),
            }]
        },
        empty: "no iterations yet".into(),
        ..Chart::default()
    }
    .to_svg(size)
}

/// The colours of Table III's five entries (r31, r32, r13, r23, r33).
pub const ENTRY_COLORS: [&str; 5] = [
    JOINT_COLORS[0],
    JOINT_COLORS[1],
    JOINT_COLORS[2],
    MORE[0],
    MORE[1],
];

/// The paper's Table III as series: the IMU rotation's entries r31, r32, r13, r23 (zero
/// when the head is upright) and r33 (one) per iteration. Rows are (iteration, the five
/// entries); an entry the IMU does not give (an accelerometer has no r13, r23) is `None`.
pub fn entries_series(rows: &[(usize, [Option<f64>; 5])], dashed: bool) -> Vec<Series> {
    const NAMES: [&str; 5] = ["r31", "r32", "r13", "r23", "r33"];
    (0..5)
        .filter_map(|k| {
            let pts: Vec<(f64, f64)> = rows
                .iter()
                .filter_map(|(i, e)| e[k].map(|v| (*i as f64, v)))
                .collect();
            (!pts.is_empty()).then(|| {
                if dashed {
                    Series::dashed(NAMES[k], ENTRY_COLORS[k], pts)
                } else {
                    Series::line(NAMES[k], ENTRY_COLORS[k], pts)
                }
            })
        })
        .collect()
}

/// Table III's rows of a run: the entries at each iteration.
pub fn entries_rows(its: &[IterationEvent]) -> Vec<(usize, [Option<f64>; 5])> {
    its.iter()
        .map(|i| {
            let e = &i.entries;
            (
                i.iteration,
                [Some(e.r31), Some(e.r32), e.r13, e.r23, Some(e.r33)],
            )
        })
        .collect()
}

#[cfg(test)]
mod tests {
    use super::*;
    use headcal_core::{Calibration, Event, Method, MethodConfig, SimConfig, SimulatedHead, sim};

    fn run() -> Vec<IterationEvent> {
        let mut its = Vec::new();
        let mut c = Calibration::new(Method::BroydenSafe, MethodConfig::default());
        let mut head = SimulatedHead::new(SimConfig::default());
        sim::run_with(&mut c, &mut head, &Default::default(), |e| {
            if let Event::Iteration(i) = e {
                its.push(i.clone());
            }
        });
        its
    }

    fn series(svg: &str) -> Vec<(String, usize)> {
        let d = roxmltree::Document::parse(svg).unwrap();
        d.descendants()
            .filter(|n| n.attribute("class") == Some("series"))
            .map(|n| {
                (
                    n.attribute("data-name").unwrap().to_string(),
                    n.attribute("data-points").unwrap().parse().unwrap(),
                )
            })
            .collect()
    }

    #[test]
    fn the_joints_chart_shows_all_three_joints_with_the_bound_as_a_band() {
        let its = run();
        assert!(its.len() > 3);
        let svg = joints_chart(&its, Size::new(460.0, 260.0));
        let s = series(&svg);
        let names: Vec<&str> = s.iter().map(|(n, _)| n.as_str()).collect();
        assert_eq!(
            names,
            [
                "tilt",
                "swing",
                "pan",
                "tilt zero",
                "swing zero",
                "pan zero"
            ]
        );
        assert!(s[..3].iter().all(|(_, n)| *n == its.len()), "{s:?}");
        let bands = svg.matches("class=\"band\"").count();
        assert_eq!(bands, 3, "one band per joint");
        assert!(svg.contains("zero estimate ± CRB 1σ"));
    }

    #[test]
    fn the_residual_chart_has_the_floor_and_an_empty_state() {
        assert!(residual_chart(&[], 0.1, Size::new(300.0, 200.0)).contains("no iterations yet"));
        let its = run();
        let svg = residual_chart(&its, 0.05, Size::new(300.0, 200.0));
        assert_eq!(series(&svg), [("residual".to_string(), its.len())]);
        assert!(svg.contains("noise floor"));
    }

    #[test]
    fn table_iii_rows_give_five_series() {
        let its = run();
        let rows = entries_rows(&its);
        let s = entries_series(&rows, false);
        let names: Vec<&str> = s.iter().map(|s| s.name.as_str()).collect();
        assert_eq!(names, ["r31", "r32", "r13", "r23", "r33"]);
        assert!(s.iter().all(|s| s.points.len() == its.len()));
    }
}
