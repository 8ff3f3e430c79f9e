//! Issue 20's words a technician reads: an offline demo's error beyond the target is not
//! green (8); the identifiability verdict in plain words (7).

use super::super::summary::{Tone, error_tone};

/// Point 8: an error of −0.598° with a ± that covers it (3σ = 0.9°) is honest but beyond
/// the ±0.5° target: amber, never green; within both, green; beyond 3σ, red.
#[test]
fn an_error_beyond_the_target_is_not_green() {
    let deg = f64::to_radians;
    assert_eq!(error_tone(deg(-0.598), deg(0.3)), Tone::Caution);
    assert_eq!(error_tone(deg(0.598), deg(0.3)), Tone::Caution);
    assert_eq!(error_tone(deg(-0.2), deg(0.3)), Tone::Good);
    assert_eq!(error_tone(deg(0.5), deg(0.3)), Tone::Good);
    assert_eq!(error_tone(deg(-0.2), deg(0.05)), Tone::Bad);
    assert_eq!(error_tone(deg(2.0), deg(0.3)), Tone::Bad);
    assert_eq!(error_tone(f64::NAN, deg(0.3)), Tone::Bad);
}

/// Point 7: the identifiability verdict in plain words, amber only where the offsets are
/// touched; every "not estimated" line names, first, a parameter that is not in the table.
#[test]
fn the_model_verdict_is_plain_words_and_names_only_what_was_not_estimated() {
    use crate::app::model::{Concern, ModelView};
    use headcal_core::extended::{Finding, Identifiability, ModelReport, Parameter, Severity};
    let (mut app, mut robot, mut t) = super::extended::ready_with("bno055", &[("samples", "50")]);
    app.run_all(t).unwrap();
    super::drive(&mut app, &mut robot, &mut t, |a, _| {
        a.run == crate::app::RunState::Finished
    });
    let report = app.report.clone().unwrap();
    let model: &ModelReport = report.model.as_ref().unwrap();
    let view = ModelView::of(model);
    let jargon = ["rank", "condition", "identifiable", "poorly separated"];
    for word in jargon {
        assert!(!view.verdict.contains(word), "{word:?} in {}", view.verdict);
    }
    let in_table: Vec<&str> = view.parameters.iter().map(|p| p.name).collect();
    assert!(!view.not_estimated.is_empty());
    for line in &view.not_estimated {
        let first = line.text.split(" is not estimated").next().unwrap();
        assert!(
            !in_table.contains(&first) && !first.ends_with("offset"),
            "{first:?} is in the table: {}",
            line.text
        );
    }
    // Made-up findings: the words and tones for each kind.
    let finding = |severity, parameters: Vec<Parameter>, text: &str| Finding {
        severity,
        parameters,
        condition: 3.8e4,
        text: text.into(),
    };
    let mut m = model.clone();
    m.identifiability = Identifiability {
        findings: vec![finding(
            Severity::PoorlySeparated,
            vec![Parameter::BiasZ, Parameter::ScaleZ],
            "bias z and scale z: poorly separated (condition 4e4)",
        )],
        ..m.identifiability.clone()
    };
    let v = ModelView::of(&m);
    assert_eq!(
        v.verdict,
        "bias z and scale z can hardly be told apart with these poses; the offsets are unaffected (their ± includes it)"
    );
    assert_eq!(v.concern, Concern::Note, "not green, not alarming");
    m.identifiability.findings[0]
        .parameters
        .push(Parameter::TiltOffset);
    assert_eq!(ModelView::of(&m).concern, Concern::Offsets, "amber");
    m.identifiability.findings[0].severity = Severity::NotSeparable;
    assert_eq!(ModelView::of(&m).concern, Concern::Unresolved, "red");
    m.identifiability.findings.clear();
    let v = ModelView::of(&m);
    assert_eq!(
        v.concern,
        Concern::None,
        "green only when all is told apart"
    );
    // The core's line "bias z, scale z and chest roll: ...: chest roll is not estimated"
    // is led by chest roll alone.
    m.not_estimated = vec![finding(
        Severity::NotSeparable,
        vec![Parameter::BiasZ, Parameter::ScaleZ, Parameter::ChestRoll],
        "bias z, scale z and chest roll: cannot be separated (one combination of them is not seen): chest roll is not estimated (taken as 0.0000°)",
    )];
    let v = ModelView::of(&m);
    assert_eq!(
        v.not_estimated[0].text,
        "chest roll is not estimated (taken as 0.0000°): these poses cannot tell it from bias z and scale z"
    );
    assert_eq!(v.not_estimated[0].concern, Concern::Note);
}

/// Point 5: the chain check's long sampling shows progress in the status line: which
/// move, then how many of the pose's samples are in (it said only "first pose…").
#[test]
fn the_chain_check_shows_its_progress() {
    use crate::app::summary::status_line;
    use crate::app::{App, Mode, RunState};
    use crate::robot::OfflineRobot;
    use headcal_core::sim::SimConfig;
    let sim = SimConfig::random(3, 0.05);
    let mut app = App::new(Mode::Offline);
    let mut robot = OfflineRobot::new(sim.clone());
    app.connect_offline(0.0, &sim);
    app.config.chain_check.enabled = true;
    let mut t = 0.0;
    super::drive(&mut app, &mut robot, &mut t, |a, t| {
        a.imu.len() >= 20 && a.imu_status(t).still
    });
    app.workspace_clear = true;
    app.limits_confirmed = true;
    app.run_all(t).unwrap();
    let mut lines: Vec<String> = Vec::new();
    super::drive(&mut app, &mut robot, &mut t, |a, now| {
        let line = status_line(a, now).1;
        if lines.last() != Some(&line) {
            lines.push(line);
        }
        a.run == RunState::Finished || !a.iterations.is_empty()
    });
    let sampling: Vec<(usize, usize)> = lines
        .iter()
        .filter(|l| l.starts_with("running · chain check: moving "))
        .filter_map(|l| {
            let (k, n) = l
                .rsplit_once(" · ")?
                .1
                .strip_suffix(" samples")?
                .split_once('/')?;
            Some((k.parse().ok()?, n.parse().ok()?))
        })
        .collect();
    assert!(sampling.len() >= 4, "{lines:#?}");
    assert!(
        sampling
            .windows(2)
            .any(|w| w[1].0 > w[0].0 && w[1].1 == w[0].1),
        "the count rises within a pose: {lines:#?}"
    );
    let first = lines.iter().find(|l| l.starts_with("running")).unwrap();
    assert!(
        first.starts_with("running · chain check: first pose · "),
        "{lines:#?}"
    );
}

/// The STOP note says its advice once ("...; use the robot's e-stop (or the console that
/// controls the robot); use the robot's e-stop" was seen in the layout e2e).
#[test]
fn a_stop_not_sent_says_its_advice_once() {
    use crate::app::stop::USE_THE_E_STOP;
    use crate::app::{App, Mode};
    for mode in [Mode::Offline, Mode::Live] {
        let mut app = App::new(mode);
        app.stop_now(1.0);
        let note = app.stop_note(false);
        assert!(note.loud, "{note:?}");
        assert_eq!(
            note.text.matches(USE_THE_E_STOP).count(),
            1,
            "{}",
            note.text
        );
    }
}
