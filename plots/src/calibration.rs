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
            line: true,
            dashed: true,
            band: true,
        }],
        empty: "no iterations yet".into(),
        ..Chart::default()
    }
    .to_svg(size)
}

/// How the estimate settles: each joint's estimated offset minus the latest estimate
/// (degrees), inside a band of ±1σ of the Cramér-Rao bound for the poses visited so far.
/// The axis spans ±4 latest bounds (at least ±0.2°), so the band is visible; earlier
/// estimates outside it are drawn on the frame's edge.
pub fn settling_chart(its: &[IterationEvent], size: Size) -> String {
    let latest = its.iter().rev().find_map(|i| i.estimate);
    let latest_bound = its.iter().rev().find_map(|i| i.estimate.and(i.bound));
    let wrap = |d: f64| (d + 180.0).rem_euclid(360.0) - 180.0;
    let mut series = Vec::new();
    if let Some(last) = latest {
        for (k, name) in JOINTS.iter().enumerate() {
            let delta = |e: headcal_core::Joints| wrap((e.get(k) - last.get(k)).to_degrees());
            let pts = its
                .iter()
                .filter_map(|i| i.estimate.map(|e| (i.iteration as f64, delta(e))))
                .collect();
            let band = its
                .iter()
                .filter_map(|i| {
                    let (d, b) = (delta(i.estimate?), i.bound?.get(k).to_degrees());
                    Some((i.iteration as f64, d - b, d + b))
                })
                .collect();
            series.push(Series::line(name, JOINT_COLORS[k], pts).with_band(band));
        }
    }
    let y_range = latest_bound.map(|b| {
        let r = (4.0 * b.to_degrees().max_abs()).max(0.2);
        (-r, r)
    });
    Chart {
        x_label: "iteration (pose)".into(),
        y_label: "estimate − latest (deg)".into(),
        integer_x: true,
        y_range,
        series,
        keys: vec![Key {
            label: "± CRB 1σ".into(),
            color: NEUTRAL.into(),
            line: false,
            dashed: false,
            band: true,
        }],
        empty: "no estimate yet".into(),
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
    fn the_settling_chart_ends_at_zero_inside_a_visible_band() {
        let its = run();
        assert!(settling_chart(&[], Size::new(300.0, 200.0)).contains("no estimate yet"));
        let svg = settling_chart(&its, Size::new(460.0, 250.0));
        let s = series(&svg);
        let names: Vec<&str> = s.iter().map(|(n, _)| n.as_str()).collect();
        assert_eq!(names, ["tilt", "swing", "pan"]);
        assert_eq!(svg.matches("class=\"band\"").count(), 3);
        // The axis spans four latest bounds: the band is a sizeable share of the plot.
        let b = its.last().unwrap().bound.unwrap().to_degrees().max_abs();
        let r = (4.0 * b).max(0.2);
        let d = roxmltree::Document::parse(&svg).unwrap();
        let ticks: Vec<f64> = d
            .descendants()
            .filter(|n| {
                n.attribute("class") == Some("tick") && n.attribute("text-anchor") == Some("end")
            })
            .filter_map(|n| n.text()?.parse().ok())
            .collect();
        assert!(
            ticks.iter().all(|t| t.abs() <= r + 1e-9),
            "{ticks:?} beyond ±{r}"
        );
        assert!(ticks.len() >= 3, "{ticks:?}");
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
