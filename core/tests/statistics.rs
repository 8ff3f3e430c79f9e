//! Statistics with fixed seeds: the model-based estimator reaches the Cramér-Rao bound, the
//! paper's Broyden diverges as often as the paper's noise makes it, ours does not.

use headcal_core::Method;
#[cfg(not(target_arch = "wasm32"))]
use headcal_core::estimate::{
    LmOptions, MeasurementModel, PoseData, cramer_rao_bound, estimate_offsets,
};
use headcal_core::experiment::{self, ExperimentConfig, PAPER_CONFIGS, StartConfig};
#[cfg(not(target_arch = "wasm32"))]
use headcal_core::rng::Rng;
#[cfg(not(target_arch = "wasm32"))]
use headcal_core::sim::{SimConfig, SimulatedHead};
#[cfg(not(target_arch = "wasm32"))]
use headcal_core::{HeadModel, Joints, NoiseModel, PoseMeasurement};

#[cfg(target_arch = "wasm32")]
use wasm_bindgen_test::wasm_bindgen_test as test;

// The statistics run natively only, at the counts their claims need: a browser test that
// computes for long blocks the test runner's WebDriver calls (they gave up after 15-20 s on a
// loaded machine). In wasm, `a_few_noisy_designed_calibrations_land_within_4_sigma` and the
// exact-recovery suites prove the build right.

/// Eleven poses spread over the limits (a fixed design, not the designed method's).
#[cfg(not(target_arch = "wasm32"))]
fn poses() -> Vec<Joints> {
    let mut v = vec![Joints::ZERO];
    for k in 0..10 {
        let a = k as f64 * std::f64::consts::TAU / 10.0;
        v.push(Joints::new(
            0.7 * a.cos(),
            0.7 * a.sin(),
            if k % 2 == 0 { 0.8 } else { -0.8 },
        ));
    }
    v
}

#[cfg(not(target_arch = "wasm32"))]
#[test]
fn estimator_rmse_is_the_cramer_rao_bound_over_2000_trials_natively() {
    let trials = 2000;
    let noise = NoiseModel::paper();
    let model = MeasurementModel {
        head: HeadModel::icub(),
        full_matrix: true,
    };
    let design = poses();
    let weight = 1.0 / noise.orientation_variance;
    let mut sq = [0.0; 3];
    let mut bound_sq = [0.0; 3];
    let mut rng = Rng::new(2024);
    for _ in 0..trials {
        let (t, s) = PAPER_CONFIGS[rng.next_u64() as usize % 4];
        let sim_config = SimConfig::paper_trial(t, s, &mut rng);
        let truth = sim_config.offsets;
        let mut head = SimulatedHead::new(sim_config);
        let data: Vec<PoseData> = design
            .iter()
            .map(|&e| {
                head.set_encoders(e);
                let obs = head.sample();
                PoseData::from_measurement(
                    &PoseMeasurement::new(e, &obs.imu, 0.0),
                    &noise,
                    obs.imu.kind(),
                )
            })
            .collect();
        let est = estimate_offsets(&model, &data, &LmOptions::default()).expect("identifiable");
        let visited: Vec<(Joints, f64)> = design.iter().map(|&e| (e, weight)).collect();
        let crb = cramer_rao_bound(&model, truth, &visited).unwrap();
        let err = est.offsets - truth;
        for i in 0..3 {
            sq[i] += experiment::wrap_angle(err.get(i)).powi(2);
            bound_sq[i] += crb[(i, i)];
        }
    }
    for (i, name) in Joints::NAMES.iter().enumerate() {
        let ratio = (sq[i] / bound_sq[i]).sqrt();
        println!("{name}: RMSE/CRB = {ratio:.3}");
        assert!((0.85..=1.15).contains(&ratio), "{name}: RMSE/CRB {ratio}");
    }
}

fn run(method: Method, trials: usize, seed: u64) -> Vec<experiment::MethodResult> {
    let exp = ExperimentConfig {
        trials,
        seed,
        methods: vec![method],
        ..ExperimentConfig::default()
    };
    PAPER_CONFIGS
        .iter()
        .enumerate()
        .map(|(ci, &(tilt, swing))| {
            let start = StartConfig { tilt, swing };
            experiment::run_configuration(&exp, method, ci, start, 0..trials).result(method, start)
        })
        .collect()
}

#[cfg(not(target_arch = "wasm32"))]
#[test]
fn paper_broyden_diverges_about_one_run_in_eight_and_ours_does_not() {
    let trials = 240;
    let paper = run(Method::Broyden, trials, 7);
    let ours = run(Method::BroydenSafe, trials, 7);
    let paper_failures: usize = paper.iter().map(|r| r.failures).sum();
    let rate = paper_failures as f64 / (4 * trials) as f64;
    println!("paper Broyden failure rate {rate:.3}");
    assert!(
        (0.05..=0.25).contains(&rate),
        "paper Broyden failure rate {rate}"
    );
    for (p, o) in paper.iter().zip(&ours) {
        println!(
            "{:?}: broyden-safe failures {} / {}; MAE {} vs {}",
            o.config, o.failures, o.trials, o.mae, p.mae
        );
        assert!(
            o.failures * 200 <= o.trials,
            "broyden-safe failures {} of {}",
            o.failures,
            o.trials
        );
        for i in 0..3 {
            assert!(
                o.mae.get(i) <= p.mae.get(i),
                "broyden-safe MAE worse than broyden on joint {i}"
            );
        }
    }
}

/// A few designed calibrations on the paper's head and noise, natively and in wasm: none
/// fails, and each start configuration's RMSE over its 3 trials is within 3 of its bound (the
/// full statistics below need 160 trials per configuration).
#[test]
fn a_few_noisy_designed_calibrations_land_within_3_sigma() {
    for r in run(Method::Designed, 3, 11) {
        assert_eq!(r.failures, 0, "{:?}", r.config);
        for i in 0..3 {
            let ratio = r.rmse.get(i) / r.crb.get(i);
            assert!(ratio < 3.0, "{:?} joint {i}: RMSE/CRB {ratio}", r.config);
        }
    }
}

#[cfg(not(target_arch = "wasm32"))]
#[test]
fn designed_method_reaches_the_bound_with_no_failure() {
    for r in run(Method::Designed, 160, 11) {
        assert_eq!(r.failures, 0);
        for i in 0..3 {
            let ratio = r.rmse.get(i) / r.crb.get(i);
            assert!(
                (0.8..=1.2).contains(&ratio),
                "{:?} joint {i}: RMSE/CRB {ratio}",
                r.config
            );
        }
    }
}

#[cfg(not(target_arch = "wasm32"))]
#[test]
fn weighted_least_squares_pan_beats_equations_29_to_31() {
    let trials = 400;
    let mut sq = [0.0; 2];
    let mut rng = Rng::new(99);
    for _ in 0..trials {
        let sim_config = SimConfig::paper_trial(PI12, PI12, &mut rng);
        let truth = sim_config.offsets.pan;
        for (k, all) in [false, true].into_iter().enumerate() {
            let config = headcal_core::MethodConfig {
                pan_over_all_poses: all,
                ..Default::default()
            };
            let mut head = SimulatedHead::new(sim_config.clone());
            let mut cal = headcal_core::Calibration::new(Method::Systematic, config);
            let report = headcal_core::sim::run(&mut cal, &mut head);
            let err = experiment::wrap_angle(report.offsets.expect("estimate").pan - truth);
            sq[k] += err.min(0.5).powi(2);
        }
    }
    let (paper, wls) = (
        (sq[0] / trials as f64).sqrt(),
        (sq[1] / trials as f64).sqrt(),
    );
    println!("pan RMSE: eqs 29-31 {paper:.4}, weighted least squares {wls:.4}");
    assert!(wls < 0.8 * paper, "WLS pan {wls} vs eqs 29-31 {paper}");
}

#[cfg(not(target_arch = "wasm32"))]
const PI12: f64 = std::f64::consts::PI / 12.0;
