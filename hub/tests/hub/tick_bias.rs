//! The encoder tick's share of the live error (issue 13 point 9's first suspect): the
//! simulated encoders read the joints rounded to the iCub's 0.087° tick, the estimator takes
//! them as exact, and the designed method's poses come from a fixed grid over the limits, so
//! the rounding is the same whatever the noise: a bias, not a spread. With the IMU's noise
//! switched off in the simulator (the method still assumes the paper's), what is left of the
//! error is that bias (and anything the settling leaves); it stays a small fraction of the
//! stated sigma, so the sigma needs no quantisation term at 10 samples per pose (an RMS
//! bias/sigma of b inflates RMS(error/sigma) to about sqrt(1 + b²)).

use crate::pair::calibrate::calibrate_with;
use crate::pair::{Pair, icub_sim};
use crate::urdf_accuracy::UrdfHeadSim;
use headcal_core::protocol::ServerMessage;
use headcal_core::{Method, MethodConfig, NoiseModel, SimConfig};

/// Largest RMS(bias/sigma) per joint accepted: it inflates RMS(error/sigma) by at most 3%.
const MAX_BIAS: f64 = 0.25;

/// An IMU with (next to) no noise: only the encoder tick and the settling are left.
fn quiet(sim: SimConfig) -> SimConfig {
    SimConfig {
        noise: NoiseModel {
            orientation_variance: 1e-14,
            accel_std: 1e-7,
            gravity: 9.81,
        },
        ..sim
    }
}

/// RMS over `runs` of each joint's error divided by its stated sigma.
fn bias_over_sigma(runs: usize, mut make: impl FnMut(u64) -> Pair) -> [f64; 3] {
    let mut b2 = [0.0; 3];
    for k in 0..runs {
        let mut p = make(k as u64);
        let ServerMessage::Hello { robot, .. } = p.join(1, true) else {
            panic!("hello")
        };
        // The fixed-K design this bound is about (10 samples per pose, 10 moves), not the
        // default run's time-optimal one, whose long runs shrink the noise's share of the
        // sigma and leave the tick's (which its sigma counts).
        let config = MethodConfig {
            time_optimal: false,
            time_budget_s: None,
            max_moves: 10,
            target_sigma: MethodConfig::default().target_sigma,
            ..MethodConfig::for_robot(&robot, 10)
        };
        let report = calibrate_with(&mut p, 1, Method::Designed, config);
        let truth = p.robot.head().true_offsets();
        let (Some(found), Some(sigma)) = (report.offsets, report.sigma) else {
            panic!("run {k}: no estimate: {:?}", report.verdict)
        };
        let err = found - truth;
        for (i, b) in b2.iter_mut().enumerate() {
            *b += (err.get(i) / sigma.get(i)).powi(2);
        }
    }
    b2.map(|b| (b / runs as f64).sqrt())
}

fn check(what: &str, b: [f64; 3]) {
    println!(
        "tick-bias ({what}): RMS(bias/sigma) {:.3}/{:.3}/{:.3}",
        b[0], b[1], b[2]
    );
    for (i, v) in b.iter().enumerate() {
        assert!(
            *v < MAX_BIAS,
            "{what}, joint {i}: the encoder tick biases the estimate by {v:.2} sigma (RMS)"
        );
    }
}

#[test]
fn the_encoder_tick_biases_designed_estimates_by_a_small_fraction_of_their_sigma() {
    let builtin = bias_over_sigma(50, |k| {
        let (sim, description, timing) = icub_sim(9000 + k);
        Pair::with(
            Pair::default_config(),
            description,
            headcal_core::TimedHead::new(quiet(sim), timing),
        )
    });
    check("the paper's head", builtin);
    if let Some(head) = UrdfHeadSim::new("iCubGenova04") {
        let urdf = bias_over_sigma(50, |k| head.pair(quiet(head.sim(9000 + k))));
        check("iCubGenova04", urdf);
    }
}
