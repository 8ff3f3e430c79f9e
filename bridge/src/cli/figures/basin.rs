//! The basin maps as heat maps: one panel per method, start tilt across, start swing up,
//! the success rate's colour scale beside each.

use headcal_core::experiment::BasinMap;
use headcal_plots::{Figure, HeatMap, Panel, Size};

const PANEL: Size = Size::new(420.0, 340.0);

/// One method's map as a panel (degrees on the axes).
pub fn panel(map: &BasinMap) -> Panel {
    let heat = HeatMap {
        title: Some(map.method.name().into()),
        x_label: "start tilt (deg)".into(),
        y_label: "start swing (deg)".into(),
        columns: map.tilts.iter().map(|t| round1(t.to_degrees())).collect(),
        rows: map.swings.iter().map(|s| round1(s.to_degrees())).collect(),
        values: map
            .success
            .iter()
            .map(|row| row.iter().map(|v| Some(*v)).collect())
            .collect(),
        scale_label: "success (%)".into(),
        unit: "°".into(),
    };
    Panel {
        svg: heat.to_svg(PANEL),
        size: PANEL,
    }
}

fn round1(v: f64) -> f64 {
    (v * 10.0).round() / 10.0
}

/// The maps side by side (two per row).
pub fn figure(maps: &[BasinMap], made_by: &str) -> Figure {
    let trials = maps.first().map_or(0, |m| m.trials_per_cell);
    Figure {
        title: "Convergence basin: success rate over start (tilt, swing)".into(),
        caption: format!(
            "Share of trials (of {trials} per cell) whose every joint ends within 0.5 rad of the \
             truth, from each start tilt and swing (degrees); the start pan is uniform in \
             [-30°, 30°] and the body's azimuth uniform, as in the paper. {made_by}"
        ),
        columns: maps.len().clamp(1, 2),
        panels: maps.iter().map(panel).collect(),
    }
}
