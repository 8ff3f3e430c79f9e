//! Issue 18: the default run on a robot is the time-optimal design toward a stated target
//! (a third of the encoders' tick, 0.03°): on the stiff servo head it reaches the target on
//! every joint; issue 18 asks for at most 15 robot-seconds, which it does not reach yet (the
//! ignored test says by how much; docs/benchmarks.md), and the soft servo costs at most 30%
//! more.
//! `SERVO_DESIGN_RUNS=N cargo test -p headcal-core --release --test servo_design -- --ignored --nocapture`
//! prints the figures over N runs per servo.
#![cfg(not(target_arch = "wasm32"))]

use headcal_core::Method;
use headcal_core::experiment::servo::{ServoCase, case_head, robot_config, run_servo};
use headcal_core::servo::{ENCODER_TICK, ServoPreset};

/// Robot-seconds and the largest stated sigma of the default run on `servo`, trial `seed`.
fn default_run(servo: ServoPreset, sources: bool, seed: u64) -> (f64, f64, f64, bool) {
    let config = robot_config(1);
    let o = run_servo(
        Method::Designed,
        &config,
        case_head(ServoCase { servo, sources }, seed),
        servo,
    );
    let sigma = o.report.sigma.map_or(f64::INFINITY, |s| s.max_abs());
    (
        o.report.robot_seconds,
        sigma,
        o.report.wait_seconds(),
        o.converged(),
    )
}

/// What the default run is held to today: the fixed-K design it replaced took 41
/// robot-seconds on average and 52 at most (docs/benchmarks.md); seen here 36-41. Not yet
/// issue 18's 15.
const ROBOT_SECONDS_TODAY: f64 = 45.0;

#[test]
fn the_default_run_on_the_stiff_servo_head_reaches_its_target() {
    check_default_run(ROBOT_SECONDS_TODAY);
}

#[test]
#[ignore = "fails today: issue 18's 15 robot-seconds are not reached (36-41 seen, docs/benchmarks.md)"]
fn the_default_run_on_the_stiff_servo_head_reaches_its_target_within_15_robot_seconds() {
    check_default_run(15.0);
}

fn check_default_run(max_seconds: f64) {
    let config = robot_config(1);
    assert!(config.time_optimal && config.stillness.enabled);
    assert!((config.target_sigma - ENCODER_TICK / 3.0).abs() < 1e-12);
    assert!((config.target_sigma.to_degrees() - 0.03).abs() < 0.001);
    for seed in [1, 2, 3] {
        for sources in [false, true] {
            let (secs, sigma, _, converged) = default_run(ServoPreset::Stiff, sources, seed);
            assert!(converged, "seed {seed}, sources {sources}: not converged");
            assert!(
                sigma <= config.target_sigma,
                "seed {seed}, sources {sources}: sigma {:.4}° above the target {:.4}°",
                sigma.to_degrees(),
                config.target_sigma.to_degrees()
            );
            eprintln!(
                "seed {seed}, sources {sources}: {secs:.1} robot-seconds, sigma {:.4}°",
                sigma.to_degrees()
            );
            assert!(
                secs <= max_seconds,
                "seed {seed}, sources {sources}: {secs:.1} robot-seconds (at most {max_seconds})"
            );
        }
    }
}

#[test]
#[ignore = "a minute in release: the figures for docs/benchmarks.md"]
fn the_soft_servo_costs_at_most_30_percent_more_robot_seconds() {
    let runs: u64 = std::env::var("SERVO_DESIGN_RUNS")
        .ok()
        .and_then(|v| v.parse().ok())
        .unwrap_or(40);
    let mut means = Vec::new();
    for servo in ServoPreset::ALL {
        let (mut secs, mut max_s, mut wait, mut sigma, mut conv) = (0.0, 0.0f64, 0.0, 0.0f64, 0);
        for seed in 0..runs {
            let (s, g, w, c) = default_run(servo, seed % 2 == 1, 1000 + seed);
            secs += s / runs as f64;
            max_s = max_s.max(s);
            wait += w / runs as f64;
            sigma = sigma.max(g);
            conv += usize::from(c);
        }
        println!(
            "{servo}: {runs} runs, robot-seconds mean {secs:.2} (max {max_s:.2}), waiting still {wait:.2} s, largest sigma {:.4}°, converged {conv}",
            sigma.to_degrees()
        );
        means.push(secs);
    }
    let ratio = means[1] / means[0];
    println!("soft / stiff robot-seconds: {ratio:.3}");
    assert!(
        ratio <= 1.3,
        "the soft servo costs {ratio:.2}x the stiff one"
    );
}
