//! `headcal bench --calibrations N`: live estimates against what they claim. Runs N
//! calibrations through a running bridge (over the protocol, as `headcal calibrate
//! --connect` does) and compares each estimate's error with the sigma it reports, the
//! truth being the simulated head's (`headcal serve --robot sim --sim-offsets ...`, or the
//! `sim truth` line it prints). Issue 13, point 9: RMS(error/sigma) must be at most 1.2 on
//! every joint.

use crate::client::{self, BridgeClient};
use anyhow::{Context, bail};
use headcal_core::experiment::SigmaCheck;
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
    let mut sums = SigmaCheck::default();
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
        sums.add(err, sigma);
    }
    bridge.close();
    let ratio = sums.ratio();
    println!(
        "live accuracy: {} {} calibrations, {} samples/pose: {sums}",
        sums.runs(),
        args.method,
        args.samples,
    );
    Ok(if ratio.iter().all(|r| *r <= 1.2) {
        ExitCode::SUCCESS
    } else {
        ExitCode::from(4)
    })
}
