//! The bridge's simulated head with an IMU preset (`[imu] preset` in `--config`): a realistic
//! head with that IMU's error sources, drawn from the seed. Through the bridge,
//! `headcal calibrate --connect` takes the extended model the preset's IMU needs and finds
//! the head's zero within its uncertainty; the paper's three-offset model, on the same head,
//! is off by about the IMU's misalignment.

use headcal_testkit::serve::{Bridge, joints, temp_dir};
use serde_json::Value;

const BIN: &str = env!("CARGO_BIN_EXE_headcal");

/// Starts a bridge whose robot names the BNO055 preset, on a seeded head.
fn bno055_bridge() -> Bridge {
    let path = temp_dir("preset").join("robot.toml");
    std::fs::write(
        &path,
        "name = \"realistic head\"\n[imu]\npreset = \"bno055\"\n[sim]\nseed = 3\n",
    )
    .unwrap();
    Bridge::start(
        BIN,
        &["--config", path.to_str().unwrap(), "--time-scale", "20"],
    )
}

/// Runs `headcal calibrate --connect … --json` with `args`; returns the report.
fn calibrate(bridge: &Bridge, args: &[&str]) -> Value {
    let mut all = vec!["--method", "designed", "--samples", "50", "--json"];
    all.extend_from_slice(args);
    let out = bridge.calibrate(&all);
    let stderr = String::from_utf8_lossy(&out.stderr);
    assert!(
        matches!(out.status.code(), Some(0 | 3)),
        "calibrate failed: {stderr}"
    );
    let v: Value = serde_json::from_slice(&out.stdout).expect("JSON report on stdout");
    v["report"].clone()
}

#[test]
fn a_preset_head_through_the_bridge_is_calibrated_by_the_extended_model_and_biases_the_papers() {
    let bridge = bno055_bridge();
    let truth = bridge.truth_offsets();
    // The head has error sources: the banner's truth names them.
    let mount = &bridge.truth["sources"]["mount"];
    let tilt_mount = mount[0]
        .as_f64()
        .unwrap()
        .abs()
        .max(mount[1].as_f64().unwrap().abs());
    assert!(tilt_mount > 0.2f64.to_radians(), "{}", bridge.truth);
    // The hello announces the preset.
    let mut ws = bridge.connect();
    let hello = ws.hello("observe", None);
    assert_eq!(hello["imu_preset"], "bno055", "{hello}");
    assert_eq!(hello["robot"]["imu"], "accelerometer");
    drop(ws);

    // No --model: the preset's IMU gets the extended model.
    let extended = calibrate(&bridge, &[]);
    assert_eq!(extended["verdict"]["status"], "converged", "{extended}");
    assert_eq!(extended["model"]["set"], "offsets+mount+bias+scale");
    let found = joints(&extended["offsets"]);
    let sigma = joints(&extended["sigma"]);
    // The encoder tick (0.087°), which the estimator does not model, on top of 4 sigma.
    let tick = 0.087f64.to_radians();
    for k in 0..3 {
        let e = (found[k] - truth[k]).abs();
        assert!(
            e <= 4.0 * sigma[k] + tick,
            "extended, joint {k}: error {:.4}° sigma {:.4}°",
            e.to_degrees(),
            sigma[k].to_degrees()
        );
    }

    // The paper's model on the same head: off by far more than its own sigma claims.
    let paper = calibrate(&bridge, &["--model", "offsets"]);
    assert!(paper.get("model").is_none_or(Value::is_null), "{paper}");
    let found = joints(&paper["offsets"]);
    let sigma = joints(&paper["sigma"]);
    let worst = (0..3)
        .map(|k| ((found[k] - truth[k]).abs(), sigma[k]))
        .fold((0.0f64, 0.0f64), |a, b| if b.0 > a.0 { b } else { a });
    assert!(
        worst.0 > 0.2f64.to_radians() && worst.0 > 10.0 * worst.1,
        "paper model: worst error {:.4}° sigma {:.4}°",
        worst.0.to_degrees(),
        worst.1.to_degrees()
    );
}
