//! The results panel (estimate, uncertainty, truth, verify and apply), the exports' snippet
//! and the paper's Table III.

use super::{Dom, esc};
use crate::app::model;
use crate::app::summary::{self, UncertaintyKind};
use crate::app::{App, Verify};
use crate::calib_export::CalibView;
use crate::export::JOINTS;
use headcal_core::Verdict;
use headcal_core::export::icub_calib::IcubCalibError;
use std::fmt::Write;

fn opt(v: Option<f64>, digits: usize) -> String {
    v.map_or("—".into(), |x| format!("{x:+.digits$}"))
}

pub fn table3(app: &App) -> String {
    let mut h = String::from(
        "<thead><tr><th>it</th><th>tilt°</th><th>swing°</th><th>pan°</th><th>r31</th><th>r32</th><th>r13</th><th>r23</th><th>r33</th><th>|residual|</th><th>moves</th><th>robot s</th><th>bound° tilt swing pan</th><th>verdict</th></tr></thead><tbody>",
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
            "<tr><td>{}</td><td>{:+.2}</td><td>{:+.2}</td><td>{:+.2}</td><td>{}</td><td>{}</td><td>{}</td><td>{}</td><td>{}</td><td>{:.4}</td><td>{}</td><td>{:.1}</td><td>{}</td><td title=\"{}\">{v}</td></tr>",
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
            it.robot_seconds,
            it.bound.map_or("—".into(), |b| format!(
                "{:.3} {:.3} {:.3}",
                b.tilt.to_degrees(),
                b.swing.to_degrees(),
                b.pan.to_degrees()
            )),
            esc(it.verdict.reason())
        );
    }
    if app.iterations.is_empty() {
        h.push_str("<tr><td colspan=\"14\" class=\"hint\" style=\"text-align:left\">No iterations yet.</td></tr>");
    }
    h.push_str("</tbody>");
    h
}

pub fn render(dom: &Dom, app: &App, now: f64) {
    let report = app.report.as_ref();
    let est = app.estimate();
    let u = summary::uncertainty(report, app.last_iteration());
    let truth = app.truth();
    let bound = u.is_some_and(|u| u.kind == UncertaintyKind::Bound);
    let mut h = format!(
        "<thead><tr><th>joint</th><th>offset ± {}</th>",
        if bound { "bound*" } else { "1σ" }
    );
    if truth.is_some() {
        h.push_str("<th>truth</th><th>error</th>");
    }
    h.push_str("</tr></thead><tbody>");
    for (k, name) in JOINTS.iter().enumerate() {
        let v = est.map(|e| e.get(k));
        let s = u.map(|u| u.values.get(k));
        let (shown_deg, shown_rad) = summary::joint_estimate(report, app.last_iteration(), k);
        // Degrees for people, radians (what the robot's configuration takes) beneath.
        let _ = write!(
            h,
            "<tr><td>{name}</td><td id=\"est-{name}\" data-rad=\"{}\" data-sigma=\"{}\" data-kind=\"{}\"><div class=\"big\">{}</div><div class=\"hint mono\">{}</div></td>",
            v.map_or(String::new(), |x| format!("{x}")),
            s.map_or(String::new(), |x| format!("{x}")),
            u.map_or("", |u| u.kind.name()),
            esc(&shown_deg),
            esc(&shown_rad)
        );
        if let Some(t) = truth {
            let err = v.map(|x| summary::wrap_angle(x - t.get(k)));
            let within = match (err, s) {
                (Some(e), Some(s)) => summary::error_tone(e, s).class(),
                _ => "",
            };
            let _ = write!(
                h,
                "<td id=\"truth-{name}\" data-rad=\"{}\">{:+.3}°</td><td id=\"err-{name}\" class=\"{within}\" title=\"estimate minus truth; green within 3 times the ± and the ±{:.1}° target, amber beyond the target, red beyond 3 times the ±\">{}</td>",
                t.get(k),
                t.get(k).to_degrees(),
                summary::TARGET_SIGMA_DEG,
                err.map_or("—".into(), |e| format!("{:+.3}°", e.to_degrees()))
            );
        }
        h.push_str("</tr>");
    }
    h.push_str("</tbody>");
    dom.set_html("estimate", &h);
    let note = match summary::uncertainty_note(report, app.last_iteration()) {
        Some(note) => format!("{note}; a ± appears once the poses can give one."),
        None if bound => "* This method computes no uncertainty: ± is the Cramér-Rao bound at the poses it visited, the least error any estimator could have there. The paper's methods are often several times worse.".into(),
        None => String::new(),
    };
    dom.set_text("estimate-note", &note);

    let mut m = String::new();
    let status = match report {
        Some(r) => summary::summarize(r, app.end_reason.as_deref()).1,
        None if app.run == crate::app::RunState::Paused => "paused".into(),
        None if app.is_calibrating() => "running".into(),
        None => "no result yet".into(),
    };
    let _ = write!(
        m,
        "<span>status</span><span id=\"result-status\">{}</span>",
        esc(&status)
    );
    if let Some(o) = &app.origin {
        let _ = write!(
            m,
            "<span>robot · session</span><span>{} · {}</span>",
            esc(&o.robot),
            esc(&o.session)
        );
    }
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
    // During the run: robot-seconds spent and the bound reached after the last pose.
    if let (None, Some(it)) = (report, app.last_iteration()) {
        let _ = write!(
            m,
            "<span>last pose</span><span id=\"pose-progress\">{}</span>",
            esc(&model::pose_progress(it))
        );
    }
    if let Some(b) = report.and_then(|r| r.bound) {
        let _ = write!(
            m,
            "<span>bound (1σ)</span><span>{:.3}° {:.3}° {:.3}°</span>",
            b.tilt.to_degrees(),
            b.swing.to_degrees(),
            b.pan.to_degrees()
        );
    }
    let _ = write!(
        m,
        "<span>target</span><span>every joint ±{:.1}° (1σ) or better</span>",
        summary::TARGET_SIGMA_DEG
    );
    if let Some(Verify::Done(v)) = &app.verify {
        let _ = write!(
            m,
            "<span>verify</span><span class=\"{}\">{}: {}</span>",
            if v.pass { "ok" } else { "bad" },
            if v.pass { "passed" } else { "FAILED" },
            esc(&v.summary())
        );
    }
    if let Some(a) = &app.applied {
        let _ = write!(
            m,
            "<span>zero applied</span><span class=\"ok\">{}</span>",
            esc(&format!(
                "{:+.3}° {:+.3}° {:+.3}° on {} ({}) at {}",
                a.offsets.tilt.to_degrees(),
                a.offsets.swing.to_degrees(),
                a.offsets.pan.to_degrees(),
                a.robot,
                a.session,
                summary::iso_utc(a.unix_s)
            ))
        );
    }
    dom.set_html("meta", &m);
    dom.set_html(
        "model-result",
        &report
            .and_then(|r| r.model.as_ref())
            .map_or(String::new(), |mr| model_html(&model::ModelView::of(mr))),
    );

    dom.enable("dl-json", report.is_none().then_some("no report yet"));
}

/// The extended model's error sources with their 1σ, the identifiability verdict, what the
/// data did not decide, and the chest assumption.
fn model_html(v: &model::ModelView) -> String {
    let mut h = format!(
        "<table id=\"model-params\"><thead><tr><th>model {}</th><th>value</th><th>1σ</th></tr></thead><tbody>",
        esc(&v.set)
    );
    for p in &v.parameters {
        let _ = write!(
            h,
            "<tr><td>{}</td><td>{}</td><td>± {}</td></tr>",
            esc(p.name),
            esc(&p.value),
            esc(&p.sigma)
        );
    }
    h.push_str("</tbody></table>");
    let _ = write!(
        h,
        "<div id=\"model-verdict\" class=\"{}\">{} <span class=\"hint\">({})</span></div>",
        v.concern.class(),
        esc(&v.verdict),
        esc(&v.detail)
    );
    for line in &v.not_estimated {
        let _ = write!(
            h,
            "<div class=\"not-estimated {}\">{}</div>",
            line.concern.class(),
            esc(&line.text)
        );
    }
    let _ = write!(h, "<div class=\"hint\">{}</div>", esc(&v.chest));
    h
}

/// The robot's own calibrator file: the patched head-calib.xml, its diff, or what is
/// missing; headed by whether the result's zero was already applied through the bridge.
pub fn icub_export(dom: &Dom, app: &App, now: f64, calib: &CalibView) {
    let no_file = match calib {
        CalibView::Patched { .. } => None,
        CalibView::NoReport => Some("no report yet"),
        CalibView::Refused(IcubCalibError::Undetermined { .. }) => {
            Some("the data determine none of the joints")
        }
        CalibView::Refused(_) => Some("the calibration did not converge"),
        CalibView::NeedFile { .. } => Some("choose the robot's head-calib.xml first"),
        CalibView::BadFile { .. } => Some("this file cannot be patched"),
    };
    dom.enable("dl-config", no_file);
    dom.enable(
        "copy",
        matches!(calib, CalibView::NoReport).then_some("no report yet"),
    );
    let text = match crate::export::ExportContext::of(app, now, None) {
        Some(ctx) => crate::export::with_applied_note(&ctx, calib.text()),
        None => calib.text(),
    };
    dom.set_text("snippet", &text);
}
