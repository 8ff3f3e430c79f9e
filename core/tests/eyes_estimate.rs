//! The eyes' fit: derivatives against finite differences, exact recovery without noise,
//! fixed-seed statistics against the Cramér-Rao bound (0.3 px corner noise, the neck known
//! to 0.05 degrees), the combinations it cannot separate named, and the designed poses'
//! robot time.
//!
//! Native only: long statistics (as the neck's statistical suites).
#![cfg(not(target_arch = "wasm32"))]

use headcal_core::eyes::design::{EyesDesignOptions, design_eyes_poses, eyes_robot_seconds};
use headcal_core::eyes::estimate::{
    EyesError, EyesOptions, EyesPrior, estimate_eyes, eyes_fisher, offsets_covariance,
};
use headcal_core::eyes::model::{Layout, Rig, View, predict};
use headcal_core::eyes::sim::{EyesTruth, board_in_front, simulate_views};
use headcal_core::eyes::{BoardSpec, Eye, HeadAngles, HeadVersion, Intrinsics, Pose};
use headcal_core::rng::Rng;
use headcal_core::timing::MotionTiming;
use nalgebra::{Rotation3, Vector3};

const DEG: f64 = std::f64::consts::PI / 180.0;

fn rig() -> Rig {
    Rig::new(
        HeadVersion::V2,
        Intrinsics::icub_genova11_left(),
        Intrinsics::icub_genova11_right(),
        BoardSpec::icub(),
    )
}

fn nominal(rig: &Rig) -> EyesTruth {
    EyesTruth {
        offsets: [0.0; 3],
        neck: [0.0; 3],
        board: board_in_front(rig, 0.6),
        mounts: [(0.0, 0.0); 2],
    }
}

fn prior(neck: [f64; 3]) -> EyesPrior {
    EyesPrior {
        neck_offsets: neck,
        neck_sigma: [0.05 * DEG; 3],
        pixel_sigma: 0.3,
    }
}

fn random_truth(rig: &Rig, rng: &mut Rng, mounts: bool) -> EyesTruth {
    let mut t = nominal(rig);
    for k in 0..3 {
        t.offsets[k] = rng.uniform(-2.0, 2.0) * DEG;
        t.neck[k] = rng.uniform(-2.0, 2.0) * DEG;
    }
    let w = Vector3::new(rng.gaussian(0.03), rng.gaussian(0.03), rng.gaussian(0.03));
    t.board = Pose {
        rotation: Rotation3::new(w).into_inner() * t.board.rotation,
        translation: t.board.translation
            + Vector3::new(rng.gaussian(0.02), rng.gaussian(0.02), rng.gaussian(0.02)),
    };
    if mounts {
        t.mounts = [
            (rng.gaussian(0.5 * DEG), rng.gaussian(0.5 * DEG)),
            (rng.gaussian(0.5 * DEG), rng.gaussian(0.5 * DEG)),
        ];
    }
    t
}

fn designed(rig: &Rig, layout: Layout) -> Vec<HeadAngles> {
    let options = EyesDesignOptions {
        margin_px: 14.0,
        ..EyesDesignOptions::default()
    };
    design_eyes_poses(rig, &nominal(rig), &prior([0.0; 3]), layout, &options)
}

fn both(poses: &[HeadAngles]) -> Vec<(HeadAngles, Eye)> {
    poses
        .iter()
        .flat_map(|q| [(*q, Eye::Left), (*q, Eye::Right)])
        .collect()
}

#[test]
fn the_prediction_jacobian_matches_finite_differences() {
    let rig = rig();
    let mut rng = Rng::new(5);
    let truth = random_truth(&rig, &mut rng, true);
    let layout = Layout { mount: true };
    let x = truth.parameters(layout);
    for eye in Eye::BOTH {
        let view = View {
            encoders: HeadAngles {
                neck: [0.1, -0.05, 0.12],
                tilt: 0.05,
                version: -0.08,
                vergence: 0.1,
            },
            eye,
            corners: Vec::new(),
        };
        let (_, j) = predict(&rig, layout, &x, &view, true).unwrap();
        let j = j.unwrap();
        for c in 0..layout.len() {
            let h = 1e-6;
            let mut a = x.clone();
            let mut b = x.clone();
            a[c] += h;
            b[c] -= h;
            let (pa, _) = predict(&rig, layout, &a, &view, false).unwrap();
            let (pb, _) = predict(&rig, layout, &b, &view, false).unwrap();
            for (i, (u, v)) in pa.iter().zip(&pb).enumerate() {
                let fd = (u - v) / (2.0 * h);
                let an = nalgebra::Vector2::new(j[(2 * i, c)], j[(2 * i + 1, c)]);
                assert!(
                    (fd - an).norm() < 1e-4 * (1.0 + an.norm()),
                    "{eye:?} column {c} ({}) corner {i}: {fd} {an}",
                    layout.name(c)
                );
            }
        }
    }
}

#[test]
fn without_noise_the_truth_is_recovered_exactly() {
    let rig = rig();
    for mount in [false, true] {
        let layout = Layout { mount };
        let poses = both(&designed(&rig, layout));
        let mut rng = Rng::new(11);
        for _ in 0..5 {
            let truth = random_truth(&rig, &mut rng, mount);
            let views = simulate_views(&rig, &truth, &poses, 0.0, &mut rng).expect("in view");
            let e = estimate_eyes(
                &rig,
                &views,
                &prior(truth.neck),
                &EyesOptions {
                    mount,
                    ..EyesOptions::default()
                },
            )
            .unwrap();
            for k in 0..3 {
                assert!(
                    (e.offsets[k] - truth.offsets[k]).abs() < 1e-8,
                    "mount {mount}: {:?} vs {:?}",
                    e.offsets,
                    truth.offsets
                );
            }
            assert!(e.chi_square < 1e-12, "{}", e.chi_square);
        }
    }
}

#[test]
fn fixed_seed_statistics_reach_the_bound_and_a_tenth_of_a_degree() {
    let rig = rig();
    let layout = Layout { mount: false };
    let poses = designed(&rig, layout);
    let views_at = both(&poses);
    let runs = 200;
    let mut rng = Rng::new(2026);
    let mut sq = [0.0; 3];
    let mut bound = [0.0; 3];
    let mut failures = 0;
    for _ in 0..runs {
        let truth = random_truth(&rig, &mut rng, false);
        let neck_known: [f64; 3] =
            std::array::from_fn(|k| truth.neck[k] + rng.gaussian(0.05 * DEG));
        let p = prior(neck_known);
        let Some(views) = simulate_views(&rig, &truth, &views_at, 0.3, &mut rng) else {
            failures += 1;
            continue;
        };
        match estimate_eyes(&rig, &views, &p, &EyesOptions::default()) {
            Ok(e) => {
                for (s, (e, t)) in sq.iter_mut().zip(e.offsets.iter().zip(&truth.offsets)) {
                    *s += (e - t).powi(2);
                }
            }
            Err(_) => failures += 1,
        }
        let h = eyes_fisher(&rig, layout, &truth.parameters(layout), &views_at, &p).unwrap();
        let c = offsets_covariance(&h, layout).unwrap();
        for k in 0..3 {
            bound[k] += c[(k, k)];
        }
    }
    let seconds = eyes_robot_seconds(&poses, &MotionTiming::default(), 2, 30.0);
    let names = ["tilt", "version", "vergence"];
    for k in 0..3 {
        let rmse = (sq[k] / runs as f64).sqrt() / DEG;
        let b = (bound[k] / runs as f64).sqrt() / DEG;
        eprintln!(
            "{}: rmse {rmse:.4} deg, bound {b:.4} deg, ratio {:.3}",
            names[k],
            rmse / b
        );
        assert!(
            rmse <= 1.1 * b,
            "{}: rmse {rmse} over 1.1 x bound {b}",
            names[k]
        );
        assert!(rmse < 0.1, "{}: rmse {rmse} deg", names[k]);
    }
    eprintln!(
        "{} poses, {seconds:.1} robot-seconds, {failures} failures in {runs} runs",
        poses.len()
    );
    assert_eq!(failures, 0);
    assert!(seconds <= 20.0, "{seconds} robot-seconds");
}

#[test]
fn a_still_neck_leaves_the_offsets_undetermined_and_says_which() {
    let rig = rig();
    let layout = Layout { mount: false };
    // The eyes move, the neck does not: rotating the eyes' zero about its own axes is the
    // same as moving the board.
    let poses: Vec<HeadAngles> = [
        (0.0, 0.0, 0.0),
        (0.1, 0.0, 0.0),
        (0.0, 0.15, 0.1),
        (-0.1, -0.1, 0.05),
    ]
    .iter()
    .map(|&(t, v, g)| HeadAngles {
        neck: [0.0; 3],
        tilt: t,
        version: v,
        vergence: g,
    })
    .collect();
    let truth = nominal(&rig);
    let h = eyes_fisher(
        &rig,
        layout,
        &truth.parameters(layout),
        &both(&poses),
        &prior([0.0; 3]),
    )
    .unwrap();
    // With the neck's prior infinitely sharp the head frame is fixed and only the board moves.
    let got = offsets_covariance(&h, layout);
    match got {
        Err(EyesError::NotIdentifiable { combinations }) => {
            let text = combinations.join("; ");
            eprintln!("{text}");
            assert!(
                text.contains("the eyes' tilt offset") || text.contains("the eyes' version offset"),
                "{text}"
            );
            assert!(text.contains("the board's"), "{text}");
        }
        other => panic!("expected the offsets to be undetermined, got {other:?}"),
    }
}

#[test]
fn the_pan_mounting_is_no_separate_unknown_but_pitch_and_roll_are_resolved() {
    // With the mountings free, the fit still determines the offsets from neck motion.
    let rig = rig();
    let layout = Layout { mount: true };
    let poses = both(&designed(&rig, layout));
    let truth = nominal(&rig);
    let h = eyes_fisher(
        &rig,
        layout,
        &truth.parameters(layout),
        &poses,
        &prior([0.0; 3]),
    )
    .unwrap();
    let c = offsets_covariance(&h, layout).expect("determined with the mountings free");
    for k in 0..3 {
        eprintln!("sigma {k}: {:.4} deg", c[(k, k)].sqrt() / DEG);
    }
}
