//! `headcal experiment realistic` and `headcal calibrate --preset` as a user runs them.

use serde_json::Value;
use std::process::Command;

fn headcal(args: &[&str]) -> std::process::Output {
    Command::new(env!("CARGO_BIN_EXE_headcal"))
        .args(args)
        .output()
        .expect("the headcal binary runs")
}

#[test]
fn experiment_realistic_json_has_the_documented_shape() {
    let out = headcal(&[
        "experiment",
        "realistic",
        "--trials",
        "4",
        "--seed",
        "5",
        "--json",
    ]);
    assert!(
        out.status.success(),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
    let v: Value = serde_json::from_slice(&out.stdout).expect("one JSON object");
    assert_eq!(v["preset"], "bno055");
    assert_eq!(v["trials"], 4);
    assert_eq!(v["seed"], 5);
    let results = v["results"].as_array().unwrap();
    let methods: Vec<(&str, &str)> = results
        .iter()
        .map(|r| (r["method"].as_str().unwrap(), r["model"].as_str().unwrap()))
        .collect();
    assert_eq!(
        methods,
        [
            ("paper", "paper"),
            ("extended", "extended"),
            ("time-optimal", "extended")
        ]
    );
    for r in results {
        assert_eq!(r["trials"], 4);
        assert!(r["failures"].as_u64().unwrap() <= 4);
        for key in ["rmse", "max", "bound"] {
            for j in ["tilt", "swing", "pan"] {
                assert!(r[key][j].as_f64().unwrap() >= 0.0, "{key}.{j}");
            }
        }
        let mean = r["robot_seconds"]["mean"].as_f64().unwrap();
        assert!(mean > 0.0 && mean <= r["robot_seconds"]["max"].as_f64().unwrap());
    }
    // The extended model's zero is far better than the paper model's on a head with error
    // sources (radians).
    assert!(
        results[1]["rmse"]["tilt"].as_f64().unwrap()
            < 0.2 * results[0]["rmse"]["tilt"].as_f64().unwrap()
    );
}

#[test]
fn bad_realistic_arguments_are_refused() {
    let out = headcal(&["experiment", "realistic", "--preset", "mpu6050"]);
    assert_eq!(out.status.code(), Some(2));
    let out = headcal(&[
        "experiment",
        "realistic",
        "--trials",
        "1",
        "--target-deg",
        "0",
    ]);
    assert_eq!(out.status.code(), Some(1));
    assert!(String::from_utf8_lossy(&out.stderr).contains("--target-deg"));
}

#[test]
fn calibrate_with_a_preset_reports_the_error_sources_and_the_time() {
    let out = headcal(&[
        "calibrate",
        "--preset",
        "bno055",
        "--samples",
        "100",
        "--target-deg",
        "0.05",
        "--json",
    ]);
    assert!(
        out.status.success(),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
    let v: Value = serde_json::from_slice(&out.stdout).expect("one JSON object");
    let report = &v["report"];
    assert_eq!(report["model"]["set"], "offsets+mount+bias+scale");
    assert_eq!(report["model"]["parameters"].as_array().unwrap().len(), 8);
    assert!(report["model"]["identifiability"]["rank"].as_u64() == Some(11));
    let texts: Vec<&str> = report["model"]["not_estimated"]
        .as_array()
        .unwrap()
        .iter()
        .map(|f| f["text"].as_str().unwrap())
        .collect();
    assert!(texts.iter().any(|t| t.contains("mount z")), "{texts:?}");
    let seconds = report["robot_seconds"].as_f64().unwrap();
    assert!(seconds > 0.0 && seconds < 60.0, "{seconds}");
    let stderr = String::from_utf8_lossy(&out.stderr);
    assert!(stderr.contains(" s  residual"), "{stderr}");
    assert!(stderr.contains("bound ["), "{stderr}");
}
