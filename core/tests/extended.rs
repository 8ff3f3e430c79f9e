//! The extended model against the simulator: with no noise every parameter of every
//! selectable set is recovered exactly, from a fixed design and through the designed method;
//! a design without pan motion is refused with the combinations it cannot separate; with
//! noise the estimate reaches the bound.

use headcal_core::extended::{ChestTilt, ErrorModel, ErrorSources, Parameter, ParameterSet};
use headcal_core::rng::Rng;
use headcal_core::sim::{self, SimConfig, SimulatedHead};
use headcal_core::{
    Calibration, ImuKind, JointLimits, Joints, Method, MethodConfig, NoiseModel, PoseMeasurement,
};

#[macro_use]
mod common;

fn noise() -> NoiseModel {
    NoiseModel {
        orientation_variance: 0.05f64.to_radians().powi(2),
        accel_std: 0.015,
        gravity: 9.81,
    }
}

/// Eleven poses inside an iCub's neck range (degrees: pitch -28..10, roll ±8, yaw ±38).
fn design() -> Vec<Joints> {
    let pts = [
        (0.0, 0.0, 0.0),
        (-28.0, 0.0, -38.0),
        (-28.0, 8.0, 38.0),
        (10.0, -8.0, 38.0),
        (10.0, 8.0, -38.0),
        (-28.0, -8.0, 0.0),
        (10.0, 0.0, 0.0),
        (-10.0, 8.0, -38.0),
        (-10.0, -8.0, 38.0),
        (-28.0, 0.0, 38.0),
        (10.0, 0.0, -38.0),
    ];
    pts.iter()
        .map(|&(t, s, p)| Joints::new(t, s, p).to_radians())
        .collect()
}

fn limits() -> JointLimits {
    JointLimits {
        min: Joints::new(-28.0, -8.0, -38.0).to_radians(),
        max: Joints::new(10.0, 8.0, 38.0).to_radians(),
    }
}

/// Random error sources within the spreads (1°, 0.05 m/s², 1%) for the parts `set` has.
fn sources(set: ParameterSet, kind: ImuKind, rng: &mut Rng) -> ErrorSources {
    let mut s = ErrorSources::NONE;
    let d = 1f64.to_radians();
    if set.mount {
        s.mount = [rng.uniform(-d, d), rng.uniform(-d, d), 0.0];
    }
    if kind == ImuKind::Accelerometer {
        if set.bias {
            s.bias = [0; 3].map(|_| rng.uniform(-0.05, 0.05));
        }
        if set.scale {
            s.scale = [0; 3].map(|_| rng.uniform(-0.01, 0.01));
        }
    }
    s
}

fn measure(head: &mut SimulatedHead, e: Joints, k: usize) -> PoseMeasurement {
    head.set_encoders(e);
    let mut acc = headcal_core::imu::PoseAccumulator::new(head.config().imu);
    for i in 0..k {
        let obs = head.sample();
        acc.push(obs.encoders, &obs.imu, i as f64);
    }
    acc.finish().expect("samples")
}

/// The design's poses with the pan held at zero, 100 samples each, on a head with offsets:
/// data that cannot tell the mount's pan-dependent parameters apart.
fn measured_without_pan(kind: ImuKind) -> Vec<PoseMeasurement> {
    let mut head = SimulatedHead::new(SimConfig {
        offsets: Joints::new(0.05, -0.03, 0.1),
        imu: kind,
        noise: noise(),
        limits: limits(),
        ..SimConfig::default()
    });
    design()
        .into_iter()
        .map(|e| measure(&mut head, Joints::new(e.tilt, e.swing, 0.0), 100))
        .collect()
}

fn every_set(kind: ImuKind) -> Vec<ParameterSet> {
    let mut v = Vec::new();
    for mount in [false, true] {
        for bias in [false, true] {
            for scale in [false, true] {
                let s = ParameterSet { mount, bias, scale };
                if s.check(kind).is_ok() {
                    v.push(s);
                }
            }
        }
    }
    v
}

yielding_test! {
    fn every_parameter_of_every_set_is_recovered_exactly_without_noise() {
        let mut rng = Rng::new(77);
        for kind in [ImuKind::Accelerometer, ImuKind::Orientation] {
            for set in every_set(kind) {
                for trial in 0..4 {
                    let truth = Joints::new(
                        rng.uniform(-0.17, 0.17),
                        rng.uniform(-0.17, 0.17),
                        rng.uniform(-0.17, 0.17),
                    );
                    let src = sources(set, kind, &mut rng);
                    let psi = rng.uniform(-3.0, 3.0);
                    let mut head = SimulatedHead::new(SimConfig {
                        offsets: truth,
                        psi,
                        imu: kind,
                        noise: NoiseModel::none(),
                        sources: src,
                        limits: limits(),
                        ..SimConfig::default()
                    });
                    let poses: Vec<PoseMeasurement> = design()
                        .into_iter()
                        .map(|e| measure(&mut head, e, 1))
                        .collect();
                    let config = MethodConfig {
                        imu: kind,
                        noise: noise(),
                        limits: limits(),
                        model: ErrorModel {
                            set,
                            ..ErrorModel::default()
                        },
                        ..MethodConfig::default()
                    };
                    let est = config
                        .extended_estimate(&poses, None)
                        .unwrap_or_else(|e| panic!("{kind:?} {set} trial {trial}: {e}"));
                    let want = headcal_core::extended::full_vector(truth, &src, ChestTilt::LEVEL, psi);
                    for p in &est.free {
                        let i = p.index();
                        let mut err = est.values[i] - want[i];
                        if *p == Parameter::Azimuth {
                            err = headcal_core::experiment::wrap_angle(err);
                        }
                        assert!(
                            err.abs() < 1e-9,
                            "{kind:?} {set} trial {trial}: {p} off by {err:e}"
                        );
                    }
                    assert_eq!(est.free.len(), set.parameters(kind).len());
                }
            }
        }
    }
}

fn realistic_config(kind: ImuKind) -> MethodConfig {
    MethodConfig {
        imu: kind,
        noise: noise(),
        limits: limits(),
        samples_per_pose: 10,
        max_moves: 14,
        model: ErrorModel::recommended(kind),
        ..MethodConfig::default()
    }
}

yielding_test! {
    fn the_designed_method_recovers_the_head_and_its_imu_exactly_without_noise_accelerometer() {
        designed_recovers_exactly(ImuKind::Accelerometer, false);
    }
}

yielding_test! {
    fn the_time_optimal_design_recovers_the_head_and_its_imu_exactly_without_noise_accelerometer() {
        designed_recovers_exactly(ImuKind::Accelerometer, true);
    }
}

yielding_test! {
    fn the_designed_method_recovers_the_head_and_its_imu_exactly_without_noise_orientation() {
        designed_recovers_exactly(ImuKind::Orientation, false);
    }
}

yielding_test! {
    fn the_time_optimal_design_recovers_the_head_and_its_imu_exactly_without_noise_orientation() {
        designed_recovers_exactly(ImuKind::Orientation, true);
    }
}

/// Designed calibrations of noise-free heads with drawn IMU error sources recover the
/// offsets and every estimated source to 1e-9. Each plans its poses (seconds of computation
/// in a browser on a loaded machine): one head per case in wasm, three natively.
fn designed_recovers_exactly(kind: ImuKind, time_optimal: bool) {
    let trials = if cfg!(target_arch = "wasm32") { 1 } else { 3 };
    let mut rng = Rng::new(78 + 2 * kind as u64 + time_optimal as u64);
    for trial in 0..trials {
        let set = ParameterSet::recommended(kind);
        let truth = Joints::new(
            rng.uniform(-0.17, 0.17),
            rng.uniform(-0.17, 0.17),
            rng.uniform(-0.17, 0.17),
        );
        let src = sources(set, kind, &mut rng);
        let mut head = SimulatedHead::new(SimConfig {
            offsets: truth,
            psi: rng.uniform(-3.0, 3.0),
            imu: kind,
            noise: NoiseModel::none(),
            sources: src,
            limits: limits(),
            ..SimConfig::default()
        });
        let config = MethodConfig {
            time_optimal,
            target_sigma: 0.01f64.to_radians(),
            ..realistic_config(kind)
        };
        let mut cal = Calibration::new(Method::Designed, config);
        let report = sim::run(&mut cal, &mut head);
        let what = format!("{kind:?} time-optimal {time_optimal} trial {trial}");
        let est = report
            .offsets
            .unwrap_or_else(|| panic!("{what}: {:?}", report.verdict));
        assert!((est - truth).max_abs() < 1e-9, "{what}: {est} vs {truth}");
        assert!(report.verdict.is_success(), "{what}: {:?}", report.verdict);
        let model = report.model.expect("an extended report");
        for v in &model.parameters {
            let want = match v.parameter.index() {
                i @ 3..=5 => src.mount[i - 3],
                i @ 6..=8 => src.bias[i - 6],
                i @ 9..=11 => src.scale[i - 9],
                _ => continue,
            };
            assert!((v.value - want).abs() < 1e-9, "{what}: {}", v.parameter);
        }
    }
}

yielding_test! {
    fn a_design_without_pan_motion_is_refused_with_what_it_cannot_separate() {
        let kind = ImuKind::Accelerometer;
        let poses = measured_without_pan(kind);
        let config = realistic_config(kind);
        let err = config.extended_estimate(&poses, None).unwrap_err();
        let text = err.to_string();
        println!("{text}");
        assert!(text.contains("cannot identify"), "{text}");
        assert!(text.contains("mount"), "{text}");
    }
}

// The statistics below run natively only: the full counts are what the claims need, and a
// browser test that computes for long blocks the test runner's WebDriver calls (they gave up
// after 15-20 s on a loaded machine). The wasm build is proven right by the exact-recovery
// tests above and by `a_few_noisy_extended_estimates_land_within_4_sigma`, which run in both.

#[cfg(not(target_arch = "wasm32"))]
#[test]
fn extended_rmse_is_the_bound_over_2000_trials_accelerometer() {
    rmse_is_the_bound(ImuKind::Accelerometer, 2000);
}

#[cfg(not(target_arch = "wasm32"))]
#[test]
fn extended_rmse_is_the_bound_over_2000_trials_orientation() {
    rmse_is_the_bound(ImuKind::Orientation, 2000);
}

/// Each joint's squared error and squared bound per trial, `trials` fixed-seed noisy
/// calibrations of the recommended extended model on a fixed design.
fn noisy_trials(kind: ImuKind, trials: usize) -> Vec<([f64; 3], [f64; 3])> {
    let set = ParameterSet::recommended(kind);
    let config = realistic_config(kind);
    let mut rng = Rng::new(2025);
    (0..trials)
        .map(|_| {
            let truth = Joints::new(
                rng.uniform(-0.17, 0.17),
                rng.uniform(-0.17, 0.17),
                rng.uniform(-0.17, 0.17),
            );
            let src = sources(set, kind, &mut rng);
            let psi = rng.uniform(-3.0, 3.0);
            let mut head = SimulatedHead::new(SimConfig {
                offsets: truth,
                psi,
                imu: kind,
                noise: noise(),
                sources: src,
                limits: limits(),
                seed: rng.next_u64(),
                ..SimConfig::default()
            });
            let poses: Vec<PoseMeasurement> = design()
                .into_iter()
                .map(|e| measure(&mut head, e, 100))
                .collect();
            let est = config
                .extended_estimate(&poses, None)
                .expect("identifiable");
            let x = headcal_core::extended::full_vector(truth, &src, ChestTilt::LEVEL, psi);
            let bound = config.extended_bound(&x, &poses).expect("a bound");
            let err = est.offsets - truth;
            let mut sq = [0.0; 3];
            let mut bound_sq = [0.0; 3];
            for i in 0..3 {
                sq[i] = headcal_core::experiment::wrap_angle(err.get(i)).powi(2);
                bound_sq[i] = bound.get(i).powi(2);
            }
            (sq, bound_sq)
        })
        .collect()
}

#[cfg(not(target_arch = "wasm32"))]
fn rmse_is_the_bound(kind: ImuKind, trials: usize) {
    let runs = noisy_trials(kind, trials);
    for (i, name) in Joints::NAMES.iter().enumerate() {
        let sq: f64 = runs.iter().map(|r| r.0[i]).sum();
        let bound_sq: f64 = runs.iter().map(|r| r.1[i]).sum();
        let ratio = (sq / bound_sq).sqrt();
        println!(
            "{kind:?} {name}: RMSE {:.5} deg, bound {:.5} deg, ratio {ratio:.3}",
            (sq / trials as f64).sqrt().to_degrees(),
            (bound_sq / trials as f64).sqrt().to_degrees()
        );
        assert!(
            (0.85..=1.15).contains(&ratio),
            "{kind:?} {name}: RMSE/bound {ratio}"
        );
    }
}

// The same noisy fits as the 2000-trial statistics, a few of them, natively and in wasm:
// each joint's error within 4 of its own bound (a Gaussian error beyond 4 sigma is a
// 6e-5 event; 60 of them pass with probability 0.996, and the seed is fixed).
yielding_test! {
    fn a_few_noisy_extended_estimates_land_within_4_sigma() {
        for kind in [ImuKind::Accelerometer, ImuKind::Orientation] {
            for (t, (sq, bound_sq)) in noisy_trials(kind, 10).into_iter().enumerate() {
                for i in 0..3 {
                    let z = (sq[i] / bound_sq[i]).sqrt();
                    assert!(z < 4.0, "{kind:?} trial {t} joint {i}: {z:.2} sigma off");
                }
            }
        }
    }
}

#[cfg(not(target_arch = "wasm32"))]
#[test]
fn time_optimal_never_spends_more_robot_seconds_than_the_fixed_design_k25() {
    time_optimal_is_never_slower(25);
}

#[cfg(not(target_arch = "wasm32"))]
#[test]
fn time_optimal_never_spends_more_robot_seconds_than_the_fixed_design_k100() {
    time_optimal_is_never_slower(100);
}

#[cfg(not(target_arch = "wasm32"))]
fn time_optimal_is_never_slower(k: usize) {
    use headcal_core::experiment::realistic::{RealisticConfig, RealisticMethod};
    let trials = 16;
    {
        let cfg = RealisticConfig {
            samples_per_pose: k,
            ..RealisticConfig::default()
        };
        let (mut fixed_total, mut fast_total) = (0.0, 0.0);
        for i in 0..trials {
            let mut secs = [0.0; 2];
            for (j, m) in [RealisticMethod::Extended, RealisticMethod::TimeOptimal]
                .into_iter()
                .enumerate()
            {
                let mc = cfg.method_config(m);
                let mut head = SimulatedHead::new(cfg.trial_head(i));
                let mut cal = Calibration::new(Method::Designed, mc.clone());
                let timing = sim::SimTiming::from_motion(&mc.timing);
                let r = sim::run_with(&mut cal, &mut head, &timing, |_| {});
                assert!(
                    r.verdict.is_success(),
                    "K {k} trial {i} {m:?}: {:?}",
                    r.verdict
                );
                if m == RealisticMethod::TimeOptimal {
                    let sigma = r.sigma.expect("a sigma").max_abs();
                    assert!(sigma <= 1.05 * cfg.target_sigma, "K {k} trial {i}: {sigma}");
                }
                secs[j] = r.robot_seconds;
            }
            println!(
                "K {k} trial {i}: fixed {:.2} s, time-optimal {:.2} s",
                secs[0], secs[1]
            );
            assert!(
                secs[1] <= secs[0],
                "K {k} trial {i}: time-optimal {:.2} s > fixed {:.2} s",
                secs[1],
                secs[0]
            );
            fixed_total += secs[0];
            fast_total += secs[1];
        }
        println!(
            "K {k}: mean fixed {:.2} s, time-optimal {:.2} s",
            fixed_total / trials as f64,
            fast_total / trials as f64
        );
    }
}

yielding_test! {
    fn a_given_chest_tilt_is_taken_out_and_an_assumed_level_one_moves_the_zeros_as_reported() {
        let kind = ImuKind::Accelerometer;
        let chest = ChestTilt {
            pitch: 2f64.to_radians(),
            roll: -1.5f64.to_radians(),
        };
        let truth = Joints::new(0.1, -0.05, 0.08);
        let make = || {
            SimulatedHead::new(SimConfig {
                offsets: truth,
                imu: kind,
                noise: NoiseModel::none(),
                chest,
                limits: limits(),
                ..SimConfig::default()
            })
        };
        let mut head = make();
        let poses: Vec<PoseMeasurement> = design()
            .into_iter()
            .map(|e| measure(&mut head, e, 1))
            .collect();
        let given = MethodConfig {
            model: ErrorModel {
                chest: headcal_core::extended::Chest::Given {
                    pitch: chest.pitch,
                    roll: chest.roll,
                },
                ..ErrorModel::recommended(kind)
            },
            ..realistic_config(kind)
        };
        let est = given.extended_estimate(&poses, None).unwrap();
        assert!(
            (est.offsets - truth).max_abs() < 1e-9,
            "{}",
            est.offsets - truth
        );
        // Assumed level: the tilt zero absorbs the chest's pitch exactly (only their sum is
        // seen), the swing zero about its roll; the report's effect predicts the shift.
        let level = realistic_config(kind);
        let est = level.extended_estimate(&poses, None).unwrap();
        let shift = est.offsets - truth;
        let visited = MethodConfig::visited(&poses);
        let effect = headcal_core::extended::chest_effect(
            &level.extended_model(),
            &level.free_slots(),
            &est.vector(),
            &visited,
        )
        .unwrap();
        assert!((effect[0][0] - 1.0).abs() < 1e-9, "{effect:?}");
        for (j, name) in Joints::NAMES.iter().enumerate() {
            let predicted = effect[j][0] * chest.pitch + effect[j][1] * chest.roll;
            assert!(
                (shift.get(j) - predicted).abs() < 0.03 * chest.roll.abs(),
                "{name} shift {} vs predicted {predicted}",
                shift.get(j)
            );
        }
        assert!(
            (shift.tilt - chest.pitch).abs() < 0.01 * chest.pitch,
            "{shift}"
        );
    }
}

yielding_test! {
    fn priors_make_a_design_without_pan_estimable_and_the_report_says_what_is_assumed() {
        let kind = ImuKind::Accelerometer;
        let poses = measured_without_pan(kind);
        let prior = |parameter, sigma| headcal_core::extended::Prior {
            parameter,
            mean: 0.0,
            sigma,
        };
        let mut config = realistic_config(kind);
        config.model.priors = vec![
            prior(Parameter::MountX, 1f64.to_radians()),
            prior(Parameter::MountY, 1f64.to_radians()),
        ];
        let est = config
            .extended_estimate(&poses, None)
            .expect("the priors resolve what the poses cannot");
        // Swing and mount x are seen only through their difference: the swing zero is as
        // uncertain as the prior on the mount.
        assert!(est.sigma[1] > 0.5f64.to_radians(), "{}", est.sigma[1]);
        let report = headcal_core::extended::ModelReport::build(
            &config.extended_model(),
            config.model.set,
            &config.model.chest,
            &est,
            &MethodConfig::visited(&poses),
        );
        let texts: Vec<&str> = report
            .not_estimated
            .iter()
            .map(|f| f.text.as_str())
            .collect();
        assert!(
            texts
                .iter()
                .any(|t| t.contains("mount z") && t.contains("pan offset")),
            "{texts:?}"
        );
        assert!(
            texts
                .iter()
                .any(|t| t.contains("chest pitch") && t.contains("tilt offset")),
            "{texts:?}"
        );
        assert!(
            report.chest.text.starts_with("chest assumed level"),
            "{}",
            report.chest.text
        );
    }
}

yielding_test! {
    fn the_time_budget_stops_the_design_and_the_verdict_says_how_far_it_got() {
        use headcal_core::experiment::realistic::{RealisticConfig, RealisticMethod};
        let cfg = RealisticConfig {
            target_sigma: 0.005f64.to_radians(),
            time_budget_s: Some(12.0),
            ..RealisticConfig::default()
        };
        let mc = cfg.method_config(RealisticMethod::TimeOptimal);
        let mut head = SimulatedHead::new(cfg.trial_head(0));
        let mut cal = Calibration::new(Method::Designed, mc.clone());
        let timing = sim::SimTiming::from_motion(&mc.timing);
        let r = sim::run_with(&mut cal, &mut head, &timing, |_| {});
        let reason = r.verdict.reason();
        println!("{:.2} s: {reason}", r.robot_seconds);
        assert!(reason.contains("time budget of 12.0 s"), "{reason}");
        assert!(reason.contains("the bound reached"), "{reason}");
        assert!(r.robot_seconds <= 12.0 + 0.5, "{} s", r.robot_seconds);
        assert!(r.offsets.is_some());
    }
}
