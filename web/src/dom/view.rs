//! The page as a function of the state: every frame, [`render`] writes what changed.
//! The results panel, the snippet and Table III are in [`super::results`].

use super::{Dom, esc, results};
use crate::app::{App, Connection, Level, Mode, RunState, summary};
use crate::basin::BasinJob;
use crate::calib_export::CalibView;
use crate::workflow::{StepState, steps};
use crate::{plots, workflow};
use headcal_core::{Joints, Method};
use std::fmt::Write;

/// What the shell knows beyond the app.
pub struct ViewInfo<'a> {
    pub backend: &'a str,
    pub basin: Option<&'a BasinJob>,
    pub basin_running: bool,
    pub shown_angles: Joints,
    /// The live link only watches (no token).
    pub watching: bool,
    /// Debug lines shown in the log.
    pub log_details: bool,
    /// The iCub export for the current report and chosen file.
    pub calib: &'a CalibView,
}

pub fn fill_methods(dom: &Dom, current: Method) {
    let mut html = String::new();
    for m in Method::ALL {
        let sel = if m == current { " selected" } else { "" };
        let _ = write!(
            html,
            "<option value=\"{}\"{sel}>{}</option>",
            m.name(),
            label(m)
        );
    }
    dom.set_html("method", &html);
}

/// The designed method's model sets: `auto` first (the command line's default).
pub fn fill_models(dom: &Dom, current: &str) {
    use crate::app::model::{ModelChoice, SETS};
    let mut html = String::new();
    let choices = std::iter::once(ModelChoice::Auto).chain(SETS.into_iter().map(ModelChoice::Set));
    for c in choices {
        let v = c.value();
        let sel = if v == current { " selected" } else { "" };
        let _ = write!(
            html,
            "<option value=\"{}\"{sel}>{}</option>",
            esc(&v),
            esc(&c.label())
        );
    }
    dom.set_html("model", &html);
}

fn label(m: Method) -> &'static str {
    match m {
        Method::Systematic => "Paper: systematic (Newton)",
        Method::Broyden => "Paper: Broyden",
        Method::BroydenSafe => "Safeguarded Broyden",
        Method::Designed => "Designed poses (recommended)",
    }
}

pub fn render(dom: &Dom, app: &App, now: f64, info: &ViewInfo) {
    let live = app.mode == Mode::Live;
    for (id, on) in [("mode-offline", !live), ("mode-live", live)] {
        dom.set_class(id, if on { "on" } else { "" });
        dom.set_attr(id, "aria-selected", if on { "true" } else { "false" });
        dom.set_attr(id, "tabindex", if on { "0" } else { "-1" });
    }
    dom.show("setup-offline", !live);
    dom.show("setup-live", live);
    connection(dom, app, now, info);
    fields(dom, app);
    dom.set_checked("ws-clear", app.workspace_clear);
    dom.set_checked("limits-ok", app.limits_confirmed);

    // Workflow.
    let mut html = String::new();
    for s in steps(app, now) {
        let class = match s.state {
            StepState::Done => "done",
            StepState::Current => "current",
            StepState::Pending => "pending",
            StepState::Failed => "failed",
        };
        let mark = if s.state == StepState::Done {
            "✓".to_string()
        } else {
            s.number.to_string()
        };
        // What the mark shows, for a screen reader (the mark itself is hidden from it).
        let said = match s.state {
            StepState::Done => "done",
            StepState::Current => "current step",
            StepState::Pending => "to do",
            StepState::Failed => "failed",
        };
        let _ = write!(
            html,
            "<li class=\"{class}\" data-step=\"{}\"{}><span class=\"n\" aria-hidden=\"true\">{mark}</span><div><div class=\"t\"><span class=\"sr\">{said}: </span>{}</div><div class=\"d\">{}</div></div></li>",
            s.number,
            if s.state == StepState::Current {
                " aria-current=\"step\""
            } else {
                ""
            },
            esc(s.title),
            esc(&s.detail)
        );
    }
    if let Some(done) = workflow::completion(app) {
        let _ = write!(
            html,
            "<li class=\"done complete\" data-step=\"complete\" role=\"status\"><span class=\"n\" aria-hidden=\"true\">✓</span><div><div class=\"t\">Calibration complete</div><div class=\"d\">{}</div></div></li>",
            esc(&done)
        );
    }
    dom.set_html("steps", &html);
    let mut limits = String::from("joint limits (encoder):");
    for (j, lo, hi) in workflow::limit_ranges_deg(&app.config.limits) {
        let _ = write!(limits, "\n  {j:<5} [{lo:+.1}, {hi:+.1}]°");
    }
    dom.set_text("limits", &limits);

    controls(dom, app, now);

    let (class, text) = summary::status_line(app, now);
    dom.set_class("verdict", &format!("hc-verdict {class}"));
    dom.set_text("verdict", &text);

    // Pose readout on the view.
    let e = app.encoders.to_degrees();
    let s = info.shown_angles.to_degrees();
    dom.set_text("pose", &format!(
        "encoders  tilt {:+7.2}° swing {:+7.2}° pan {:+7.2}°\nshown at  tilt {:+7.2}° swing {:+7.2}° pan {:+7.2}°",
        e.tilt, e.swing, e.pan, s.tilt, s.swing, s.pan
    ));

    // Plots and Table III: only when the iteration count or a chart's width changes (the
    // charts are drawn at their shown width, so their text keeps its CSS pixels).
    let (wj, ws, wr) = (
        dom.width("chart-joints"),
        dom.width("chart-settling"),
        dom.width("chart-residual"),
    );
    let version = format!(
        "{}:{}:{}:{wj:.0}:{ws:.0}:{wr:.0}",
        app.iterations.len(),
        app.report.is_some(),
        app.started_at.unwrap_or(-1.0)
    );
    if dom.changed("iterations#version".into(), &version) {
        dom.set_html("chart-joints", &plots::joints_chart(&app.iterations, wj));
        dom.set_html(
            "chart-settling",
            &plots::settling_chart(&app.iterations, ws),
        );
        dom.set_html(
            "chart-residual",
            &plots::residual_chart(&app.iterations, app.config.noise_floor(), wr),
        );
        dom.set_html("table3", &results::table3(app));
    }

    results::render(dom, app, now);
    results::icub_export(dom, app, now, info.calib);
    interrupted(dom, app);
    log(dom, app, info.log_details);
    basin(dom, info);
    dom.restore_focus();
}

fn connection(dom: &Dom, app: &App, now: f64, info: &ViewInfo) {
    let conn_class = match app.connection() {
        Connection::Connected {
            controller: true, ..
        } => "hc-pill ok",
        Connection::Connected { .. }
        | Connection::Connecting { .. }
        | Connection::Greeting { .. }
        | Connection::Reconnecting { .. } => "hc-pill warn",
        Connection::Failed { .. } => "hc-pill bad",
        Connection::Disconnected => "hc-pill",
    };
    let mut conn = app.connection().label();
    if let Connection::Reconnecting {
        retry_at, attempt, ..
    } = app.connection()
    {
        let _ = write!(
            conn,
            " in {:.0} s (attempt {})",
            (retry_at - now).max(0.0).ceil(),
            attempt + 1
        );
    }
    dom.set_class("conn", conn_class);
    dom.set_text("conn", &conn);
    dom.set_attr("conn", "title", &conn);
    dom.set_attr(
        "conn",
        "data-state",
        match app.connection() {
            Connection::Disconnected => "disconnected",
            Connection::Connecting { .. } | Connection::Greeting { .. } => "connecting",
            Connection::Connected { .. } => "connected",
            Connection::Reconnecting { .. } => "reconnecting",
            Connection::Failed { .. } => "failed",
        },
    );
    dom.set_text("backend", &format!("3D: {}", info.backend));

    let connected = app.connection().is_connected();
    let linking = matches!(
        app.connection(),
        Connection::Connecting { .. } | Connection::Greeting { .. }
    );
    dom.enable(
        "sim-start",
        app.is_busy().then_some("a run is in progress").or(app
            .form
            .sim_blocked()
            .is_some()
            .then_some("correct the fields in red first")),
    );
    let busy_link = if connected {
        Some("already connected")
    } else if linking {
        Some("connecting…")
    } else {
        None
    };
    dom.enable("connect", busy_link);
    dom.enable("watch", busy_link);
    dom.enable(
        "disconnect",
        (matches!(app.connection(), Connection::Disconnected)).then_some("not connected"),
    );
    let observer = matches!(
        app.connection(),
        Connection::Connected {
            controller: false,
            ..
        }
    );
    dom.show("request-control", live_observer(app));
    dom.enable(
        "request-control",
        (!observer).then_some("in control already"),
    );

    // The STOP says what it can do from here, and what the bridge answered; loudly when
    // it did not or cannot reach the robot.
    let note = app.stop_note(info.watching);
    dom.set_text("stop-note", &note.text);
    dom.set_class(
        "stop-note",
        if note.loud {
            "hc-stop-note bad"
        } else {
            "hc-stop-note"
        },
    );
    dom.set_attr(
        "stop",
        "title",
        if observer {
            "Stop all motion now (key: Esc). This page observes: the bridge decides, and its answer is shown"
        } else {
            "Stop all motion now (key: Esc)"
        },
    );
}

fn live_observer(app: &App) -> bool {
    app.mode == Mode::Live
        && matches!(
            app.connection(),
            Connection::Connected {
                controller: false,
                ..
            }
        )
}

/// Each typed field says when it is wrong, with the range allowed, where it is typed.
fn fields(dom: &Dom, app: &App) {
    let f = &app.form;
    let truth_err: Vec<String> = crate::app::fields::TRUTH_FIELDS
        .iter()
        .filter_map(|name| f.error(name).map(|e| format!("{}: {e}", &name[6..])))
        .collect();
    for name in crate::app::fields::TRUTH_FIELDS {
        dom.set_invalid(&format!("{name}-in"), f.error(name).is_some());
    }
    dom.set_text("truth-err", &truth_err.join("; "));
    dom.set_invalid("seed-in", f.error("seed").is_some());
    let text = |name| f.error(name).map_or(String::new(), |e| e.to_string());
    dom.set_text("seed-err", &text("seed"));
    dom.set_invalid("target-in", f.error("target").is_some());
    let designed_err: Vec<String> = ["model", "target"]
        .iter()
        .filter_map(|name| f.error(name).map(|e| format!("{name}: {e}")))
        .collect();
    dom.set_text("target-err", &designed_err.join("; "));
    dom.set_invalid("sim-preset", f.error("sim-preset").is_some());
    dom.set_text("sim-preset-err", &text("sim-preset"));
    dom.set_invalid("samples-in", f.error("samples").is_some());
    dom.set_text(
        "samples-err",
        &f.error("samples")
            .map_or(String::new(), |e| format!("samples/pose: {e}")),
    );
}

/// Step/Run need the checks, Pause a run, Abort anything under way; Verify and Apply a
/// result of this robot and session.
fn controls(dom: &Dom, app: &App, now: f64) {
    let blocked = app.start_blocked(now).map(|e| e.to_string());
    let idle = matches!(app.run, RunState::Idle | RunState::Finished);
    let resume_block = if app.run == RunState::Paused {
        app.control_blocked()
            .or_else(|| app.confirmations_missing())
    } else {
        None
    };
    let start_block = if idle {
        blocked.as_deref()
    } else {
        resume_block.as_deref()
    };
    dom.enable(
        "step",
        start_block.or((app.run == RunState::Stepping).then_some("stepping…")),
    );
    dom.enable(
        "run",
        start_block.or((app.run == RunState::Running).then_some("running…")),
    );
    dom.enable(
        "pause",
        (!matches!(app.run, RunState::Running | RunState::Stepping)).then_some("nothing running"),
    );
    dom.enable(
        "abort",
        (!app.is_calibrating()).then_some("no calibration under way"),
    );
    dom.enable("method", (!idle).then_some("a calibration is under way"));
    dom.show("designed-opts", app.method() == Method::Designed);
    for id in ["model", "target-in"] {
        dom.enable(id, (!idle).then_some("a calibration is under way"));
    }
    dom.enable(
        "samples-in",
        (!idle).then_some("a calibration is under way"),
    );
    dom.set_text("method-desc", app.method().description());
    dom.set_attr("view", "data-run", &format!("{:?}", app.run).to_lowercase());
    let verify_block = app.verify_blocked(now);
    dom.enable("verify", verify_block.as_deref());
    dom.enable("apply", app.apply_blocked().as_deref());
}

fn interrupted(dom: &Dom, app: &App) {
    dom.show("interrupted", app.interrupted().is_some());
    if let Some(run) = app.interrupted() {
        dom.set_text("interrupted-text", &summary::interrupted_text(run));
    }
}

fn log(dom: &Dom, app: &App, details: bool) {
    let key = format!(
        "{}:{}:{details}",
        app.said,
        app.log.last().map_or(0.0, |l| l.time)
    );
    if !dom.changed("log#version".into(), &key) {
        return;
    }
    let mut h = String::new();
    let shown = app
        .log
        .iter()
        .rev()
        .filter(|l| details || l.level > Level::Debug)
        .take(80);
    for l in shown {
        let (c, tag) = match l.level {
            Level::Debug => ("dbg", "debug"),
            Level::Info => ("", "info"),
            Level::Warn => ("warn", "warn"),
            Level::Error => ("bad", "ERROR"),
        };
        let _ = write!(
            h,
            "<div class=\"{c}\"><span class=\"t\">{:7.1}s</span><span class=\"lv\">{tag}</span>{}</div>",
            l.time,
            esc(&l.text)
        );
    }
    dom.set_html("log", &h);
}

fn basin(dom: &Dom, info: &ViewInfo) {
    dom.enable("basin-start", info.basin_running.then_some("computing"));
    dom.enable(
        "basin-stop",
        (!info.basin_running).then_some("not computing"),
    );
    let Some(job) = info.basin else { return };
    dom.set_attr(
        "basin-bar",
        "style",
        &format!("width:{:.1}%", job.progress() * 100.0),
    );
    let status = if job.is_done() {
        format!("{}: done, {} trials.", job.method.name(), job.total())
    } else {
        format!(
            "{}: {:.0}% of {} trials{}",
            job.method.name(),
            job.progress() * 100.0,
            job.total(),
            if info.basin_running {
                "…"
            } else {
                " (stopped)"
            }
        )
    };
    dom.set_text("basin-status", &status);
    let width = dom.width("basin");
    let key = format!("{:.3}:{width:.0}", job.progress());
    if dom.changed("basin#version".into(), &key) {
        dom.set_html("basin", &job.to_svg(width));
    }
}
