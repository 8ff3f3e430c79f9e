use super::*;
use crate::svg::FONT;

fn doc(svg: &str) -> roxmltree::Document<'_> {
    roxmltree::Document::parse(svg).unwrap_or_else(|e| panic!("{e}: {svg}"))
}

fn texts(svg: &str) -> Vec<String> {
    doc(svg)
        .descendants()
        .filter(|n| n.has_tag_name("text"))
        .filter_map(|n| n.text().map(str::to_string))
        .collect()
}

fn chart(points: Vec<(f64, f64)>) -> Chart {
    Chart {
        x_label: "iteration".into(),
        y_label: "angle (deg)".into(),
        integer_x: true,
        series: vec![Series::line("tilt", "#123456", points)],
        empty: "no iterations yet".into(),
        ..Chart::default()
    }
}

#[test]
fn an_empty_chart_says_so() {
    let svg = chart(vec![]).to_svg(Size::new(400.0, 200.0));
    assert!(texts(&svg).contains(&"no iterations yet".to_string()));
}

#[test]
fn the_size_is_the_viewbox_so_text_keeps_its_pixels() {
    let svg = chart(vec![(0.0, 1.0), (1.0, 2.0)]).to_svg(Size::new(288.0, 220.0));
    let d = doc(&svg);
    let root = d.root_element();
    assert_eq!(root.attribute("width"), Some("288"));
    assert_eq!(root.attribute("viewBox"), Some("0 0 288 220"));
    assert_eq!(root.attribute("font-size"), Some("12"));
}

#[test]
fn linear_ticks_are_multiples_and_never_minus_zero() {
    // The axis the Convergence panel once showed as "60 40 20 -0".
    let svg = chart(vec![(0.0, -57.0), (1.0, 57.0)]).to_svg(Size::new(460.0, 240.0));
    let t = texts(&svg);
    assert!(!t.contains(&"-0".to_string()), "{t:?}");
    for tick in ["-40", "-20", "0", "20", "40"] {
        assert!(t.contains(&tick.to_string()), "tick {tick} missing: {t:?}");
    }
}

#[test]
fn log_axes_get_decades_and_rules_a_legend_entry() {
    let c = Chart {
        log_y: true,
        rules: vec![Rule {
            value: 0.03,
            label: "floor".into(),
            color: "#f00".into(),
        }],
        ..chart(vec![(0.0, 0.5), (1.0, 0.01)])
    };
    let t = texts(&c.to_svg(Size::new(400.0, 200.0)));
    for s in ["1e-2", "1e-1", "1e0", "floor", "tilt"] {
        assert!(t.contains(&s.to_string()), "{s} missing: {t:?}");
    }
}

#[test]
fn the_x_label_sits_below_the_last_tick() {
    let svg =
        chart((0..=10).map(|i| (i as f64, i as f64)).collect()).to_svg(Size::new(300.0, 200.0));
    let d = doc(&svg);
    let y_of = |s: &str| -> f64 {
        d.descendants()
            .find(|n| n.has_tag_name("text") && n.text() == Some(s))
            .and_then(|n| n.attribute("y"))
            .unwrap_or_else(|| panic!("no {s}"))
            .parse()
            .unwrap()
    };
    assert!(
        y_of("iteration") >= y_of("10") + FONT,
        "label over the tick: {svg}"
    );
}

#[test]
fn series_carry_their_name_and_point_count() {
    let c = Chart {
        series: vec![
            Series::line("a", "#111", vec![(0.0, 1.0), (1.0, 2.0), (2.0, 3.0)]),
            Series::dashed("b", "#222", vec![(0.0, 1.0)]).with_band(vec![(0.0, 0.5, 1.5)]),
            Series::bars("c", "#333", vec![(0.0, 4.0), (1.0, 2.0)], 1.0),
        ],
        ..chart(vec![])
    };
    let svg = c.to_svg(Size::new(500.0, 260.0));
    let d = doc(&svg);
    let series: Vec<(String, String)> = d
        .descendants()
        .filter(|n| n.attribute("class") == Some("series"))
        .map(|n| {
            (
                n.attribute("data-name").unwrap().to_string(),
                n.attribute("data-points").unwrap().to_string(),
            )
        })
        .collect();
    assert_eq!(
        series,
        [
            ("a".into(), "3".into()),
            ("b".into(), "1".into()),
            ("c".into(), "2".into())
        ]
    );
    assert_eq!(
        d.descendants()
            .filter(|n| n.has_tag_name("polygon"))
            .count(),
        1
    );
    let legend: Vec<&str> = d
        .descendants()
        .filter(|n| n.attribute("class") == Some("legend") && n.has_tag_name("text"))
        .filter_map(|n| n.text())
        .collect();
    assert_eq!(legend, ["a", "b", "c"]);
}
