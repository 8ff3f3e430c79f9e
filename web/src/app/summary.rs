//! A result in honest words: how sure it is, and whether that is good enough.
//!
//! Green is kept for a converged result whose every joint's 1σ meets the console's target
//! ([`TARGET_SIGMA_DEG`]). The paper's methods (systematic, Broyden) compute no uncertainty:
//! for them the Cramér-Rao bound at the poses they visited is shown, marked as a bound: the
//! least any estimator could achieve there (the paper's methods reach 4-6 times it,
//! docs/benchmarks.md), so such a result is never shown as meeting the target. Uprightness at
//! the zero says nothing about pan.

use super::{App, RunState};
use crate::export::{JOINTS, deg, rad};
use headcal_core::protocol::InterruptedRun;
use headcal_core::{CalibrationReport, IterationEvent, Joints, Verdict};

/// The console's target: a result shows green when every joint's 1σ is at most this
/// (degrees). Half a degree: a zero a technician can trust without a second run, and what
/// the designed method reaches with 10 samples per pose on the iCub's noise.
pub const TARGET_SIGMA_DEG: f64 = 0.5;

/// Where a displayed ± comes from.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum UncertaintyKind {
    /// The method's own 1σ (its covariance).
    Sigma,
    /// The Cramér-Rao bound at the poses visited: a lower bound on the 1σ.
    Bound,
}

impl UncertaintyKind {
    pub fn name(self) -> &'static str {
        match self {
            UncertaintyKind::Sigma => "sigma",
            UncertaintyKind::Bound => "bound",
        }
    }
}

#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Uncertainty {
    /// Per joint (radians).
    pub values: Joints,
    pub kind: UncertaintyKind,
}

impl Uncertainty {
    /// The largest joint's value (radians) and its name.
    pub fn worst(&self) -> (f64, &'static str) {
        (0..3).map(|k| (self.values.get(k), JOINTS[k])).fold(
            (f64::NEG_INFINITY, JOINTS[0]),
            |a, b| {
                if b.0 > a.0 { b } else { a }
            },
        )
    }
}

/// The uncertainty to show with an estimate: the method's sigma, or else the bound.
pub fn uncertainty(
    report: Option<&CalibrationReport>,
    last: Option<&IterationEvent>,
) -> Option<Uncertainty> {
    let (sigma, bound) = match (report, last) {
        (Some(r), _) => (r.sigma, r.bound),
        (None, Some(i)) => (i.sigma, i.bound),
        (None, None) => (None, None),
    };
    match (sigma, bound) {
        (Some(s), _) => Some(Uncertainty {
            values: s,
            kind: UncertaintyKind::Sigma,
        }),
        (None, Some(b)) => Some(Uncertainty {
            values: b,
            kind: UncertaintyKind::Bound,
        }),
        _ => None,
    }
}

/// Why the shown estimate carries no ± yet, when it does not: the poses so far cannot give
/// a meaningful uncertainty (the core withholds it: too few poses for the parameters, or
/// poses that do not separate them), in the words the page shows.
pub fn uncertainty_note(
    report: Option<&CalibrationReport>,
    last: Option<&IterationEvent>,
) -> Option<String> {
    let why = match (report, last) {
        (Some(r), _) => r.uncertainty_withheld.as_ref(),
        (None, Some(i)) => i.uncertainty_withheld.as_ref(),
        (None, None) => None,
    }?;
    Some(format!("uncertainty not yet meaningful: {why}"))
}

/// One joint's estimate as the results table shows it: degrees (with the ±, or why there is
/// none) and radians beneath; a joint the data cannot determine says so instead of a number
/// that would look like one.
pub fn joint_estimate(
    report: Option<&CalibrationReport>,
    last: Option<&IterationEvent>,
    joint: usize,
) -> (String, String) {
    let estimate = report
        .and_then(|r| r.offsets)
        .or_else(|| last.and_then(|i| i.estimate));
    let Some(v) = estimate.map(|e| e.get(joint)) else {
        return ("—".into(), String::new());
    };
    let undetermined = match (report, last) {
        (Some(r), _) => &r.undetermined,
        (None, Some(i)) => &i.undetermined,
        (None, None) => return ("—".into(), String::new()),
    };
    if let Some(u) = undetermined.iter().find(|u| u.joint.index() == joint) {
        return (
            "cannot be determined".into(),
            format!(
                "the estimate {:+.1}° means nothing: {}",
                v.to_degrees(),
                u.reason
            ),
        );
    }
    if uncertainty_note(report, last).is_some() {
        return (
            format!("{} (uncertainty not yet meaningful)", deg(v, None)),
            rad(v, None),
        );
    }
    let s = uncertainty(report, last).map(|u| u.values.get(joint));
    (deg(v, s), rad(v, s))
}

/// How the result should look.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Tone {
    /// Converged, and sure enough: green.
    Good,
    /// Usable with care, or stopped: orange.
    Caution,
    /// Not to be trusted: red.
    Bad,
}

impl Tone {
    pub fn class(self) -> &'static str {
        match self {
            Tone::Good => "ok",
            Tone::Caution => "warn",
            Tone::Bad => "bad",
        }
    }
}

/// How an offline demo's error (estimate minus the simulated truth, radians) looks beside
/// its 1σ (`sigma`, radians): green only when it is within 3σ *and* within the console's
/// ±[`TARGET_SIGMA_DEG`] target; amber when within 3σ but beyond the target (the ± was
/// honest, the result is not good enough); red beyond 3σ (the ± was wrong).
pub fn error_tone(error: f64, sigma: f64) -> Tone {
    let e = error.abs();
    // (A NaN error or sigma is red too.)
    if e.is_nan() || sigma.is_nan() || e > 3.0 * sigma {
        Tone::Bad
    } else if e <= TARGET_SIGMA_DEG.to_radians() {
        Tone::Good
    } else {
        Tone::Caution
    }
}

/// A finished run in words, with its tone.
pub fn summarize(report: &CalibrationReport, end_reason: Option<&str>) -> (Tone, String) {
    let (tone, text) = summarize_verdict(report, end_reason);
    let (tone, text) = match report.undetermined_words() {
        Some(why) if report.applicable_offsets().is_some() => (
            if tone == Tone::Bad {
                Tone::Bad
            } else {
                Tone::Caution
            },
            format!(
                "{text} · {why}: Apply zero and the exports leave it as it is (the other joints alone)"
            ),
        ),
        Some(why) => (Tone::Bad, format!("{text} · {why}: nothing to apply")),
        None => (tone, text),
    };
    let text = match uncertainty_note(Some(report), None) {
        Some(note) => format!("{text} · {note}"),
        None => text,
    };
    if report.partial && report.offsets.is_some() {
        (
            if tone == Tone::Good {
                Tone::Caution
            } else {
                tone
            },
            format!("PARTIAL RESULT (the run did not finish): {text}"),
        )
    } else {
        (tone, text)
    }
}

fn summarize_verdict(report: &CalibrationReport, end_reason: Option<&str>) -> (Tone, String) {
    // A joint the data cannot determine is said apart: its ± is not the worst one's.
    let u = uncertainty(Some(report), None).map(|mut u| {
        for x in &report.undetermined {
            let mut a = u.values.to_array();
            a[x.joint.index()] = 0.0;
            u.values = Joints::from_array(a);
        }
        u
    });
    let target = TARGET_SIGMA_DEG;
    match &report.verdict {
        Verdict::Converged { .. } => match u {
            Some(u) if u.kind == UncertaintyKind::Sigma => {
                let (worst, joint) = u.worst();
                let worst = worst.to_degrees();
                if worst <= target {
                    (
                        Tone::Good,
                        format!(
                            "converged: upright within noise; estimate ±{worst:.2}° ({joint}, 1σ), within the ±{target:.1}° target"
                        ),
                    )
                } else {
                    (
                        Tone::Caution,
                        format!(
                            "converged, but not sure enough: estimate ±{worst:.2}° ({joint}, 1σ) is above the ±{target:.1}° target; take more samples per pose, or use the designed method"
                        ),
                    )
                }
            }
            Some(u) => {
                let (worst, joint) = u.worst();
                (
                    Tone::Caution,
                    format!(
                        "converged: upright within noise (tilt and swing; uprightness says nothing of pan). {} computes no uncertainty: at best ±{:.2}° ({joint}, the bound at its poses), often several times worse; the designed method measures it",
                        report.method.name(),
                        worst.to_degrees()
                    ),
                )
            }
            None => (
                Tone::Caution,
                "converged: upright within noise; no uncertainty available".into(),
            ),
        },
        Verdict::Aborted => (
            Tone::Caution,
            format!(
                "aborted: {}",
                end_reason.unwrap_or("stopped before the end")
            ),
        ),
        Verdict::NotConverged { reason } => (Tone::Bad, format!("not converged: {reason}")),
        Verdict::Misfit { reason, .. } => (Tone::Bad, format!("misfit, not converged: {reason}")),
        Verdict::Failed { reason } => (Tone::Bad, format!("failed: {reason}")),
        Verdict::Running { reason } => (Tone::Caution, format!("running: {reason}")),
    }
}

/// The line under the header: how the last run ended, or what goes on, or what the console
/// waits for; with its CSS class (`ok`, `warn`, `bad`, `paused`, `run` or empty).
pub fn status_line(app: &App, now: f64) -> (&'static str, String) {
    if let Some(r) = &app.report {
        let (tone, mut text) = summarize(r, app.end_reason.as_deref());
        if r.offsets.is_some() {
            if let Some(why) = app.result_blocked().filter(|_| app.applied.is_none()) {
                text = format!("{text} · read only: {why}");
            }
        }
        if let Some(a) = &app.applied {
            text = format!(
                "{text} · zero applied on {} ({})",
                a.robot,
                iso_utc(a.unix_s)
            );
        }
        return (tone.class(), text);
    }
    if app.run == RunState::Paused {
        let text = match (&app.pause_reason, app.last_iteration()) {
            (Some(why), _) => format!(
                "PAUSED: {why}; the head was stopped. Tick it again, then Run to go on (Abort ends the run)"
            ),
            (None, Some(i)) => format!(
                "PAUSED after iteration {}: Run to go on, Step for one more iteration, Abort to end",
                i.iteration
            ),
            (None, None) => "PAUSED: Run to go on, Abort to end".into(),
        };
        return ("paused", text);
    }
    if let Some(it) = app.last_iteration() {
        return (
            "run",
            format!(
                "running · iteration {} · {}",
                it.iteration,
                it.verdict.reason()
            ),
        );
    }
    if let Some(check) = app.check_progress() {
        return ("run", format!("running · {check}"));
    }
    if app.is_calibrating() {
        return ("run", "running · first pose…".into());
    }
    match app.start_blocked(now) {
        Some(why) => ("", format!("Waiting: {why}.")),
        None => (
            "",
            "Ready: press Run, or Step for one iteration at a time.".into(),
        ),
    }
}

/// A run the bridge reports interrupted, in words, with the command that re-estimates it.
pub fn interrupted_text(run: &InterruptedRun) -> String {
    let recorded = match &run.recording {
        Some(file) => format!("recorded as {file}: `headcal replay {file}` re-estimates it"),
        None => "not recorded (the bridge runs without a data folder)".into(),
    };
    format!(
        "a run was interrupted at {} (session {}): {}; {recorded}",
        when(run.time),
        run.session,
        run.reason
    )
}

/// A bridge time in words: Unix seconds as a UTC date, or else seconds of the bridge's clock.
pub fn when(t: f64) -> String {
    if t > 1.0e9 {
        iso_utc(t)
    } else {
        format!("{t:.1} s of the bridge's clock")
    }
}

/// Unix seconds as `2024-05-01 12:34:56 UTC`.
pub fn iso_utc(unix_s: f64) -> String {
    let secs = unix_s.floor() as i64;
    let (days, rem) = (secs.div_euclid(86_400), secs.rem_euclid(86_400));
    // Howard Hinnant's days-to-civil.
    let z = days + 719_468;
    let era = z.div_euclid(146_097);
    let doe = z.rem_euclid(146_097);
    let yoe = (doe - doe / 1460 + doe / 36_524 - doe / 146_096) / 365;
    let doy = doe - (365 * yoe + yoe / 4 - yoe / 100);
    let mp = (5 * doy + 2) / 153;
    let d = doy - (153 * mp + 2) / 5 + 1;
    let m = if mp < 10 { mp + 3 } else { mp - 9 };
    let y = yoe + era * 400 + i64::from(m <= 2);
    format!(
        "{y:04}-{m:02}-{d:02} {:02}:{:02}:{:02} UTC",
        rem / 3600,
        rem % 3600 / 60,
        rem % 60
    )
}

/// An angle difference wrapped to (-180°, 180°] (radians in and out): the core's one
/// wrapping.
pub use headcal_core::experiment::wrap_angle;

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn dates_are_utc_and_times_say_their_clock() {
        assert_eq!(iso_utc(0.0), "1970-01-01 00:00:00 UTC");
        // `date -u -d @1714566896` prints Wed May  1 12:34:56 UTC 2024.
        assert_eq!(iso_utc(1_714_566_896.4), "2024-05-01 12:34:56 UTC");
        assert_eq!(iso_utc(951_782_400.0), "2000-02-29 00:00:00 UTC");
        assert_eq!(when(12.34), "12.3 s of the bridge's clock");
    }

    #[test]
    fn angle_errors_wrap() {
        let d = f64::to_radians;
        assert!((wrap_angle(d(10080.812)) - d(0.812)).abs() < 1e-9);
        assert!((wrap_angle(d(-190.0)) - d(170.0)).abs() < 1e-9);
        assert!((wrap_angle(d(180.0)) - d(180.0)).abs() < 1e-9);
        assert!((wrap_angle(d(-180.0)) - d(180.0)).abs() < 1e-9);
        assert_eq!(wrap_angle(0.25), 0.25);
    }
}
