//! The command-line jobs run as a user runs them: the real binary, its output and exit codes.

use headcal_testkit::cli::json_of;
use serde_json::Value;

fn headcal(args: &[&str]) -> std::process::Output {
    headcal_testkit::cli::run(env!("CARGO_BIN_EXE_headcal"), args)
}

#[test]
fn experiment_paper_json_has_the_documented_shape() {
    let out = headcal(&[
        "experiment",
        "paper",
        "--trials",
        "6",
        "--seed",
        "3",
        "--json",
    ]);
    let v = json_of(&out);
    assert_eq!(v["noise_variance"], 0.0034);
    assert_eq!(v["trials"], 6);
    assert_eq!(v["seed"], 3);
    let results = v["results"].as_array().unwrap();
    assert_eq!(results.len(), 16, "4 methods x 4 configurations");
    let methods: Vec<&str> = results
        .iter()
        .map(|r| r["method"].as_str().unwrap())
        .collect();
    for m in ["systematic", "broyden", "broyden-safe", "designed"] {
        assert_eq!(methods.iter().filter(|x| **x == m).count(), 4);
    }
    for r in results {
        assert_eq!(r["trials"], 6);
        assert!(r["failures"].as_u64().unwrap() <= 6);
        for key in ["mae", "rmse", "crb"] {
            for j in ["tilt", "swing", "pan"] {
                assert!(r[key][j].as_f64().unwrap() >= 0.0, "{key}.{j}");
            }
        }
        assert!(r["config"]["tilt"].as_f64().unwrap() > 0.0);
    }
}

#[test]
fn experiment_tables_print_beside_the_paper() {
    let out = headcal(&[
        "experiment",
        "paper",
        "--trials",
        "3",
        "--methods",
        "broyden",
    ]);
    assert!(out.status.success());
    let text = String::from_utf8_lossy(&out.stdout);
    assert!(text.contains("broyden"));
    assert!(
        text.contains("0.0812 0.0309 0.1334"),
        "Table II's first row:\n{text}"
    );
    assert!(!text.contains("systematic —"));
}

#[test]
fn experiment_table_columns_line_up_with_units_in_the_headers() {
    let out = headcal(&[
        "experiment",
        "paper",
        "--trials",
        "2",
        "--methods",
        "designed",
    ]);
    assert!(out.status.success());
    let text = String::from_utf8_lossy(&out.stdout);
    let table: Vec<&str> = text
        .lines()
        .skip_while(|l| !l.starts_with("start (rad)"))
        .take(5)
        .collect();
    assert_eq!(table.len(), 5, "{text}");
    // `(pi/6, pi/6)` and `(pi/6, pi/12)` differ in width; every row ends where the header
    // does, and each column's cells end at the header's column.
    let width = |l: &str| l.chars().count();
    assert!(table.iter().all(|l| width(l) == width(table[0])), "{text}");
    let header = table[0];
    for unit in ["MAE (rad)", "RMSE (rad)", "CRB (rad)", "moves (mean)"] {
        let end = header.find(unit).unwrap() + unit.len();
        for row in &table[1..] {
            assert_ne!(
                row.as_bytes()[end - 1],
                b' ',
                "{unit} column misaligned:\n{text}"
            );
            assert!(
                end == row.len() || row.as_bytes()[end] == b' ',
                "{unit}:\n{text}"
            );
        }
    }
    let out = headcal(&["experiment", "basin", "--trials", "1", "--grid", "3"]);
    let text = String::from_utf8_lossy(&out.stdout);
    let rows: Vec<&str> = text.lines().skip(1).collect();
    assert_eq!(rows.len(), 4, "{text}");
    assert!(rows.iter().all(|l| l.len() == rows[0].len()), "{text}");
}

#[test]
fn calibrate_sim_finds_the_truth_within_its_uncertainty() {
    let out = headcal(&[
        "calibrate",
        "--robot",
        "sim",
        "--method",
        "designed",
        "--offsets",
        "20,-12,15",
        "--samples",
        "10",
        "--seed",
        "5",
        "--json",
    ]);
    let v = json_of(&out);
    let report = &v["report"];
    assert_eq!(report["method"], "designed");
    assert_eq!(report["verdict"]["status"], "converged");
    for j in ["tilt", "swing", "pan"] {
        let err = report["offsets"][j].as_f64().unwrap() - v["truth"][j].as_f64().unwrap();
        let sigma = report["sigma"][j].as_f64().unwrap();
        assert!(err.abs() < 4.0 * sigma, "{j}: error {err} vs sigma {sigma}");
    }
    let stderr = String::from_utf8_lossy(&out.stderr);
    assert!(stderr.contains("pose  0"), "progress on stderr:\n{stderr}");
}

#[test]
fn bad_arguments_get_a_clear_error_and_exit_code_2() {
    for args in [
        vec!["experiment", "paper", "--trials", "0"],
        vec!["calibrate", "--method", "newton"],
        vec!["calibrate", "--offsets", "1,2"],
        vec!["calibrate", "--offsets", "1,nan,2"],
        vec!["experiment", "basin", "--grid", "x"],
        vec!["frobnicate"],
    ] {
        let out = headcal(&args);
        assert_eq!(out.status.code(), Some(2), "{args:?}");
        assert!(!out.stderr.is_empty());
    }
    let out = headcal(&["calibrate", "--method", "newton"]);
    assert!(String::from_utf8_lossy(&out.stderr).contains("unknown method"));
    let out = headcal(&["experiment", "basin", "--max", "3"]);
    assert_eq!(out.status.code(), Some(1));
    assert!(String::from_utf8_lossy(&out.stderr).contains("--max"));
}

#[test]
fn basin_json_is_a_grid_of_rates() {
    let out = headcal(&[
        "experiment",
        "basin",
        "--method",
        "broyden",
        "--trials",
        "4",
        "--grid",
        "3",
        "--json",
    ]);
    assert!(out.status.success());
    let v: Value = serde_json::from_slice(&out.stdout).unwrap();
    let rows = v["success"].as_array().unwrap();
    assert_eq!(rows.len(), 3);
    for row in rows {
        let row = row.as_array().unwrap();
        assert_eq!(row.len(), 3);
        assert!(
            row.iter()
                .all(|x| (0.0..=1.0).contains(&x.as_f64().unwrap()))
        );
    }
}

/// `bench-edge` starts the binary it is given, measures it and prints one column of figures:
/// small numbers here (the real run is in docs/benchmarks.md), against this very binary.
#[test]
fn bench_edge_measures_a_server_it_starts_and_prints_its_figures() {
    let bin = env!("CARGO_BIN_EXE_headcal");
    let src = concat!(env!("CARGO_MANIFEST_DIR"), "/src/server");
    let out = headcal(&[
        "bench-edge",
        "--server",
        bin,
        "--src",
        src,
        "--requests",
        "20",
        "--seconds",
        "1",
        "--slow",
        "4",
        "--idle",
        "10",
    ]);
    let text = String::from_utf8_lossy(&out.stdout);
    assert!(
        out.status.success(),
        "{text}{}",
        String::from_utf8_lossy(&out.stderr)
    );
    let cell = |row: &str| -> String {
        let line = text
            .lines()
            .find(|l| l.starts_with(&format!("| {row}")))
            .unwrap_or_else(|| panic!("no row {row:?} in\n{text}"));
        line.split('|').nth(2).unwrap().trim().to_string()
    };
    assert_eq!(cell("IMU samples missing"), "0", "{text}");
    assert!(cell("IMU stream").contains("at 100 Hz"), "{text}");
    assert!(
        cell("new WebSocket hello").ends_with("0 unserved"),
        "{text}"
    );
    let kib: f64 = cell("RSS per idle observer").parse().expect("a number");
    assert!(kib.is_finite(), "{text}");
    let (all, code) = cell("edge lines")
        .split_once(" / ")
        .map_or((0, 0), |(a, c)| {
            (a.parse().unwrap_or(0), c.parse().unwrap_or(0))
        });
    assert!(all > code && code > 100, "{text}");
}
