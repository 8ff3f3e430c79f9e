//! `headcal experiment paper|basin --figures DIR`: the SVG files parse, hold the expected
//! series, carry title, axis labels with units, legend and caption; the console's chart
//! functions draw the same bytes from the same data; the progress bar never reaches a
//! non-terminal stderr.

use headcal_core::IterationEvent;
use headcal_testkit::serve::temp_dir;
use roxmltree::{Document, Node};
use serde_json::Value;
use std::path::Path;
use std::process::{Command, Output};

const BIN: &str = env!("CARGO_BIN_EXE_headcal");

fn headcal(args: &[&str]) -> Output {
    let out = Command::new(BIN).args(args).output().expect("runs headcal");
    assert!(
        out.status.success(),
        "{args:?}: {}",
        String::from_utf8_lossy(&out.stderr)
    );
    out
}

fn read(dir: &Path, name: &str) -> String {
    std::fs::read_to_string(dir.join(name)).unwrap_or_else(|e| panic!("{name}: {e}"))
}

/// The panels of a figure: the nested `<svg class="chart">` elements.
fn panels<'a>(d: &'a Document<'a>) -> Vec<Node<'a, 'a>> {
    d.descendants()
        .filter(|n| n.has_tag_name("svg") && n.attribute("class") == Some("chart"))
        .collect()
}

/// (name, point count) of each series of a panel.
fn series(panel: Node) -> Vec<(String, usize)> {
    panel
        .descendants()
        .filter(|n| n.attribute("class") == Some("series"))
        .map(|n| {
            (
                n.attribute("data-name").unwrap().to_string(),
                n.attribute("data-points").unwrap().parse().unwrap(),
            )
        })
        .collect()
}

fn texts<'a>(n: Node<'a, 'a>) -> Vec<&'a str> {
    n.descendants()
        .filter(|n| n.has_tag_name("text"))
        .filter_map(|n| n.text())
        .collect()
}

fn class_texts<'a>(n: Node<'a, 'a>, class: &str) -> Vec<&'a str> {
    n.descendants()
        .filter(|n| n.has_tag_name("text") && n.attribute("class") == Some(class))
        .filter_map(|n| n.text())
        .collect()
}

/// Title, caption with the command and seed, and every panel's axis labels with units
/// and a legend.
fn assert_is_a_complete_figure(name: &str, d: &Document, seed: &str) {
    let root = d.root_element();
    assert_eq!(class_texts(root, "figure-title").len(), 1, "{name}: title");
    let caption = class_texts(root, "caption").join(" ");
    assert!(
        caption.contains("Made by `headcal experiment")
            && caption.contains(&format!("--seed {seed}")),
        "{name}: caption {caption:?}"
    );
    for p in panels(d) {
        let labels = class_texts(p, "label");
        assert_eq!(labels.len(), 2, "{name}: x and y labels, got {labels:?}");
        assert!(
            labels.iter().all(|l| l.contains('(') && l.ends_with(')')),
            "{name}: units in {labels:?}"
        );
        assert!(!class_texts(p, "legend").is_empty(), "{name}: a legend");
    }
}

#[test]
fn paper_figures_parse_and_hold_the_expected_series() {
    let dir = temp_dir("figures");
    let d = dir.to_str().unwrap();
    let out = headcal(&[
        "experiment",
        "paper",
        "--trials",
        "3",
        "--seed",
        "2",
        "--json",
        "--figures",
        d,
        "--no-png",
    ]);
    // --json stays one object on stdout.
    let v: Value = serde_json::from_slice(&out.stdout).expect("one JSON object");
    assert_eq!(v["results"].as_array().unwrap().len(), 16);
    let mut names: Vec<String> = std::fs::read_dir(&dir)
        .unwrap()
        .map(|e| e.unwrap().file_name().to_string_lossy().into_owned())
        .collect();
    names.sort();
    assert_eq!(
        names,
        [
            "errors.svg",
            "fig2.svg",
            "fig3.svg",
            "fig4.svg",
            "fig5.svg",
            "run.json",
            "run.svg",
            "table3.svg"
        ]
    );

    for (n, start) in [
        (2, "(π/6, π/6)"),
        (3, "(π/6, π/12)"),
        (4, "(π/12, π/6)"),
        (5, "(π/12, π/12)"),
    ] {
        let name = format!("fig{n}.svg");
        let text = read(&dir, &name);
        let doc = Document::parse(&text).unwrap();
        assert_is_a_complete_figure(&name, &doc, "2");
        let title = class_texts(doc.root_element(), "figure-title")[0];
        assert!(
            title.contains(&format!("Fig. {n}")) && title.contains(start),
            "{title}"
        );
        let ps = panels(&doc);
        assert_eq!(ps.len(), 2, "tilt above swing");
        for (p, joint) in ps.iter().zip(["tilt", "swing"]) {
            assert!(texts(*p).contains(&joint), "{name}: panel {joint}");
            let s = series(*p);
            let methods: Vec<&str> = s.iter().map(|(m, _)| m.as_str()).collect();
            assert_eq!(methods, ["broyden", "broyden-safe", "designed"], "{name}");
            // Every method measures its start pose and at least one more.
            assert!(s.iter().all(|(_, k)| *k >= 2 && *k <= 41), "{name}: {s:?}");
            assert_eq!(
                class_texts(*p, "legend"),
                ["broyden", "broyden-safe", "designed", "true zero"]
            );
        }
    }

    let text = read(&dir, "errors.svg");
    let doc = Document::parse(&text).unwrap();
    assert_is_a_complete_figure("errors.svg", &doc, "2");
    let ps = panels(&doc);
    assert_eq!(ps.len(), 12, "4 methods x 3 joints");
    for (i, p) in ps.iter().enumerate() {
        let s = series(*p);
        assert_eq!(s[0].1, 25, "25 bins: {s:?}");
        let bound = s
            .iter()
            .find(|(n, _)| n == "N(0, CRB²)")
            .expect("the bound's density");
        assert_eq!(bound.1, 81);
        let legend = class_texts(*p, "legend").join(" | ");
        assert!(legend.contains("CRB ±1σ = "), "panel {i}: {legend}");
        assert_eq!(
            p.descendants()
                .filter(|n| n.attribute("class") == Some("span"))
                .count(),
            1
        );
    }

    let text = read(&dir, "table3.svg");
    let doc = Document::parse(&text).unwrap();
    assert_is_a_complete_figure("table3.svg", &doc, "2");
    let ps = panels(&doc);
    assert_eq!(ps.len(), 3, "broyden, broyden-safe, the paper's");
    for p in &ps {
        let names: Vec<String> = series(*p).into_iter().map(|s| s.0).collect();
        assert_eq!(names, ["r31", "r32", "r13", "r23", "r33"]);
    }
    // The paper's panel: its ten published rows.
    assert!(series(ps[2]).iter().all(|(_, k)| *k == 10));
}

#[test]
fn the_console_draws_the_run_figure_s_charts_byte_for_byte() {
    let dir = temp_dir("figures-run");
    headcal(&[
        "experiment",
        "paper",
        "--trials",
        "1",
        "--methods",
        "broyden-safe",
        "--figures",
        dir.to_str().unwrap(),
        "--no-png",
    ]);
    let data: Value = serde_json::from_str(&read(&dir, "run.json")).unwrap();
    let its: Vec<IterationEvent> =
        serde_json::from_value(data["trace"]["iterations"].clone()).expect("iteration events");
    assert!(its.len() >= 3);
    let floor = data["noise_floor"].as_f64().unwrap();
    let figure = read(&dir, "run.svg");
    // The console's own functions (web/src/plots.rs, what dom/view.rs calls), at the width
    // the figure draws them.
    let joints = headcal_web::plots::joints_chart(&its, 560.0);
    let settling = headcal_web::plots::settling_chart(&its, 560.0);
    let residual = headcal_web::plots::residual_chart(&its, floor, 560.0);
    assert!(figure.contains(&settling), "the settling chart differs");
    assert!(
        figure.contains(&joints),
        "the joints chart differs:\n{joints}\n\n{figure}"
    );
    assert!(figure.contains(&residual), "the residual chart differs");
    let doc = Document::parse(&figure).unwrap();
    assert_is_a_complete_figure("run.svg", &doc, "1");
    let names: Vec<String> = series(panels(&doc)[0]).into_iter().map(|s| s.0).collect();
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
}

#[test]
fn basin_figures_have_one_heat_map_per_method_with_a_colour_scale() {
    let dir = temp_dir("figures-basin");
    let out = headcal(&[
        "experiment",
        "basin",
        "--method",
        "broyden,designed",
        "--trials",
        "2",
        "--grid",
        "3",
        "--seed",
        "4",
        "--json",
        "--figures",
        dir.to_str().unwrap(),
        "--no-png",
    ]);
    let v: Value = serde_json::from_slice(&out.stdout).expect("one JSON object");
    let maps = v["maps"].as_array().unwrap();
    assert_eq!(maps.len(), 2);
    let text = read(&dir, "basin.svg");
    let doc = Document::parse(&text).unwrap();
    let ps = panels(&doc);
    assert_eq!(ps.len(), 2);
    for (p, (m, map)) in ps.iter().zip(["broyden", "designed"].iter().zip(maps)) {
        assert!(texts(*p).contains(m));
        let cells: Vec<f64> = p
            .descendants()
            .filter_map(|n| n.attribute("data-value"))
            .map(|v| v.parse().unwrap())
            .collect();
        assert_eq!(cells.len(), 9);
        // Row 0 first: the cells hold the JSON's rates.
        let want: Vec<f64> = map["success"]
            .as_array()
            .unwrap()
            .iter()
            .flat_map(|r| r.as_array().unwrap().iter().map(|x| x.as_f64().unwrap()))
            .collect();
        for (a, b) in cells.iter().zip(&want) {
            assert!((a - b).abs() < 1e-4, "{cells:?} vs {want:?}");
        }
        let t = texts(*p);
        for s in [
            "start tilt (deg)",
            "start swing (deg)",
            "success (%)",
            "0",
            "100",
        ] {
            assert!(t.contains(&s), "{s} missing in {t:?}");
        }
    }
    let caption = class_texts(doc.root_element(), "caption").join(" ");
    assert!(
        caption.contains("--method broyden,designed") && caption.contains("--seed 4"),
        "{caption}"
    );
}

#[test]
fn no_progress_reaches_a_non_terminal_stderr() {
    for args in [
        vec![
            "experiment",
            "paper",
            "--trials",
            "2",
            "--methods",
            "designed",
            "--json",
        ],
        vec![
            "experiment",
            "paper",
            "--trials",
            "2",
            "--methods",
            "designed",
        ],
        vec![
            "experiment",
            "basin",
            "--trials",
            "2",
            "--grid",
            "2",
            "--json",
        ],
    ] {
        let out = headcal(&args);
        assert!(
            out.stderr.is_empty(),
            "{args:?}: {}",
            String::from_utf8_lossy(&out.stderr)
        );
        if args.contains(&"--json") {
            let text = String::from_utf8(out.stdout).unwrap();
            assert_eq!(text.lines().count(), 1, "{text}");
            let _: Value = serde_json::from_str(&text).expect("one JSON object");
        }
    }
}

#[test]
fn a_terminal_gets_a_progress_bar_with_trials_and_an_eta() {
    // util-linux's `script` runs the command on a pseudo-terminal.
    if Command::new("script").arg("--version").output().is_err() {
        eprintln!("skipped: no `script` (util-linux) to provide a terminal");
        return;
    }
    let cmd = format!("{BIN} experiment basin --trials 30 --grid 3 --json");
    let out = Command::new("script")
        .args(["-qec", &cmd, "/dev/null"])
        .output()
        .expect("script runs");
    let text = String::from_utf8_lossy(&out.stdout);
    assert!(out.status.success(), "{text}");
    assert!(
        text.contains("experiment basin") && text.contains("/270 trials") && text.contains("ETA"),
        "{text}"
    );
}
