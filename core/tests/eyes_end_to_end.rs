//! The eyes' pipeline end to end on rendered frames (iCub head v2, iCubGenova11's cameras
//! and distortion, the 8×6 board of 25 mm at about 0.6 m, 320×240, blur and sensor noise):
//! the rasteriser's images, the detector's corners, the self-weighted fit. Fixed seed; the
//! test fails when the pipeline loses accuracy: a frame lost, the detector's noise grown,
//! or an offset's error beyond its Cramér-Rao bound at that noise.
//!
//! Native only (renders 16 frames of 1.2 M rays per run).
#![cfg(not(target_arch = "wasm32"))]

use headcal_core::eyes::detect::DetectOptions;
use headcal_core::eyes::end_to_end::{EyesCameras, eyes_run_end_to_end};
use headcal_core::eyes::experiment::{EyesExperimentConfig, eyes_setup, summarise};
use headcal_core::eyes::render::RenderOptions;

const DEG: f64 = std::f64::consts::PI / 180.0;

#[test]
fn rendered_frames_through_the_detector_give_the_offsets_within_their_bound() {
    let runs: u64 = std::env::var("EYES_E2E_RUNS")
        .ok()
        .and_then(|v| v.parse().ok())
        .unwrap_or(4);
    let config = EyesExperimentConfig {
        seed: 7,
        ..EyesExperimentConfig::default()
    };
    let setup = eyes_setup(&config);
    let cameras = EyesCameras::new(&setup.rig, RenderOptions::default());
    let out: Vec<_> = (0..runs)
        .map(|i| eyes_run_end_to_end(&setup, &config, &cameras, &DetectOptions::default(), i))
        .collect();
    let frames: usize = out.iter().map(|r| r.frames).sum();
    let found: usize = out.iter().map(|r| r.found).sum();
    let sq: f64 = out.iter().map(|r| r.corner_sq).sum();
    let n: usize = out.iter().map(|r| r.corner_n).sum();
    let detector = (sq / n as f64).sqrt();
    let s = summarise(&out.iter().map(|r| r.run).collect::<Vec<_>>());
    let z: Vec<[f64; 3]> = out
        .iter()
        .filter_map(|r| Some((r.run.error?, r.sigma?)))
        .map(|(e, s)| std::array::from_fn(|k| e[k] / s[k]))
        .collect();
    let zmax = z.iter().flatten().fold(0.0f64, |m, v| m.max(v.abs()));
    eprintln!(
        "{runs} runs, frames found {found}/{frames}, detector noise {detector:.3} px/coord, failures {}",
        s.failures
    );
    for (k, name) in ["tilt", "version", "vergence"].iter().enumerate() {
        eprintln!(
            "{name}: rmse {:.4} deg, bound {:.4} deg, ratio {:.3}, max {:.4} deg",
            s.rmse[k] / DEG,
            s.bound[k] / DEG,
            s.rmse[k] / s.bound[k],
            s.max_error[k] / DEG
        );
    }
    eprintln!("largest |error| / reported sigma: {zmax:.2}");
    assert_eq!(found, frames, "a frame with the board in view was lost");
    assert_eq!(s.failures, 0);
    assert!(detector < 0.2, "the detector's noise grew: {detector} px");
    for k in 0..3 {
        assert!(
            s.rmse[k] < 0.1 * DEG,
            "offset {k}: rmse {} deg",
            s.rmse[k] / DEG
        );
        assert!(
            s.rmse[k] < 2.0 * s.bound[k],
            "offset {k}: rmse {} beyond twice its bound {}",
            s.rmse[k] / DEG,
            s.bound[k] / DEG
        );
    }
    assert!(zmax < 4.0, "an error at {zmax} reported sigmas");
}
