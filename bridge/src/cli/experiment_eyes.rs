//! `headcal experiment eyes`: the eyes' offsets from simulated views of the iCub's 8×6,
//! 25 mm board (iCub head v2 chain from iKin, iCubGenova11's cameras), the neck known to its
//! sigma, against the Cramér-Rao bound.

use super::experiment::{jobs, parallel};
use headcal_core::eyes::detect::DetectOptions;
use headcal_core::eyes::end_to_end::{EndToEndRun, EyesCameras, eyes_run_end_to_end};
use headcal_core::eyes::experiment::{
    EyesExperimentConfig, EyesSummary, eyes_run, eyes_setup, summarise,
};
use headcal_core::eyes::render::RenderOptions;
use std::process::ExitCode;
use std::time::Instant;

const DEG: f64 = std::f64::consts::PI / 180.0;

#[derive(Debug, clap::Args)]
pub struct EyesArgs {
    /// Simulated heads.
    #[arg(long, default_value_t = 500, value_parser = super::positive)]
    pub runs: usize,
    #[arg(long, default_value_t = 1)]
    pub seed: u64,
    /// Corner noise (pixels per coordinate).
    #[arg(long, default_value_t = 0.3)]
    pub pixel_sigma: f64,
    /// The neck calibration's 1-sigma per joint (degrees).
    #[arg(long, default_value_t = 0.05)]
    pub neck_sigma_deg: f64,
    /// Estimate each camera's mounting (pitch, roll) too.
    #[arg(long)]
    pub mount: bool,
    /// Poses to design.
    #[arg(long, default_value_t = 8, value_parser = super::positive)]
    pub poses: usize,
    /// The target every offset's RMSE must meet (degrees): the exit code says whether it did.
    #[arg(long, default_value_t = 0.1)]
    pub target_deg: f64,
    #[arg(long, value_parser = super::positive)]
    pub jobs: Option<usize>,
    /// One JSON object on stdout instead of the table.
    #[arg(long)]
    pub json: bool,
    /// Render every image (CPU rasteriser: anti-aliasing, blur, sensor noise, the iCub's
    /// distortion), find the corners with the detector and estimate from them; the bound is
    /// at the detector's measured noise (`--pixel-sigma` only starts the self-weighted fit).
    #[arg(long)]
    pub end_to_end: bool,
}

pub fn run(a: EyesArgs) -> anyhow::Result<ExitCode> {
    let ok = |v: f64| v.is_finite() && v > 0.0;
    if !ok(a.pixel_sigma) || !ok(a.neck_sigma_deg) || !ok(a.target_deg) {
        anyhow::bail!("--pixel-sigma, --neck-sigma-deg and --target-deg must be positive");
    }
    let config = EyesExperimentConfig {
        seed: a.seed,
        pixel_sigma: a.pixel_sigma,
        neck_sigma: a.neck_sigma_deg * DEG,
        mount: a.mount,
        poses: a.poses,
        ..EyesExperimentConfig::default()
    };
    let started = Instant::now();
    let setup = eyes_setup(&config);
    let (runs, frames) = if a.end_to_end {
        let cameras = EyesCameras::new(&setup.rig, RenderOptions::default());
        let detect = DetectOptions::default();
        let e2e = parallel((0..a.runs as u64).collect(), jobs(a.jobs), |i| {
            eyes_run_end_to_end(&setup, &config, &cameras, &detect, i)
        });
        let frames = Frames::of(&e2e);
        (e2e.iter().map(|r| r.run).collect(), Some(frames))
    } else {
        let runs = parallel((0..a.runs as u64).collect(), jobs(a.jobs), |i| {
            eyes_run(&setup, &config, i)
        });
        (runs, None)
    };
    let s = summarise(&runs);
    let wall = started.elapsed().as_secs_f64();
    let met = s.failures == 0
        && (0..3).all(|k| s.rmse[k] / DEG <= a.target_deg && s.rmse[k] <= 1.1 * s.bound[k]);
    if a.json {
        let mut v = json(&a, &s, setup.poses.len(), setup.robot_seconds, met);
        if let Some(f) = &frames {
            v["end_to_end"] = f.json();
        }
        println!("{v}");
    } else {
        print_table(&a, &s, setup.poses.len(), setup.robot_seconds, wall, met);
        if let Some(f) = &frames {
            f.print();
        }
    }
    Ok(if met {
        ExitCode::SUCCESS
    } else {
        ExitCode::FAILURE
    })
}

const NAMES: [&str; 3] = ["tilt", "version", "vergence"];

/// What the end-to-end runs add up to beyond the offsets: frames, the detector's noise, the
/// fit's own noise and the errors in units of the sigma the fit reported.
struct Frames {
    frames: usize,
    found: usize,
    detector_sigma: f64,
    fitted_sigma: f64,
    max_z: f64,
    within_3: f64,
}

impl Frames {
    fn of(runs: &[EndToEndRun]) -> Self {
        let sq: f64 = runs.iter().map(|r| r.corner_sq).sum();
        let n: usize = runs.iter().map(|r| r.corner_n).sum();
        let fitted: Vec<f64> = runs
            .iter()
            .map(|r| r.fitted_sigma)
            .filter(|s| s.is_finite())
            .collect();
        let z: Vec<f64> = runs
            .iter()
            .filter_map(|r| Some((r.run.error?, r.sigma?)))
            .flat_map(|(e, s)| (0..3).map(move |k| (e[k] / s[k]).abs()))
            .collect();
        Frames {
            frames: runs.iter().map(|r| r.frames).sum(),
            found: runs.iter().map(|r| r.found).sum(),
            detector_sigma: (sq / n.max(1) as f64).sqrt(),
            fitted_sigma: (fitted.iter().map(|s| s * s).sum::<f64>() / fitted.len().max(1) as f64)
                .sqrt(),
            max_z: z.iter().copied().fold(0.0, f64::max),
            within_3: z.iter().filter(|v| **v <= 3.0).count() as f64 / z.len().max(1) as f64,
        }
    }

    fn json(&self) -> serde_json::Value {
        serde_json::json!({
            "frames": self.frames,
            "found": self.found,
            "detector_sigma_px": self.detector_sigma,
            "fitted_sigma_px": self.fitted_sigma,
            "max_error_over_sigma": self.max_z,
            "within_3_sigma": self.within_3,
        })
    }

    fn print(&self) {
        println!(
            "end to end: board found in {}/{} rendered frames; detector noise {:.3} px per coordinate against the projection model (the fit's residuals say {:.3}); errors within 3 reported sigmas {:.1}%, largest {:.2} sigmas",
            self.found,
            self.frames,
            self.detector_sigma,
            self.fitted_sigma,
            100.0 * self.within_3,
            self.max_z
        );
    }
}

fn json(a: &EyesArgs, s: &EyesSummary, poses: usize, seconds: f64, met: bool) -> serde_json::Value {
    let per: Vec<serde_json::Value> = (0..3)
        .map(|k| {
            serde_json::json!({
                "offset": NAMES[k],
                "rmse_deg": s.rmse[k] / DEG,
                "bound_deg": s.bound[k] / DEG,
                "ratio": s.rmse[k] / s.bound[k],
                "max_error_deg": s.max_error[k] / DEG,
            })
        })
        .collect();
    serde_json::json!({
        "runs": s.runs,
        "seed": a.seed,
        "failures": s.failures,
        "pixel_sigma": a.pixel_sigma,
        "end_to_end_rendered": a.end_to_end,
        "neck_sigma_deg": a.neck_sigma_deg,
        "mount": a.mount,
        "poses": poses,
        "robot_seconds": seconds,
        "target_deg": a.target_deg,
        "met": met,
        "offsets": per,
    })
}

fn print_table(a: &EyesArgs, s: &EyesSummary, poses: usize, seconds: f64, wall: f64, met: bool) {
    println!(
        "eyes: {} runs (seed {}), {}, neck known to {} deg{}; iCub head v2 (iKin), iCubGenova11's cameras, 8x6 board of 25 mm at about 0.6 m",
        s.runs,
        a.seed,
        if a.end_to_end {
            "rendered 320x240 frames through the corner detector".to_string()
        } else {
            format!("{} px corner noise", a.pixel_sigma)
        },
        a.neck_sigma_deg,
        if a.mount {
            ", camera mountings estimated"
        } else {
            ""
        }
    );
    println!(
        "{poses} designed poses (both eyes at each), {seconds:.1} robot-seconds; {} failures; {wall:.1} s wall",
        s.failures
    );
    println!(
        "{:<9} {:>10} {:>10} {:>7} {:>10}",
        "offset", "rmse deg", "bound deg", "ratio", "max deg"
    );
    for (k, name) in NAMES.iter().enumerate() {
        println!(
            "{:<9} {:>10.4} {:>10.4} {:>7.3} {:>10.4}",
            name,
            s.rmse[k] / DEG,
            s.bound[k] / DEG,
            s.rmse[k] / s.bound[k],
            s.max_error[k] / DEG
        );
    }
    println!(
        "target: every rmse <= {} deg and <= 1.1 x its bound, 0 failures: {}",
        a.target_deg,
        if met { "met" } else { "NOT met" }
    );
}
