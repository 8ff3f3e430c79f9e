//! The board detector on frames the rasteriser renders (320×240, iCubGenova11's distortion,
//! anti-aliasing, blur and noise): found in at least 99% of frames with the whole board in
//! view at 0.4-0.8 m, never reported when it is not, and sub-pixel accurate against the
//! projection model.
//!
//! Native only: long statistics (as the neck's statistical suites).
#![cfg(not(target_arch = "wasm32"))]

use headcal_core::eyes::Pose;
use headcal_core::eyes::detect::{DetectOptions, detect_board};
use headcal_core::eyes::render::{
    RayMap, RenderOptions, board_in_view, project_corners, render_board,
};
use headcal_core::eyes::{BoardSpec, Intrinsics};
use headcal_core::rng::Rng;
use nalgebra::{Rotation3, Vector3};

/// A board pose in the camera frame: facing the camera within ±`tilt` rad, rolled within
/// ±0.35 rad, its centre on the ray of a pixel drawn from `pixel_box`, `depth` m away.
fn pose(
    rng: &mut Rng,
    cam: &Intrinsics,
    spec: &BoardSpec,
    depth: f64,
    tilt: f64,
    pixel_box: (f64, f64, f64, f64),
) -> Pose {
    let r = Rotation3::from_euler_angles(
        rng.uniform(-tilt, tilt),
        rng.uniform(-tilt, tilt),
        rng.uniform(-0.35, 0.35),
    )
    .into_inner();
    let (u0, u1, v0, v1) = pixel_box;
    let n = cam
        .unproject(rng.uniform(u0, u1), rng.uniform(v0, v1))
        .unwrap();
    let target = Vector3::new(n.x, n.y, 1.0) * depth;
    let centre = Vector3::new(
        (spec.inner_x - 1) as f64 * spec.square / 2.0,
        (spec.inner_y - 1) as f64 * spec.square / 2.0,
        0.0,
    );
    Pose {
        rotation: r,
        translation: target - r * centre,
    }
}

struct Setup {
    cam: Intrinsics,
    rays: RayMap,
    spec: BoardSpec,
    render: RenderOptions,
}

fn setup() -> Setup {
    let cam = Intrinsics::icub_genova11_left();
    let render = RenderOptions::default();
    Setup {
        rays: RayMap::new(&cam, render.supersample),
        cam,
        spec: BoardSpec::icub(),
        render,
    }
}

#[test]
fn the_board_is_found_in_99_percent_of_frames_with_it_in_view_and_sub_pixel_accurate() {
    let s = setup();
    let mut rng = Rng::new(21);
    let (mut frames, mut found, mut tries) = (0usize, 0usize, 0usize);
    let mut sq = 0.0;
    let mut n = 0usize;
    let mut worst: f64 = 0.0;
    let mut failures = Vec::new();
    while frames < 300 {
        tries += 1;
        assert!(
            tries < 20_000,
            "could not draw frames with the board in view"
        );
        let depth = rng.uniform(0.4, 0.8);
        let board = pose(
            &mut rng,
            &s.cam,
            &s.spec,
            depth,
            0.5,
            (60.0, 260.0, 50.0, 190.0),
        );
        if !board_in_view(&s.cam, &s.spec, &board, &s.render, 2.0) {
            continue;
        }
        frames += 1;
        let img = render_board(&s.rays, &s.spec, &board, &s.render, &mut rng);
        match detect_board(&img, &s.spec, &DetectOptions::default()) {
            Ok(d) => {
                found += 1;
                let truth = project_corners(&s.cam, &s.spec, &board);
                for (c, t) in d.corners.iter().zip(&truth) {
                    let e = (c - t.unwrap()).norm();
                    sq += e * e;
                    n += 1;
                    worst = worst.max(e);
                }
            }
            Err(e) => failures.push(format!("depth {depth:.2}: {e}")),
        }
    }
    let rms = (sq / n as f64).sqrt();
    eprintln!(
        "found in {found}/{frames} frames with the board in view; corner error rms {rms:.3} px, max {worst:.3} px; failures: {failures:?}"
    );
    assert!(found * 100 >= frames * 99, "found in {found} of {frames}");
    assert!(rms < 0.15, "rms corner error {rms} px");
    assert!(worst < 1.0, "worst corner error {worst} px");
}

#[test]
fn no_board_is_reported_when_it_is_not_wholly_in_view() {
    let s = setup();
    let mut rng = Rng::new(7);
    let (mut frames, mut tries, mut partly) = (0usize, 0usize, 0usize);
    while frames < 200 {
        tries += 1;
        assert!(tries < 20_000);
        let depth = rng.uniform(0.4, 0.8);
        // Centres near or beyond the image's edges.
        let board = pose(
            &mut rng,
            &s.cam,
            &s.spec,
            depth,
            0.5,
            (-80.0, 400.0, -60.0, 300.0),
        );
        let corners = project_corners(&s.cam, &s.spec, &board);
        let outside = corners
            .iter()
            .filter(|c| !c.is_some_and(|c| s.cam.contains(&c, 0.0)))
            .count();
        if outside == 0 {
            continue;
        }
        if outside < corners.len() {
            partly += 1;
        }
        frames += 1;
        let img = render_board(&s.rays, &s.spec, &board, &s.render, &mut rng);
        let got = detect_board(&img, &s.spec, &DetectOptions::default());
        assert!(
            got.is_err(),
            "a board with {outside} corners outside was reported"
        );
    }
    eprintln!("200 frames with 1-48 corners out of view ({partly} partly in view): none reported");
    assert!(
        partly >= 80,
        "only {partly} frames had the board partly in view"
    );
}

#[test]
fn nothing_is_reported_on_noise_or_a_blank_wall() {
    let s = setup();
    let mut rng = Rng::new(3);
    // The board far behind the camera: the frame shows only the background.
    let away = Pose {
        rotation: nalgebra::Matrix3::identity(),
        translation: Vector3::new(0.0, 0.0, -1.0),
    };
    for _ in 0..20 {
        let img = render_board(&s.rays, &s.spec, &away, &s.render, &mut rng);
        assert!(detect_board(&img, &s.spec, &DetectOptions::default()).is_err());
    }
    let mut noise = RenderOptions {
        noise_sigma: 0.25,
        ..s.render
    };
    noise.blur_sigma = 0.0;
    for _ in 0..20 {
        let img = render_board(&s.rays, &s.spec, &away, &noise, &mut rng);
        assert!(detect_board(&img, &s.spec, &DetectOptions::default()).is_err());
    }
}

#[test]
fn a_frontal_board_is_labelled_as_the_board_numbers_its_corners() {
    let s = setup();
    let mut rng = Rng::new(1);
    let board = Pose {
        rotation: nalgebra::Matrix3::identity(),
        translation: Vector3::new(-0.0875, -0.0625, 0.5),
    };
    let img = render_board(&s.rays, &s.spec, &board, &s.render, &mut rng);
    let d = detect_board(&img, &s.spec, &DetectOptions::default()).unwrap();
    let truth = project_corners(&s.cam, &s.spec, &board);
    for (k, (c, t)) in d.corners.iter().zip(&truth).enumerate() {
        assert!(
            (c - t.unwrap()).norm() < 0.3,
            "corner {k}: {c} vs {}",
            t.unwrap()
        );
    }
}
