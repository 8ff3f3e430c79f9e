//! Issue 18's statistics on the servo-level head: designed and broyden-safe as an owner runs
//! them (`MethodConfig::for_robot` with the robot's bno055 preset: the automatic model, the
//! chain check, the stillness gate, the time-optimal design toward a third of the tick) over
//! many runs per case (stiff/soft servo × with/without the IMU's error sources), on virtual
//! time; and what the soft servo costs over the stiff one. Ignored by
//! default (minutes in release); run with
//! `SERVO_RUNS=200 cargo test -p headcal-core --release --test servo_statistics -- --ignored --nocapture`.
//! The numbers are in docs/benchmarks.md.
#![cfg(not(target_arch = "wasm32"))]

use headcal_core::experiment::servo::{ServoCase, case_head, robot_config, run_servo};
use headcal_core::servo::ServoPreset;
use headcal_core::{Method, Verdict};

#[test]
#[ignore = "minutes in release: the statistics of docs/benchmarks.md"]
fn servo_head_statistics() {
    let runs: u64 = std::env::var("SERVO_RUNS")
        .ok()
        .and_then(|v| v.parse().ok())
        .unwrap_or(200);
    println!(
        "| method | servo | IMU error sources | runs | converged | within 3σ (all runs) | converged beyond 4σ | worst σ ratio among converged | stopped with a reason | robot-s mean (max) | of which waiting still |"
    );
    println!("| --- | --- | --- | --- | --- | --- | --- | --- | --- | --- | --- |");
    let mut beyond4 = 0;
    let mut cost = Vec::new();
    for method in [Method::Designed, Method::BroydenSafe] {
        for servo in ServoPreset::ALL {
            for sources in [false, true] {
                let case = ServoCase { servo, sources };
                let config = robot_config(1);
                let (mut conv, mut within, mut worst, mut stopped) = (0, 0, 0.0f64, 0);
                let (mut secs, mut secs_max, mut wait, mut over4) = (0.0, 0.0f64, 0.0, 0);
                // Wall time for the progress line only (the statistics are on robot time).
                #[allow(clippy::disallowed_methods)]
                let started = std::time::Instant::now();
                for seed in 0..runs {
                    let o = run_servo(method, &config, case_head(case, 1000 + seed), servo);
                    let r = o.sigma_ratio.unwrap_or(f64::INFINITY);
                    if r <= 3.0 {
                        within += 1;
                    }
                    match o.report.verdict {
                        Verdict::Converged { .. } => {
                            conv += 1;
                            worst = worst.max(r);
                            if r > 4.0 {
                                over4 += 1;
                            }
                        }
                        _ => stopped += 1,
                    }
                    secs += o.report.robot_seconds / runs as f64;
                    secs_max = secs_max.max(o.report.robot_seconds);
                    wait += o.report.wait_seconds() / runs as f64;
                }
                eprintln!(
                    "{method} {servo} sources {sources}: {runs} runs in {:.0} s",
                    started.elapsed().as_secs_f64()
                );
                beyond4 += over4;
                cost.push((method, servo, sources, secs));
                println!(
                    "| {method} | {servo} | {} | {runs} | {conv} | {:.1}% | {over4} | {worst:.2} | {stopped} | {secs:.1} ({secs_max:.1}) | {wait:.1} |",
                    if sources {
                        "drawn within the bno055 spreads"
                    } else {
                        "none"
                    },
                    100.0 * within as f64 / runs as f64,
                );
            }
        }
    }
    println!("converged beyond 4 sigma, all cases: {beyond4}");
    for method in [Method::Designed, Method::BroydenSafe] {
        for sources in [false, true] {
            let of = |servo| {
                cost.iter()
                    .find(|c| c.0 == method && c.1 == servo && c.2 == sources)
                    .map_or(f64::NAN, |c| c.3)
            };
            println!(
                "{method}, sources {sources}: soft / stiff robot-seconds {:.3}",
                of(ServoPreset::Soft) / of(ServoPreset::Stiff)
            );
        }
    }
}
