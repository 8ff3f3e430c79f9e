//! `headcal experiment realistic` and `headcal calibrate --preset` as a user runs them.

use headcal_testkit::cli::json_of;
use serde_json::Value;
use std::process::Command;

fn headcal(args: &[&str]) -> std::process::Output {
    headcal_testkit::cli::run(env!("CARGO_BIN_EXE_headcal"), args)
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
    let v = json_of(&out);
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
    let v = json_of(&out);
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

/// The official iCub models' robots folder in the cache `scripts/setup.sh` fills, if there.
fn icub_robots() -> Option<std::path::PathBuf> {
    let home = std::env::var_os("HOME")?;
    let dir = std::path::Path::new(&home)
        .join(".cache/headcal/icub-models-3.2.0/icub_models-3.2.0.data/data/share/iCub/robots");
    dir.is_dir().then_some(dir)
}

#[test]
fn experiment_realistic_runs_on_a_urdf_chain_or_says_it_uses_the_built_in_one() {
    // No iCub models where it looks by default: the built-in chain, with a note.
    let empty = std::env::temp_dir().join(format!("headcal-nocache-{}", std::process::id()));
    std::fs::create_dir_all(&empty).unwrap();
    let out = Command::new(env!("CARGO_BIN_EXE_headcal"))
        .args(["experiment", "realistic", "--trials", "2", "--json"])
        .env("XDG_CACHE_HOME", &empty)
        .output()
        .unwrap();
    let stderr = String::from_utf8_lossy(&out.stderr);
    assert!(out.status.success(), "{stderr}");
    assert!(
        stderr.contains("note:")
            && stderr.contains("iCubGazeboV2_7")
            && stderr.contains("built-in"),
        "{stderr}"
    );
    let v: Value = serde_json::from_slice(&out.stdout).unwrap();
    assert_eq!(v["head"], "the built-in iCub chain");

    // A URDF that is not there is an error, not a silent fallback.
    let out = headcal(&[
        "experiment",
        "realistic",
        "--trials",
        "1",
        "--urdf",
        "/nonexistent/model.urdf",
    ]);
    assert_eq!(out.status.code(), Some(1));
    assert!(String::from_utf8_lossy(&out.stderr).contains("/nonexistent/model.urdf"));

    // An official iCub's URDF: its own chain and limits (skipped without the cache).
    let Some(robots) = icub_robots() else {
        eprintln!(
            "skipped the URDF part: the official iCub models are not cached (scripts/setup.sh)"
        );
        return;
    };
    let urdf = robots.join("iCubGazeboV2_7/model.urdf");
    let out = headcal(&[
        "experiment",
        "realistic",
        "--trials",
        "3",
        "--urdf",
        urdf.to_str().unwrap(),
        "--json",
    ]);
    let v = json_of(&out);
    assert!(
        v["head"].as_str().unwrap().contains("iCubGazeboV2_7"),
        "{}",
        v["head"]
    );
    let results = v["results"].as_array().unwrap();
    // The paper's model is biased by the error sources on this chain too; the extended one
    // is not.
    assert_eq!(results[1]["failures"], 0);
    assert!(
        results[1]["rmse"]["tilt"].as_f64().unwrap()
            < 0.2 * results[0]["rmse"]["tilt"].as_f64().unwrap()
    );
}
