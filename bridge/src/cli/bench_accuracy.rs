//! `headcal bench --calibrations N`: live estimates against what they claim. Runs N
//! calibrations through a running bridge (over the protocol, as `headcal calibrate
//! --connect` does) and compares each estimate's error with the sigma it reports, the
//! truth being the simulated head's (`headcal serve --robot sim --sim-offsets ...`, or the
//! `sim truth` line it prints). Issue 13, point 9: RMS(error/sigma) must be at most 1.2 on
//! every joint.

use crate::client::{self, BridgeClient};
use anyhow::{Context, bail};
use headcal_core::protocol::Role;
use headcal_core::{Joints, Method};
use std::process::ExitCode;

/// What `--calibrations` needs.
pub struct AccuracyArgs<'a> {
    /// The certificates a `wss://` bridge is trusted by.
    pub trust: &'a crate::client_stream::Trust,
    pub connect: &'a str,
    pub token: Option<&'a str>,
    pub calibrations: usize,
    pub truth: Joints,
    pub method: Method,
    pub samples: usize,
}

/// The figures of N runs.
#[derive(Clone, Copy, Debug, Default)]
struct Sums {
    runs: usize,
    z2: [f64; 3],
    e2: [f64; 3],
    s2: [f64; 3],
    worst: [f64; 3],
}

pub fn run(args: AccuracyArgs) -> anyhow::Result<ExitCode> {
    let token = args
        .token
        .context("--calibrations needs --token (printed by `headcal serve`)")?;
    let mut bridge = BridgeClient::connect(args.connect, Role::Control, Some(token), args.trust)
        .with_context(|| format!("connecting to {}", args.connect))?;
    if bridge.session.role != Role::Control {
        bail!("another client controls the robot behind {}", args.connect);
    }
    if bridge.session.zero != Joints::ZERO {
        bail!("the bridge has a zero applied: the truth given is in the raw frame");
    }
    let mut sums = Sums::default();
    for k in 0..args.calibrations {
        let report = client::calibrate(&mut bridge, args.method, args.samples, |_| {})
            .with_context(|| format!("calibration {}", k + 1))?;
        let (Some(found), Some(sigma)) = (report.offsets, report.sigma) else {
            bail!(
                "calibration {}: no estimate ({})",
                k + 1,
                report.verdict.reason()
            );
        };
        let err = found - args.truth;
        for i in 0..3 {
            let z = err.get(i) / sigma.get(i);
            sums.z2[i] += z * z;
            sums.e2[i] += err.get(i).powi(2);
            sums.s2[i] += sigma.get(i).powi(2);
            sums.worst[i] = sums.worst[i].max(z.abs());
        }
        sums.runs += 1;
    }
    bridge.close();
    let n = sums.runs.max(1) as f64;
    let rms_deg = |v: [f64; 3]| v.map(|x| (x / n).sqrt().to_degrees());
    let ratio = sums.z2.map(|z| (z / n).sqrt());
    let (e, s, w) = (rms_deg(sums.e2), rms_deg(sums.s2), sums.worst);
    // The standard error of an RMS of N standard normals: about RMS / sqrt(2N).
    let se = ratio.map(|r| r / (2.0 * n).sqrt());
    println!(
        "live accuracy: {} {} calibrations, {} samples/pose: RMS error {:.3}/{:.3}/{:.3} deg, RMS sigma {:.3}/{:.3}/{:.3} deg, RMS(error/sigma) {:.2}/{:.2}/{:.2} (± {:.2}/{:.2}/{:.2}), worst |error|/sigma {:.1}/{:.1}/{:.1}",
        sums.runs,
        args.method,
        args.samples,
        e[0],
        e[1],
        e[2],
        s[0],
        s[1],
        s[2],
        ratio[0],
        ratio[1],
        ratio[2],
        se[0],
        se[1],
        se[2],
        w[0],
        w[1],
        w[2]
    );
    Ok(if ratio.iter().all(|r| *r <= 1.2) {
        ExitCode::SUCCESS
    } else {
        ExitCode::from(4)
    })
}
