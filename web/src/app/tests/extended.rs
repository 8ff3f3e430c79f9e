//! The designed method's model and target chosen on the page, the extended result in the
//! results panel's words, the progress per pose, and the export that carries them.

use super::*;
use crate::app::model::{Concern, ModelView, pose_progress};
use crate::export::{ExportContext, report_json};
use headcal_core::presets::ImuPreset;

/// The offline demo on a realistic head with `preset`, ready to move, with the page's
/// fields `fields` typed first.
pub(super) fn ready_with(preset: &str, fields: &[(&str, &str)]) -> (App, OfflineRobot, f64) {
    let mut app = App::new(Mode::Offline);
    assert!(app.set_field("sim-preset", preset));
    assert!(app.set_field("seed", "3"));
    for (k, v) in fields {
        assert!(app.set_field(k, v), "{k}");
    }
    let sim = app.form.sim_config().unwrap();
    let mut robot = OfflineRobot::new(sim.clone());
    app.connect_offline_preset(0.0, &sim, app.form.preset());
    let mut t = 0.0;
    drive(&mut app, &mut robot, &mut t, |a, t| {
        a.imu.len() >= 20 && a.imu_status(t).still
    });
    app.workspace_clear = true;
    app.limits_confirmed = true;
    (app, robot, t)
}

fn run(app: &mut App, robot: &mut OfflineRobot, t: &mut f64) {
    app.run_all(*t).unwrap();
    drive(app, robot, t, |a, _| a.run == RunState::Finished);
}

#[test]
fn a_preset_head_gets_the_extended_model_and_the_panel_shows_it() {
    let (mut app, mut robot, mut t) = ready_with("bno055", &[("samples", "50")]);
    assert_eq!(app.preset, Some(ImuPreset::Bno055));
    assert_eq!(
        app.run_config().unwrap().model.set.to_string(),
        "offsets+mount+bias+scale",
        "auto on a preset is what its IMU needs"
    );
    run(&mut app, &mut robot, &mut t);
    let report = app.report.clone().unwrap();
    assert!(report.verdict.is_success(), "{:?}", report.verdict);
    let model = report.model.as_ref().expect("the extended model's report");
    let view = ModelView::of(model);
    let names: Vec<&str> = view.parameters.iter().map(|p| p.name).collect();
    assert_eq!(
        names,
        [
            "mount x", "mount y", "bias x", "bias y", "bias z", "scale x", "scale y", "scale z"
        ]
    );
    for p in &view.parameters {
        assert!(!p.value.is_empty() && !p.sigma.is_empty(), "{p:?}");
    }
    assert!(
        view.parameters[0].value.ends_with('°'),
        "{:?}",
        view.parameters[0]
    );
    assert!(view.parameters[2].sigma.ends_with("m/s²"));
    assert!(view.parameters[5].sigma.ends_with('%'));
    assert!(view.detail.starts_with("rank 11 of 11"), "{}", view.detail);
    // Issue 20, point 7: led by what was not estimated, and what it does to the offsets.
    assert!(
        view.not_estimated.iter().any(|l| l.text.starts_with(
            "mount z is not estimated (taken as 0.0000°): only its sum with pan offset is seen; an error in it goes into the pan offset"
        ) && l.concern == Concern::Offsets),
        "{:?}",
        view.not_estimated
    );
    let chest_roll = view
        .not_estimated
        .iter()
        .filter(|l| l.text.starts_with("chest roll"))
        .count();
    assert!(chest_roll <= 1, "named once: {:?}", view.not_estimated);
    assert!(
        view.chest.starts_with("chest assumed level"),
        "{}",
        view.chest
    );
    // The head's zero within its 1σ's reach: the error sources were estimated, not absorbed.
    let (est, sig, truth) = (
        report.offsets.unwrap(),
        report.sigma.unwrap(),
        app.truth().unwrap(),
    );
    for k in 0..3 {
        let e = crate::app::summary::wrap_angle(est.get(k) - truth.get(k));
        assert!(
            e.abs() < 4.0 * sig.get(k) + 1e-4,
            "joint {k}: {e} vs {}",
            sig.get(k)
        );
    }
}

#[test]
fn the_model_choice_is_taken_and_refused_where_the_imu_cannot_have_it() {
    let (mut app, _robot, t) = ready_with("xsens-mtx", &[]);
    assert_eq!(
        app.run_config().unwrap().model.set.to_string(),
        "offsets+mount"
    );
    assert!(app.set_field("model", "offsets+mount+bias"));
    let why = app
        .start_blocked(t)
        .expect("an orientation IMU has no bias");
    assert!(
        matches!(why, AppError::Model(_)) && why.to_string().contains("orientation"),
        "{why}"
    );
    assert!(app.run_all(t).is_err());
    assert!(app.poll_request().is_none(), "nothing moved");
    assert!(app.set_field("model", "offsets"));
    assert!(app.run_config().unwrap().model.is_paper());
    assert!(app.set_field("model", "offsets+gyro"));
    assert!(
        app.start_blocked(t)
            .unwrap()
            .to_string()
            .starts_with("model:")
    );
    // Without a preset, auto is the paper's model (the command line's default).
    let (app, _, _) = ready();
    assert!(app.run_config().unwrap().model.is_paper());
}

#[test]
fn a_target_makes_the_design_time_optimal_and_each_pose_shows_its_cost_and_bound() {
    let (mut app, mut robot, mut t) = ready_with("bno055", &[("target", "x")]);
    assert!(
        app.start_blocked(t)
            .unwrap()
            .to_string()
            .starts_with("target:")
    );
    assert!(app.set_field("target", "0.1"));
    let config = app.run_config().unwrap();
    assert!(config.time_optimal);
    assert!((config.target_sigma - 0.1f64.to_radians()).abs() < 1e-15);
    app.run_all(t).unwrap();
    let mut shown = Vec::new();
    drive(&mut app, &mut robot, &mut t, |a, _| {
        if let Some(it) = a.last_iteration().filter(|_| a.report.is_none()) {
            let line = pose_progress(it);
            if shown.last() != Some(&line) {
                shown.push(line);
            }
        }
        a.run == RunState::Finished
    });
    let report = app.report.clone().unwrap();
    assert!(report.verdict.is_success(), "{:?}", report.verdict);
    // Every pose was shown during the run with its robot-seconds and its bound.
    assert!(shown.len() >= 3, "{shown:?}");
    let seconds: Vec<f64> = app.iterations.iter().map(|i| i.robot_seconds).collect();
    assert!(seconds.windows(2).all(|w| w[1] >= w[0]), "{seconds:?}");
    assert!(shown[0].starts_with("pose 0 · "), "{}", shown[0]);
    let last = &app.iterations[app.iterations.len() - 1];
    assert!(last.bound.is_some());
    // The second pose cannot separate 11 parameters: no bound yet, and the page says why;
    // a later pose shows it.
    assert!(
        shown
            .iter()
            .any(|l| l.contains(&format!("{:.1} robot-s", seconds[1]))
                && l.contains("uncertainty not yet meaningful")),
        "{shown:?}"
    );
    assert!(shown.iter().any(|l| l.contains("bound ")), "{shown:?}");
    // It stopped where the bound says the target is reached.
    let b = report.bound.unwrap();
    for k in 0..3 {
        assert!(b.get(k).to_degrees() <= 0.1 + 1e-9, "{b:?}");
    }
}

#[test]
fn the_export_carries_the_error_sources_their_sigmas_and_the_identifiability() {
    let (mut app, mut robot, mut t) = ready_with("bno055", &[("samples", "50")]);
    run(&mut app, &mut robot, &mut t);
    let ctx = ExportContext::of(&app, t, None).unwrap();
    let json: serde_json::Value = serde_json::from_str(&report_json(&ctx)).unwrap();
    let model = &json["report"]["model"];
    assert_eq!(model["set"], "offsets+mount+bias+scale");
    let params = model["parameters"].as_array().unwrap();
    assert_eq!(params.len(), 8);
    for p in params {
        assert!(
            p["value"].is_number() && p["sigma"].as_f64().unwrap() > 0.0,
            "{p}"
        );
    }
    assert_eq!(model["identifiability"]["rank"], 11);
    let not_estimated = model["not_estimated"].as_array().unwrap();
    assert!(
        not_estimated.iter().any(|f| f["text"]
            .as_str()
            .unwrap()
            .contains("mount z and pan offset")),
        "{not_estimated:?}"
    );
    assert!(model["chest"]["text"].as_str().unwrap().contains("level"));
    // Issue 20, point 7: the units block names the bias's and the scale's units too.
    assert_eq!(json["units"]["bias"], "m/s²");
    assert_eq!(json["units"]["angles"], "rad");
    assert!(
        json["units"]["scale"]
            .as_str()
            .unwrap()
            .starts_with("ratio")
    );
}

#[test]
fn a_live_robot_that_names_its_imu_preset_gets_the_model_it_needs() {
    let mut app = App::new(Mode::Live);
    let robot = headcal_core::protocol::RobotDescription {
        name: "realistic head".into(),
        link: "sim".into(),
        head: headcal_core::HeadModel::icub(),
        limits: headcal_core::JointLimits::paper(),
        speed_limit: Joints::splat(0.2),
        imu: headcal_core::ImuKind::Accelerometer,
        imu_rate_hz: 50.0,
        encoder_resolution: 0.0,
        noise: headcal_core::NoiseModel::default(),
        joint_names: Joints::NAMES.map(String::from),
        max_offset: 0.2,
        target_sigma: None,
    };
    let hello = |preset| crate::app::HelloInfo {
        zero: Joints::ZERO,
        watchdog_s: 1.0,
        interrupted: None,
        imu_preset: preset,
    };
    app.handle(
        0.0,
        RobotInput::Connected {
            session: "s1".into(),
            robot: Some(robot.clone()),
            controller: true,
        },
    );
    app.on_hello(0.0, hello(Some(ImuPreset::Bno055)));
    let config = app.run_config().unwrap();
    assert_eq!(config.model.set.to_string(), "offsets+mount+bias+scale");
    // The time-optimal design plans with the robot's own speeds and rate.
    assert_eq!(config.timing.speed, Joints::splat(0.2));
    assert_eq!(config.timing.sample_rate_hz, 50.0);
    // A robot without a preset: the paper's model, unless chosen.
    app.handle(
        1.0,
        RobotInput::Connected {
            session: "s2".into(),
            robot: Some(robot),
            controller: true,
        },
    );
    app.on_hello(1.0, hello(None));
    assert!(app.run_config().unwrap().model.is_paper());
    assert!(app.set_field("model", "offsets+mount+bias"));
    assert_eq!(
        app.run_config().unwrap().model.set.to_string(),
        "offsets+mount+bias"
    );
}
