//! The chain check on virtual time: a correct chain passes under the paper's noise and a
//! realistic accelerometer's; each of the 8 sign combinations of the joints, and a wrong
//! mount, is caught and named, before any large move; every check move stays inside the
//! limits and is a few degrees (the pan stage's tilt excepted, after tilt and swing agreed).

use headcal_core::kinematics::{JointAxis, rot};
use headcal_core::procedure::Finding;
use headcal_core::rng::Rng;
use headcal_core::sim::{self, SimConfig, SimulatedHead};
use headcal_core::{
    Axis, Calibration, CalibrationReport, ChainCheckConfig, Event, HeadModel, ImuKind, JointLimits,
    Joints, Method, MethodConfig, NoiseModel, Verdict,
};
use nalgebra::Matrix3;

#[cfg(target_arch = "wasm32")]
use wasm_bindgen_test::wasm_bindgen_test as test;

const NAMES: [&str; 3] = ["neck_pitch", "neck_roll", "neck_yaw"];

/// A realistic MEMS accelerometer: 0.015 m/s² per sample and component.
fn accelerometer() -> NoiseModel {
    NoiseModel {
        orientation_variance: 0.0034,
        accel_std: 0.015,
        gravity: 9.81,
    }
}

/// The iCub's limits (its neck range shrunk by 7 degrees) and 5 degrees of offsets.
fn icub_limits() -> JointLimits {
    JointLimits {
        min: Joints::new(-33.0, -13.0, -43.0).to_radians(),
        max: Joints::new(15.0, 13.0, 43.0).to_radians(),
    }
}

/// The designed method on the iCub's chain with its 5 degrees of offsets, the chain check
/// on, a realistic accelerometer, 10 samples a pose.
fn icub_checked(limits: JointLimits) -> MethodConfig {
    MethodConfig {
        head: HeadModel::icub(),
        limits,
        imu: ImuKind::Accelerometer,
        noise: accelerometer(),
        samples_per_pose: 10,
        chain_check: ChainCheckConfig {
            enabled: true,
            names: NAMES.map(String::from),
            max_offset: 5f64.to_radians(),
            ..ChainCheckConfig::default()
        },
        ..MethodConfig::default()
    }
}

/// The iCub's chain simulated with a realistic accelerometer.
fn icub_sim(limits: JointLimits, offsets: Joints, seed: u64) -> SimConfig {
    SimConfig {
        head: HeadModel::icub(),
        offsets,
        imu: ImuKind::Accelerometer,
        noise: accelerometer(),
        limits,
        seed,
        ..SimConfig::default()
    }
}

/// The chain with the joints in `mask` reversed.
fn reversed(model: HeadModel, mask: usize) -> HeadModel {
    let mut m = model;
    for j in 0..3 {
        if mask & (1 << j) != 0 {
            m.axes[j] = m.axes[j].reversed();
        }
    }
    m
}

struct Run {
    report: CalibrationReport,
}

fn run(
    truth: HeadModel,
    model: HeadModel,
    (imu, noise): (ImuKind, NoiseModel),
    limits: JointLimits,
    max_offset: f64,
    seed: u64,
    method: Method,
) -> Run {
    let mut rng = Rng::new(seed);
    let offsets = Joints::new(
        rng.uniform(-max_offset, max_offset),
        rng.uniform(-max_offset, max_offset),
        rng.uniform(-max_offset, max_offset),
    );
    let sim_config = SimConfig {
        head: truth,
        offsets,
        psi: rng.uniform(-3.0, 3.0),
        imu,
        noise,
        limits,
        seed: rng.next_u64(),
        ..SimConfig::default()
    };
    let config = MethodConfig {
        head: model,
        limits,
        imu,
        noise,
        samples_per_pose: 10,
        chain_check: ChainCheckConfig {
            enabled: true,
            names: NAMES.map(String::from),
            max_offset,
            ..ChainCheckConfig::default()
        },
        ..MethodConfig::default()
    };
    let mut head = SimulatedHead::new(sim_config);
    let mut cal = Calibration::new(method, config);
    // No method pose before the check's verdict.
    let mut checking = true;
    let report = sim::run_with(&mut cal, &mut head, &Default::default(), |e| match e {
        Event::ChainCheck {
            passed: Some(_), ..
        } => checking = false,
        Event::Iteration(_) => assert!(!checking, "a method pose during the check"),
        _ => {}
    });
    Run { report }
}

/// The check's moves, read back from the report: all inside the limits, and tilt/swing
/// probes of at most 3 degrees.
fn assert_small_and_inside(r: &CalibrationReport, limits: &JointLimits) {
    let check = r.chain_check.as_ref().expect("the check ran");
    for f in &check.joints {
        if f.joint < 2 {
            assert!(f.step.abs() <= 3f64.to_radians() + 1e-12, "{f:?}");
        } else {
            assert!(f.step.abs() <= 10f64.to_radians() + 1e-12, "{f:?}");
        }
    }
    // (The mean of identical encoder readings may round one ulp past a limit.)
    let loose = JointLimits {
        min: limits.min - Joints::splat(1e-12),
        max: limits.max + Joints::splat(1e-12),
    };
    for p in &r.poses {
        assert!(loose.check(p.encoders).is_ok(), "{:?}", p.encoders);
    }
}

fn paper_limits() -> JointLimits {
    JointLimits::paper()
}

#[test]
fn a_correct_chain_passes_under_the_papers_noise_and_a_real_accelerometer() {
    let urdf_like = HeadModel::new(
        [
            JointAxis::principal(Axis::X, true),
            JointAxis::from(Axis::Z),
            JointAxis::from(Axis::Y),
        ],
        rot(Axis::Y, -std::f64::consts::FRAC_PI_2) * rot(Axis::X, -std::f64::consts::FRAC_PI_2),
    )
    .with_base(
        rot(Axis::Z, -std::f64::consts::FRAC_PI_2) * rot(Axis::X, std::f64::consts::FRAC_PI_2),
    );
    assert_eq!(urdf_like.paper_form(), Ok(()));
    let mut passed = 0;
    for seed in 0..12 {
        for (model, limits, max_offset) in [
            (HeadModel::icub(), paper_limits(), 30f64.to_radians()),
            (urdf_like, icub_limits(), 5f64.to_radians()),
        ] {
            for (imu, noise) in [
                (ImuKind::Orientation, NoiseModel::paper()),
                (ImuKind::Accelerometer, NoiseModel::paper()),
                (ImuKind::Accelerometer, accelerometer()),
            ] {
                let r = run(
                    model,
                    model,
                    (imu, noise),
                    limits,
                    max_offset,
                    seed,
                    Method::Designed,
                );
                let check = r
                    .report
                    .chain_check
                    .as_ref()
                    .unwrap_or_else(|| panic!("{:?}", r.report.verdict));
                assert!(check.passed, "seed {seed} {imu:?}: {}", check.verdict);
                assert!(check.joints.iter().all(|f| f.finding == Finding::Agrees));
                assert_eq!(check.joints.len(), 3, "{}", check.verdict);
                assert!(check.verdict.contains("not checked: the gyroscope"));
                assert_small_and_inside(&r.report, &limits);
                // The method ran after it, from the start pose.
                assert!(r.report.offsets.is_some(), "{:?}", r.report.verdict);
                assert_eq!(r.report.poses[0].encoders, Joints::ZERO);
                passed += 1;
            }
        }
    }
    eprintln!("{passed} runs of a correct chain passed the check");
}

#[test]
fn each_sign_combination_is_caught_and_named_before_any_large_move() {
    for (model, limits, max_offset) in [
        (HeadModel::icub(), paper_limits(), 30f64.to_radians()),
        (HeadModel::icub(), icub_limits(), 5f64.to_radians()),
    ] {
        for (imu, noise) in [
            (ImuKind::Orientation, NoiseModel::paper()),
            (ImuKind::Accelerometer, accelerometer()),
        ] {
            for mask in 0..8usize {
                for seed in 0..4 {
                    let truth = reversed(model, mask);
                    let r = run(
                        truth,
                        model,
                        (imu, noise),
                        limits,
                        max_offset,
                        100 + seed,
                        Method::Designed,
                    );
                    let check = r.report.chain_check.as_ref().unwrap();
                    if mask == 0 {
                        assert!(check.passed, "{}", check.verdict);
                        continue;
                    }
                    assert!(
                        !check.passed,
                        "mask {mask:03b} seed {seed}: {}",
                        check.verdict
                    );
                    assert!(matches!(r.report.verdict, Verdict::Failed { .. }));
                    assert!(r.report.poses.is_empty(), "the method never started");
                    // Tilt and swing are tried first; pan only once they agree.
                    let small = mask & 0b011;
                    let named: Vec<usize> = check
                        .joints
                        .iter()
                        .filter(|f| f.finding != Finding::Agrees)
                        .map(|f| f.joint)
                        .collect();
                    let want: Vec<usize> = (0..3)
                        .filter(|j| {
                            if small != 0 {
                                small & (1 << j) != 0
                            } else {
                                *j == 2
                            }
                        })
                        .collect();
                    assert_eq!(
                        named, want,
                        "mask {mask:03b} seed {seed}: {}",
                        check.verdict
                    );
                    for &j in &want {
                        assert!(check.verdict.contains(NAMES[j]), "{}", check.verdict);
                        assert!(
                            check
                                .joints
                                .iter()
                                .any(|f| f.joint == j && f.finding == Finding::Reversed)
                        );
                    }
                    if small == 0b011 {
                        assert!(check.verdict.contains("mount"), "{}", check.verdict);
                    } else {
                        assert!(
                            check.verdict.contains("its sign is reversed"),
                            "{}",
                            check.verdict
                        );
                    }
                    if small != 0 {
                        assert!(
                            check.verdict.contains("neck_yaw (not tried"),
                            "{}",
                            check.verdict
                        );
                        // Nothing but the small probes moved.
                        assert!(check.moves <= 2, "{check:?}");
                    }
                    assert_small_and_inside(&r.report, &limits);
                }
            }
        }
    }
}

#[test]
fn a_wrong_mount_is_caught_and_named() {
    let model = HeadModel::icub();
    for (imu, noise) in [
        (ImuKind::Orientation, NoiseModel::paper()),
        (ImuKind::Accelerometer, accelerometer()),
    ] {
        for seed in 0..4 {
            // Tipped by 90 degrees: the IMU sees up where the model never puts it.
            let tipped = HeadModel::new(
                [Axis::Y, Axis::X, Axis::Z],
                model.mount_matrix() * rot(Axis::X, std::f64::consts::FRAC_PI_2),
            );
            let r = run(
                tipped,
                model,
                (imu, noise),
                paper_limits(),
                30f64.to_radians(),
                seed,
                Method::Systematic,
            );
            let check = r.report.chain_check.as_ref().unwrap();
            assert!(!check.passed && check.moves == 0, "{}", check.verdict);
            assert!(
                check.verdict.contains("mount") && check.verdict.contains("nothing moved"),
                "{}",
                check.verdict
            );
            // Turned 180 degrees about the vertical: up looks right, tilt and swing do not.
            let turned = HeadModel::new([Axis::Y, Axis::X, Axis::Z], Matrix3::identity());
            let r = run(
                turned,
                model,
                (imu, noise),
                icub_limits(),
                5f64.to_radians(),
                seed,
                Method::Systematic,
            );
            let check = r.report.chain_check.as_ref().unwrap();
            assert!(!check.passed, "{}", check.verdict);
            assert!(
                check.verdict.contains("mount is likely turned 180°"),
                "{}",
                check.verdict
            );
        }
    }
}

/// Rates over 300 seeds per case (the paper's head with 30 degrees of offsets and the
/// iCub's limits with 5; three IMUs; the 8 sign combinations): every run right, and the
/// samples a check takes. Slow in CI's debug build: `cargo test -p headcal-core --test
/// chain_check -- --ignored --nocapture`.
#[test]
#[ignore]
fn sweep_rates() {
    for (model, limits, max_offset, label) in [
        (
            HeadModel::icub(),
            paper_limits(),
            30f64.to_radians(),
            "paper",
        ),
        (HeadModel::icub(), icub_limits(), 5f64.to_radians(), "icub"),
    ] {
        for (imu, noise, nl) in [
            (ImuKind::Orientation, NoiseModel::paper(), "orient-paper"),
            (ImuKind::Accelerometer, NoiseModel::paper(), "accel-paper"),
            (ImuKind::Accelerometer, accelerometer(), "accel-0.015"),
        ] {
            for mask in 0..8usize {
                let mut ok = 0;
                let mut samples = 0;
                let n = 300;
                for seed in 0..n {
                    let truth = reversed(model, mask);
                    let r = run(
                        truth,
                        model,
                        (imu, noise),
                        limits,
                        max_offset,
                        1000 + seed,
                        Method::Designed,
                    );
                    let c = r.report.chain_check.unwrap();
                    samples += c.samples;
                    let right = if mask == 0 {
                        c.passed
                    } else {
                        !c.passed
                            && c.joints
                                .iter()
                                .filter(|f| f.finding != Finding::Agrees)
                                .all(|f| mask & (1 << f.joint) != 0)
                    };
                    if right {
                        ok += 1;
                    } else {
                        eprintln!("  wrong: {}", c.verdict);
                    }
                }
                eprintln!(
                    "{label} {nl} mask {mask:03b}: {ok}/{n} right, {} samples per check",
                    samples / n as usize
                );
                assert_eq!(ok, n, "{label} {nl} mask {mask:03b}");
            }
        }
    }
}

/// Driven by hand on virtual time: under the paper's noise a check pose wants more samples
/// than one request may carry (the protocol's 100), and gets them in several commands.
#[test]
fn sample_commands_stay_within_one_requests_samples() {
    use headcal_core::Command;
    use headcal_core::procedure::MAX_SAMPLES_PER_COMMAND;
    let mut head = SimulatedHead::new(SimConfig::default());
    let config = MethodConfig {
        chain_check: ChainCheckConfig {
            enabled: true,
            ..ChainCheckConfig::default()
        },
        ..MethodConfig::default()
    };
    let mut cal = Calibration::new(Method::Designed, config);
    let (mut now, mut largest, mut commands) = (0.0, 0, 0);
    while !cal.is_finished() {
        match cal.poll_command() {
            Some(Command::MoveTo { target }) => {
                now += 1.0;
                let reached = head.move_to(target).unwrap();
                cal.handle_motion_done(now, reached).unwrap();
            }
            Some(Command::Sample { count }) => {
                largest = largest.max(count);
                commands += 1;
                for _ in 0..count {
                    now += 0.01;
                    cal.handle_observation(now, head.sample()).unwrap();
                }
            }
            Some(Command::Stop) => {}
            None => panic!("nothing to do before the end"),
        }
    }
    let report = cal.report().unwrap();
    let check = report.chain_check.as_ref().unwrap();
    assert!(check.passed, "{}", check.verdict);
    assert!(
        check.samples > 3 * MAX_SAMPLES_PER_COMMAND,
        "{}",
        check.samples
    );
    assert_eq!(largest, MAX_SAMPLES_PER_COMMAND);
    assert!(commands > report.iterations + check.moves + 1);
}

#[test]
fn each_check_move_is_said_with_the_joint_it_probes() {
    // Issue 18: the roll probe (from the pitch probe's pose back to the start, then roll)
    // was said as "moving neck_pitch by -3.0°": the joint that changed most, not the one
    // probed. Each move names the joint it probes and its step from where it is measured.
    let limits = icub_limits();
    let config = icub_checked(limits);
    let sim_config = icub_sim(limits, Joints::new(0.03, -0.02, 0.04), 5);
    let mut head = SimulatedHead::new(sim_config);
    let mut cal = Calibration::new(Method::Designed, config);
    let mut said = Vec::new();
    let report = sim::run_with(&mut cal, &mut head, &Default::default(), |e| {
        if let Event::ChainCheck {
            message,
            passed: None,
        } = e
        {
            said.push(message.clone());
        }
    });
    let check = report.chain_check.as_ref().expect("the check ran");
    assert!(check.passed, "{}", check.verdict);
    // The probes, in order: tilt and swing by their small steps, then the tilt before pan,
    // then pan; each said with its own joint.
    let joints: Vec<&str> = said
        .iter()
        .map(|m| {
            NAMES
                .into_iter()
                .find(|n| m.starts_with(&format!("chain check: moving {n} by ")))
                .unwrap_or_else(|| panic!("{m}"))
        })
        .collect();
    assert_eq!(
        joints,
        ["neck_pitch", "neck_roll", "neck_pitch", "neck_yaw"],
        "{said:#?}"
    );
    for (m, f) in [&said[0], &said[1], &said[3]]
        .into_iter()
        .zip(&check.joints)
    {
        let step = format!("by {:+.1}°", f.step.to_degrees());
        assert!(m.contains(&step), "{m} vs {f:?}");
    }
}

/// Issue 20, point 5: a head that settled 0.04° past a joint limit (a run that ended at a
/// corner pose) is calibrated from there: the chain check plans from the start clamped into
/// the limits, comes back to it, and every target is inside the limits. Before, the check's
/// return to the measured start was refused and each retry began 15° further off.
#[test]
fn a_head_resting_just_past_a_limit_is_checked_and_calibrated_from_there() {
    let limits = icub_limits();
    let past = 0.04f64.to_radians();
    for (i, start) in [
        Joints::new(limits.max.tilt, limits.min.swing - past, limits.max.pan),
        Joints::new(limits.min.tilt - past, limits.max.swing + past, 0.0),
    ]
    .into_iter()
    .enumerate()
    {
        let config = icub_checked(limits);
        let mut head = SimulatedHead::new(icub_sim(
            limits,
            Joints::new(0.03, -0.02, 0.04),
            7 + i as u64,
        ));
        head.set_encoders(start);
        let mut cal = Calibration::new(Method::Designed, config);
        let mut checking = true;
        let mut first_method_pose = None;
        let report = sim::run_with(&mut cal, &mut head, &Default::default(), |e| match e {
            Event::ChainCheck {
                passed: Some(_), ..
            } => checking = false,
            Event::Iteration(it) if !checking && first_method_pose.is_none() => {
                first_method_pose = Some(it.encoders)
            }
            _ => {}
        });
        let check = report.chain_check.as_ref().expect("the check ran");
        assert!(check.passed, "start {i}: {}", check.verdict);
        assert!(
            report.verdict.is_success(),
            "start {i}: {:?}",
            report.verdict
        );
        // The check came back to where the head was, clamped into the limits.
        let back = first_method_pose.expect("a method pose");
        let expected = limits.clamp(start);
        assert!(
            (back - expected).max_abs() < 1e-9,
            "start {i}: the method began at {back:?}, not at the start {expected:?}"
        );
        let truth = head.true_offsets();
        let (est, sigma) = (report.offsets.unwrap(), report.sigma.unwrap());
        for k in 0..3 {
            assert!(
                (est.get(k) - truth.get(k)).abs() < 4.0 * sigma.get(k) + 2e-3,
                "start {i}, joint {k}: {est:?} vs {truth:?}"
            );
        }
    }
}

/// A head resting further past a limit than settling explains is not moved: the run says
/// where it is, before any move.
#[test]
fn a_head_resting_far_past_a_limit_is_refused_before_anything_moves() {
    let limits = icub_limits();
    let config = icub_checked(limits);
    let mut head = SimulatedHead::new(icub_sim(limits, SimConfig::default().offsets, 9));
    let start = Joints::new(0.0, limits.min.swing - 2f64.to_radians(), 0.0);
    head.set_encoders(start);
    let mut cal = Calibration::new(Method::Designed, config);
    let report = sim::run(&mut cal, &mut head);
    assert!(
        matches!(&report.verdict, Verdict::Failed { reason } if reason.contains("outside")),
        "{:?}",
        report.verdict
    );
    assert_eq!(report.moves, 0, "nothing moved");
    assert!((head.encoders() - start).max_abs() < 1e-12);
}
