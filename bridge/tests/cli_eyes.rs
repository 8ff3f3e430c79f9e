//! `headcal experiment eyes` as a user runs it.

use serde_json::Value;

fn headcal(args: &[&str]) -> std::process::Output {
    headcal_testkit::cli::run(env!("CARGO_BIN_EXE_headcal"), args)
}

#[test]
fn experiment_eyes_json_reports_each_offset_against_its_bound() {
    let out = headcal(&["experiment", "eyes", "--runs", "6", "--seed", "3", "--json"]);
    let v: Value = serde_json::from_slice(&out.stdout).expect("one JSON object");
    assert_eq!(v["runs"], 6);
    assert_eq!(v["failures"], 0);
    assert_eq!(v["poses"], 8);
    assert!(v["robot_seconds"].as_f64().unwrap() <= 20.0, "{v}");
    let offsets = v["offsets"].as_array().unwrap();
    let names: Vec<&str> = offsets
        .iter()
        .map(|o| o["offset"].as_str().unwrap())
        .collect();
    assert_eq!(names, ["tilt", "version", "vergence"]);
    for o in offsets {
        let (rmse, bound) = (
            o["rmse_deg"].as_f64().unwrap(),
            o["bound_deg"].as_f64().unwrap(),
        );
        assert!(rmse > 0.0 && bound > 0.0 && rmse < 0.1, "{o}");
    }
    // The exit code is the target's verdict, and the JSON says the same.
    assert_eq!(out.status.success(), v["met"].as_bool().unwrap());
}

#[test]
fn experiment_eyes_refuses_a_non_positive_noise() {
    let out = headcal(&["experiment", "eyes", "--runs", "1", "--pixel-sigma", "0"]);
    assert!(!out.status.success());
    assert!(String::from_utf8_lossy(&out.stderr).contains("--pixel-sigma"));
}
