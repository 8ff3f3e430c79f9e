//! The page as a function of the state: every frame, [`render`] writes what changed.

use super::{Dom, esc};
use crate::app::{App, Connection, Level, Mode, RunState, Verify};
use crate::basin::BasinJob;
use crate::calib_export::CalibView;
use crate::export::{JOINTS, deg, rad};
use crate::workflow::{StepState, steps};
use crate::{plots, workflow};
use headcal_core::{Joints, Method, Verdict};
use std::fmt::Write;

/// What the shell knows beyond the app.
pub struct ViewInfo<'a> {
    pub backend: &'a str,
    pub basin: Option<&'a BasinJob>,
    pub basin_running: bool,
    pub shown_angles: Joints,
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
    dom.set_class("mode-offline", if live { "" } else { "on" });
    dom.set_class("mode-live", if live { "on" } else { "" });
    dom.show("setup-offline", !live);
    dom.show("setup-live", live);

    let conn_class = match &app.connection {
        Connection::Connected {
            controller: true, ..
        } => "hc-pill ok",
        Connection::Connected { .. }
        | Connection::Connecting { .. }
        | Connection::Reconnecting { .. } => "hc-pill warn",
        Connection::Failed { .. } => "hc-pill bad",
        Connection::Disconnected => "hc-pill",
    };
    let mut conn = app.connection.label();
    if let Connection::Reconnecting {
        retry_at, attempt, ..
    } = &app.connection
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
        match &app.connection {
            Connection::Disconnected => "disconnected",
            Connection::Connecting { .. } => "connecting",
            Connection::Connected { .. } => "connected",
            Connection::Reconnecting { .. } => "reconnecting",
            Connection::Failed { .. } => "failed",
        },
    );
    dom.set_text("backend", &format!("3D: {}", info.backend));

    let connected = app.connection.is_connected();
    dom.enable(
        "sim-start",
        (app.is_busy()).then_some("a run is in progress"),
    );
    dom.enable(
        "connect",
        (connected || matches!(app.connection, Connection::Connecting { .. }))
            .then_some("already connected"),
    );
    dom.enable(
        "disconnect",
        (matches!(app.connection, Connection::Disconnected)).then_some("not connected"),
    );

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
        let _ = write!(
            html,
            "<li class=\"{class}\" data-step=\"{}\"><span class=\"n\">{mark}</span><div><div class=\"t\">{}</div><div class=\"d\">{}</div></div></li>",
            s.number,
            esc(s.title),
            esc(&s.detail)
        );
    }
    dom.set_html("steps", &html);
    let mut limits = String::from("joint limits (encoder):");
    for (j, lo, hi) in workflow::limit_ranges_deg(&app.config.limits) {
        let _ = write!(limits, "\n  {j:<5} [{lo:+.1}, {hi:+.1}]°");
    }
    dom.set_text("limits", &limits);

    // Controls: Step/Run need the checks, Pause a run, Abort anything under way.
    let blocked = app.motion_blocked(now);
    let idle = matches!(app.run, RunState::Idle | RunState::Finished);
    let start_block = if idle { blocked.as_deref() } else { None };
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
    dom.enable(
        "samples-in",
        (!idle).then_some("a calibration is under way"),
    );
    dom.set_text("method-desc", app.method.description());
    dom.set_attr("view", "data-run", &format!("{:?}", app.run).to_lowercase());

    // Verdict.
    let (vclass, vtext) = match (&app.report, app.last_iteration()) {
        (Some(r), _) => (
            verdict_class(&r.verdict),
            crate::app::verdict_text(&r.verdict),
        ),
        (None, Some(it)) => (
            "hc-verdict warn",
            format!(
                "iteration {} · {}",
                it.iteration,
                crate::app::verdict_text(&it.verdict)
            ),
        ),
        (None, None) => (
            "hc-verdict",
            match (&blocked, app.run) {
                (Some(why), _) => format!("Waiting: {why}."),
                (None, RunState::Idle) => {
                    "Ready: press Run, or Step for one iteration at a time.".into()
                }
                _ => "Starting…".into(),
            },
        ),
    };
    dom.set_class("verdict", vclass);
    dom.set_text("verdict", &vtext);

    // Pose readout on the view.
    let e = app.encoders.to_degrees();
    let s = info.shown_angles.to_degrees();
    dom.set_text("pose", &format!(
        "encoders  tilt {:+7.2}° swing {:+7.2}° pan {:+7.2}°\nshown at  tilt {:+7.2}° swing {:+7.2}° pan {:+7.2}°",
        e.tilt, e.swing, e.pan, s.tilt, s.swing, s.pan
    ));

    // Plots and Table III: only when the iteration count changes.
    let version = format!(
        "{}:{}:{}",
        app.iterations.len(),
        app.report.is_some(),
        app.started_at.unwrap_or(-1.0)
    );
    if dom.changed("iterations#version".into(), &version) {
        dom.set_html("chart-joints", &plots::joints_chart(&app.iterations));
        dom.set_html(
            "chart-residual",
            &plots::residual_chart(&app.iterations, app.config.noise_floor()),
        );
        dom.set_html("table3", &table3(app));
    }

    results(dom, app, now);
    icub_export(dom, info.calib);
    log(dom, app);
    basin(dom, info);
}

fn verdict_class(v: &Verdict) -> &'static str {
    match v {
        Verdict::Converged { .. } => "hc-verdict ok",
        Verdict::Running { .. } | Verdict::Aborted => "hc-verdict warn",
        _ => "hc-verdict bad",
    }
}

fn opt(v: Option<f64>, digits: usize) -> String {
    v.map_or("—".into(), |x| format!("{x:+.digits$}"))
}

fn table3(app: &App) -> String {
    let mut h = String::from(
        "<thead><tr><th>it</th><th>tilt°</th><th>swing°</th><th>pan°</th><th>r31</th><th>r32</th><th>r13</th><th>r23</th><th>r33</th><th>|residual|</th><th>moves</th><th>verdict</th></tr></thead><tbody>",
    );
    for it in app.iterations.iter().rev() {
        let e = it.encoders.to_degrees();
        let x = &it.entries;
        let v = match &it.verdict {
            Verdict::Running { .. } => "<span class=\"hint\">running</span>".to_string(),
            Verdict::Converged { .. } => "<span class=\"ok\">converged</span>".to_string(),
            other => format!(
                "<span class=\"bad\">{}</span>",
                esc(&crate::app::verdict_text(other))
            ),
        };
        let _ = write!(
            h,
            "<tr><td>{}</td><td>{:+.2}</td><td>{:+.2}</td><td>{:+.2}</td><td>{}</td><td>{}</td><td>{}</td><td>{}</td><td>{}</td><td>{:.4}</td><td>{}</td><td title=\"{}\">{v}</td></tr>",
            it.iteration,
            e.tilt,
            e.swing,
            e.pan,
            opt(Some(x.r31), 4),
            opt(Some(x.r32), 4),
            opt(x.r13, 4),
            opt(x.r23, 4),
            opt(Some(x.r33), 4),
            it.residual_norm,
            it.moves,
            esc(it.verdict.reason())
        );
    }
    if app.iterations.is_empty() {
        h.push_str("<tr><td colspan=\"12\" class=\"hint\" style=\"text-align:left\">No iterations yet.</td></tr>");
    }
    h.push_str("</tbody>");
    h
}

fn results(dom: &Dom, app: &App, now: f64) {
    let report = app.report.as_ref();
    let est = app.estimate();
    let sigma = report
        .and_then(|r| r.sigma)
        .or_else(|| app.last_iteration().and_then(|i| i.sigma));
    let truth = app.truth();
    let mut h = String::from("<thead><tr><th>joint</th><th>offset ± 1σ</th>");
    if truth.is_some() {
        h.push_str("<th>truth</th><th>error</th>");
    }
    h.push_str("</tr></thead><tbody>");
    for (k, name) in JOINTS.iter().enumerate() {
        let v = est.map(|e| e.get(k));
        let s = sigma.map(|s| s.get(k));
        // Degrees for people, radians (what the robot's configuration takes) beneath.
        let _ = write!(
            h,
            "<tr><td>{name}</td><td id=\"est-{name}\" data-rad=\"{}\" data-sigma=\"{}\"><div class=\"big\">{}</div><div class=\"hint mono\">{}</div></td>",
            v.map_or(String::new(), |x| format!("{x}")),
            s.map_or(String::new(), |x| format!("{x}")),
            v.map_or("—".into(), |x| deg(x, s)),
            v.map_or(String::new(), |x| rad(x, s))
        );
        if let Some(t) = truth {
            let err = v.map(|x| x - t.get(k));
            let within = match (err, s) {
                (Some(e), Some(s)) if e.abs() <= 3.0 * s => "ok",
                (Some(_), Some(_)) => "bad",
                _ => "",
            };
            let _ = write!(
                h,
                "<td id=\"truth-{name}\" data-rad=\"{}\">{:+.3}°</td><td class=\"{within}\" title=\"estimate minus truth; green within 3σ\">{}</td>",
                t.get(k),
                t.get(k).to_degrees(),
                err.map_or("—".into(), |e| format!("{:+.3}°", e.to_degrees()))
            );
        }
        h.push_str("</tr>");
    }
    h.push_str("</tbody>");
    dom.set_html("estimate", &h);

    let mut m = String::new();
    let status = match report {
        Some(r) => crate::app::verdict_text(&r.verdict),
        None if app.is_calibrating() => "running".into(),
        None => "no result yet".into(),
    };
    let _ = write!(
        m,
        "<span>status</span><span id=\"result-status\">{}</span>",
        esc(&status)
    );
    let moves = report
        .map(|r| r.moves)
        .or_else(|| app.last_iteration().map(|i| i.moves))
        .unwrap_or(0);
    let poses = report.map(|r| r.iterations).unwrap_or(app.iterations.len());
    let _ = write!(
        m,
        "<span>moves · poses</span><span>{moves} · {poses}</span>"
    );
    let elapsed = match (app.started_at, app.finished_at) {
        (Some(s), Some(f)) => f - s,
        (Some(s), None) => now - s,
        _ => 0.0,
    };
    let robot = report.map_or(String::new(), |r| {
        format!(" (robot {:.1} s)", r.robot_seconds)
    });
    let _ = write!(m, "<span>time</span><span>{elapsed:.1} s{robot}</span>");
    if let Some(b) = report.and_then(|r| r.bound) {
        let _ = write!(
            m,
            "<span>bound (1σ)</span><span>{:.3}° {:.3}° {:.3}°</span>",
            b.tilt.to_degrees(),
            b.swing.to_degrees(),
            b.pan.to_degrees()
        );
    }
    if let Some(Verify::Done(v)) = &app.verify {
        let _ = write!(
            m,
            "<span>verify</span><span class=\"{}\">{}</span>",
            if v.pass { "ok" } else { "bad" },
            esc(&v.summary())
        );
    }
    if let Some(z) = app.zero_applied {
        let _ = write!(
            m,
            "<span>zero applied</span><span class=\"ok\">{}</span>",
            esc(&format!(
                "{:+.3}° {:+.3}° {:+.3}°",
                z.tilt.to_degrees(),
                z.swing.to_degrees(),
                z.pan.to_degrees()
            ))
        );
    }
    dom.set_html("meta", &m);

    let has_report = report.is_some_and(|r| r.offsets.is_some());
    let verify_block = if !has_report {
        Some("run a calibration first")
    } else if !report.is_some_and(|r| workflow::trusted(&r.verdict)) {
        Some("the calibration did not converge")
    } else if app.is_busy() {
        Some("busy")
    } else {
        None
    };
    // Verify moves the head: the same checks as Run (a still head, a live IMU, ...).
    let blocked = app.motion_blocked(now);
    dom.enable("verify", verify_block.or(blocked.as_deref()));
    let passed = matches!(app.verify, Some(Verify::Done(v)) if v.pass);
    dom.enable(
        "apply",
        (!passed)
            .then_some("verify first")
            .or((app.zero_applied.is_some()).then_some("already applied")),
    );
    dom.enable("dl-json", report.is_none().then_some("no report yet"));
}

/// The robot's own calibrator file: the patched head-calib.xml, its diff, or what is missing.
fn icub_export(dom: &Dom, calib: &CalibView) {
    let no_file = match calib {
        CalibView::Patched { .. } => None,
        CalibView::NoReport => Some("no report yet"),
        CalibView::Refused(_) => Some("the calibration did not converge"),
        CalibView::NeedFile { .. } => Some("choose the robot's head-calib.xml first"),
        CalibView::BadFile { .. } => Some("this file cannot be patched"),
    };
    dom.enable("dl-config", no_file);
    dom.enable(
        "copy",
        matches!(calib, CalibView::NoReport).then_some("no report yet"),
    );
    dom.set_text("snippet", &calib.text());
}

fn log(dom: &Dom, app: &App) {
    let key = format!(
        "{}:{}",
        app.log.len(),
        app.log.last().map_or(0.0, |l| l.time)
    );
    if !dom.changed("log#version".into(), &key) {
        return;
    }
    let mut h = String::new();
    for l in app.log.iter().rev().take(80) {
        let c = match l.level {
            Level::Info => "",
            Level::Warn => "warn",
            Level::Error => "bad",
        };
        let _ = write!(
            h,
            "<div class=\"{c}\"><span class=\"t\">{:7.1}s</span>{}</div>",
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
    let key = format!("{:.3}", job.progress());
    if dom.changed("basin#version".into(), &key) {
        dom.set_html("basin", &job.to_svg());
    }
}
