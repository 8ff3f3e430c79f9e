//! What the data cannot say: a pan the poses do not determine is marked so and left out of
//! what may be applied (issue 20, point 1); a sigma is shown only once the poses can give a
//! meaningful one, and an aborted run's result is marked partial (point 6).

use headcal_core::experiment::realistic::{RealisticConfig, RealisticMethod};
use headcal_core::presets::ImuPreset;
use headcal_core::procedure::Joint;
use headcal_core::sim::{self, SimConfig, SimTiming, SimulatedHead};
use headcal_core::{Calibration, Event, Joints, Method, MethodConfig, NoiseModel};

#[cfg(target_arch = "wasm32")]
use wasm_bindgen_test::wasm_bindgen_test as test;

/// `headcal calibrate --method M --offsets 0.2,-0.2,-0.3 --seed S`: the paper's simulated
/// head that starts nearly upright.
fn near_upright(method: Method, seed: u64) -> headcal_core::CalibrationReport {
    let mut head = SimConfig::random(seed, 30f64.to_radians());
    head.offsets = Joints::new(0.2, -0.2, -0.3).to_radians();
    let config = MethodConfig {
        imu: head.imu,
        noise: NoiseModel::paper(),
        ..MethodConfig::default()
    };
    head.limits = config.limits;
    let mut cal = Calibration::new(method, config);
    sim::run(&mut cal, &mut SimulatedHead::new(head))
}

#[test]
fn a_pan_the_start_pose_cannot_see_is_never_offered_for_application() {
    let mut wrong = 0;
    for seed in 1..=6 {
        let r = near_upright(Method::Systematic, seed);
        let truth = Joints::new(0.2, -0.2, -0.3).to_radians();
        let pan_error = (r.offsets.expect("an estimate").pan - truth.pan).to_degrees();
        if pan_error.abs() > 5.0 {
            wrong += 1;
        }
        // Whatever the pan came out as, it is not offered: the head is upright at the start
        // pose, the only one eqs 29-31 read pan from.
        assert!(!r.is_determined(Joint::Pan), "seed {seed}: {r:?}");
        let words = r.undetermined_words().expect("pan named");
        assert!(words.contains("pan cannot be determined"), "{words}");
        let applicable = r.applicable_offsets().expect("tilt and swing");
        assert_eq!(applicable.pan, 0.0, "seed {seed}");
        assert_eq!(applicable.tilt, r.offsets.unwrap().tilt);
        let json = serde_json::to_string(&r).unwrap();
        assert!(json.contains("\"undetermined\""), "{json}");
    }
    // The danger is real: the pans handed over are far off (the issue saw -117..+101 deg).
    assert!(
        wrong >= 3,
        "only {wrong} of 6 pans were off by more than 5 deg"
    );
}

#[test]
fn a_pan_seen_from_a_tilted_start_and_the_designed_method_stay_applicable() {
    // The designed method moves the head where pan shows: every joint is determined.
    let r = near_upright(Method::Designed, 3);
    assert!(r.undetermined.is_empty(), "{:?}", r.undetermined);
    assert_eq!(r.applicable_offsets(), r.offsets);
    // The paper's setting, started well tilted with many samples: pan is seen.
    let mut head = SimConfig::random(2, 30f64.to_radians());
    head.offsets = Joints::new(30.0, 30.0, 10.0).to_radians();
    let config = MethodConfig {
        imu: head.imu,
        noise: NoiseModel::paper(),
        samples_per_pose: 100,
        ..MethodConfig::default()
    };
    head.limits = config.limits;
    let mut cal = Calibration::new(Method::Systematic, config);
    let r = sim::run(&mut cal, &mut SimulatedHead::new(head));
    assert!(r.is_determined(Joint::Pan), "{:?}", r.undetermined);
}

/// Every sigma an event or report shows, checked against the simulator's truth.
fn shown_sigmas_hold(seed: u64) -> (usize, usize, Vec<String>) {
    let realistic = RealisticConfig {
        seed,
        preset: ImuPreset::Bno055,
        samples_per_pose: 10,
        ..RealisticConfig::default()
    };
    let head = realistic.trial_head(0);
    let truth = head.offsets;
    let config = realistic.method_config(RealisticMethod::Extended);
    let timing = SimTiming::from_motion(&config.timing);
    let mut cal = Calibration::new(Method::Designed, config);
    let (mut shown, mut withheld, mut off) = (0, 0, Vec::new());
    sim::run_with(&mut cal, &mut SimulatedHead::new(head), &timing, |e| {
        if let Event::Iteration(it) = e {
            match (it.estimate, it.sigma) {
                (Some(est), Some(s)) => {
                    shown += 1;
                    for j in 0..3 {
                        let z = (est.get(j) - truth.get(j)).abs() / s.get(j);
                        if z > 5.0 {
                            off.push(format!("pose {}: joint {j} {z:.1} sigma off", it.iteration));
                        }
                    }
                }
                (Some(_), None) => {
                    assert!(it.uncertainty_withheld.is_some(), "{it:?}");
                    withheld += 1;
                }
                _ => {}
            }
        }
    });
    (shown, withheld, off)
}

#[test]
fn a_sigma_is_shown_only_once_the_poses_make_it_meaningful() {
    let mut off = Vec::new();
    let mut withheld = 0;
    let mut shown = 0;
    for seed in 1..=4 {
        let (s, w, o) = shown_sigmas_hold(seed);
        shown += s;
        withheld += w;
        off.extend(o.into_iter().map(|o| format!("seed {seed}: {o}")));
    }
    assert!(off.is_empty(), "{off:#?}");
    assert!(
        shown > 0 && withheld > 0,
        "shown {shown}, withheld {withheld}"
    );
}

#[test]
fn an_aborted_run_is_partial_and_a_finished_one_is_not() {
    let mut head = SimulatedHead::new(SimConfig::default());
    let mut cal = Calibration::new(Method::Designed, MethodConfig::default());
    let mut now = 0.0;
    // Three poses, then abort.
    let mut poses = 0;
    while poses < 3 {
        match cal.poll_command().expect("running") {
            headcal_core::Command::MoveTo { target } => {
                let reached = head.move_to(target).unwrap();
                now += 1.0;
                cal.handle_motion_done(now, reached).unwrap();
            }
            headcal_core::Command::Sample { count } => {
                for _ in 0..count {
                    now += 0.01;
                    cal.handle_observation(now, head.sample()).unwrap();
                }
                poses += 1;
            }
            headcal_core::Command::Stop => {}
        }
    }
    cal.abort();
    while cal.poll_command().is_some() {}
    let r = cal.report().expect("ended").clone();
    assert!(r.partial);
    let json = serde_json::to_value(&r).unwrap();
    assert_eq!(json["partial"], true);
    // A report written before the field existed reads as not partial.
    let mut old = json.clone();
    old.as_object_mut().unwrap().remove("partial");
    let back: headcal_core::CalibrationReport = serde_json::from_value(old).unwrap();
    assert!(!back.partial);
    let mut cal = Calibration::new(Method::Designed, MethodConfig::default());
    let done = sim::run(&mut cal, &mut SimulatedHead::new(SimConfig::default()));
    assert!(!done.partial, "{:?}", done.verdict);
}
