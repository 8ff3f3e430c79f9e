//! Human-readable output shared by the command-line jobs.

use headcal_core::{CalibrationReport, Event, Joints};

/// One line of progress for an event (stderr), or nothing.
pub fn progress_line(event: &Event) -> Option<String> {
    match event {
        Event::Iteration(it) => {
            let est = it
                .estimate
                .map(|e| format!("estimate [{:.3}] deg", e.to_degrees()))
                .unwrap_or_else(|| "no estimate yet".into());
            let bound = match (&it.uncertainty_withheld, it.bound) {
                (Some(_), _) => "  uncertainty not yet meaningful".to_string(),
                (None, Some(b)) => {
                    let d = b.to_degrees();
                    format!("  bound [{:.4}, {:.4}, {:.4}] deg", d.tilt, d.swing, d.pan)
                }
                (None, None) => String::new(),
            };
            let undetermined: String = it
                .undetermined
                .iter()
                .map(|u| format!("  {} undetermined", u.joint))
                .collect();
            Some(format!(
                "pose {:>2}  K {:>3}  {:>6.1} s  residual {:.4}  {est}{bound}{undetermined}  ({})",
                it.iteration,
                it.samples,
                it.robot_seconds,
                it.residual_norm,
                it.verdict.reason()
            ))
        }
        Event::Warning { message } => Some(format!("warning: {message}")),
        Event::ChainCheck { message, .. } => Some(message.clone()),
        Event::Stalled { waiting_for, .. } => Some(format!("stalled: waiting for {waiting_for}")),
        Event::Finished(_) => None,
    }
}

fn joints_line(label: &str, j: Joints) -> String {
    let d = j.to_degrees();
    format!(
        "{label:<14} tilt {:>9.4} deg  swing {:>9.4} deg  pan {:>9.4} deg   ({:.5}, {:.5}, {:.5}) rad",
        d.tilt, d.swing, d.pan, j.tilt, j.swing, j.pan
    )
}

/// Prints a report for a person (stdout).
pub fn print_report(report: &CalibrationReport, truth: Option<Joints>) {
    println!("method         {}", report.method);
    println!("verdict        {}", report.verdict.reason());
    match report.offsets {
        Some(o) => println!("{}", joints_line("offsets", o)),
        None => println!("offsets        none"),
    }
    for u in &report.undetermined {
        println!("{:<14} {u}: do not apply it", format!("{} offset", u.joint));
    }
    if let (false, Some(a)) = (report.undetermined.is_empty(), report.applicable_offsets()) {
        println!("{}", joints_line("applicable", a));
    }
    if report.partial {
        println!("partial        the run ended before its method finished: a partial result");
    }
    if let Some(why) = &report.uncertainty_withheld {
        println!("uncertainty    not yet meaningful ({why})");
    }
    if let Some(s) = report.sigma {
        println!("{}", joints_line("1-sigma", s));
    }
    if let Some(t) = report.target_sigma {
        let reached = report.sigma.map(|s| s.max_abs() <= t * (1.0 + 1e-9));
        println!(
            "target         1-sigma {:.4} deg on each offset (time-optimal design){}",
            t.to_degrees(),
            match reached {
                Some(true) => ": reached",
                Some(false) => ": not reached",
                None => "",
            }
        );
    }
    if let Some(b) = report.bound {
        println!("{}", joints_line("bound (CRB)", b));
    }
    if let (Some(t), Some(o)) = (truth, report.offsets) {
        println!("{}", joints_line("truth", t));
        println!("{}", joints_line("error", o - t));
    }
    if let Some(m) = &report.model {
        println!("model          {}", m.set);
        for v in &m.parameters {
            println!(
                "  {:<12} {:>14}  ± {}",
                v.parameter.name(),
                v.parameter.display_value(v.value),
                v.parameter.display_value(v.sigma)
            );
        }
        println!("identifiable   {}", m.identifiability.summary());
        for f in &m.not_estimated {
            println!("not estimated  {}", f.text);
        }
        println!("chest          {}", m.chest.text);
    }
    println!(
        "cost           {} poses, {} moves, {} samples ({} refused), {:.1} s robot time",
        report.iterations,
        report.moves,
        report.samples,
        report.rejected_samples,
        report.robot_seconds
    );
}
