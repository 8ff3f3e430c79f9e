//! Criterion benchmarks of the core, native: one whole calibration per method against the
//! simulator (paper noise, one sample per pose), one estimator solve, and a Monte Carlo batch.
//! Run: `cargo bench -p headcal-core --bench calibration`.

use criterion::{Criterion, criterion_group, criterion_main};
use headcal_core::estimate::{LmOptions, PoseData, estimate_offsets};
use headcal_core::experiment::{self, ExperimentConfig, StartConfig};
use headcal_core::sim::{self, SimConfig, SimulatedHead};
use headcal_core::{Calibration, Method, MethodConfig};
use std::f64::consts::PI;
use std::hint::black_box;

fn one_calibration(c: &mut Criterion) {
    let mut group = c.benchmark_group("calibration");
    for method in Method::ALL {
        group.bench_function(method.name(), |b| {
            let mut seed = 0;
            b.iter(|| {
                seed += 1;
                let mut head = SimulatedHead::new(SimConfig::random(seed, 0.5));
                let mut cal = Calibration::new(method, MethodConfig::default());
                black_box(sim::run(&mut cal, &mut head))
            })
        });
    }
    group.finish();
}

fn estimator(c: &mut Criterion) {
    let config = MethodConfig::default();
    let mut head = SimulatedHead::new(SimConfig::random(3, 0.5));
    let mut cal = Calibration::new(Method::Designed, config.clone());
    let report = sim::run(&mut cal, &mut head);
    let data: Vec<PoseData> = report
        .poses
        .iter()
        .map(|m| PoseData::from_measurement(m, &config.noise, config.imu))
        .collect();
    let model = config.measurement_model();
    c.bench_function("estimator/global-11-poses", |b| {
        b.iter(|| black_box(estimate_offsets(&model, &data, &LmOptions::default())))
    });
    let warm = report.offsets.unwrap();
    c.bench_function("estimator/warm-11-poses", |b| {
        b.iter(|| black_box(estimate_offsets(&model, &data, &LmOptions::warm(warm))))
    });
}

fn monte_carlo(c: &mut Criterion) {
    let mut group = c.benchmark_group("monte-carlo-10-trials");
    group.sample_size(10);
    for method in Method::ALL {
        let exp = ExperimentConfig {
            trials: 10,
            methods: vec![method],
            ..ExperimentConfig::default()
        };
        let start = StartConfig {
            tilt: PI / 6.0,
            swing: PI / 6.0,
        };
        group.bench_function(method.name(), |b| {
            b.iter(|| black_box(experiment::run_configuration(&exp, method, 0, start, 0..10)))
        });
    }
    group.finish();
}

criterion_group!(benches, one_calibration, estimator, monte_carlo);
criterion_main!(benches);
