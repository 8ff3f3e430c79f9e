use super::*;
use crate::rng::Rng;
use crate::{ImuKind, ImuReading, JointLimits, Joints, NoiseModel, SimConfig, SimulatedHead};
#[cfg(target_arch = "wasm32")]
use wasm_bindgen_test::wasm_bindgen_test as test;

const SPEED: f64 = 0.1745; // 10 °/s, the iCub calibrators' speed

fn config(seed: u64, noise: NoiseModel) -> SimConfig {
    let mut rng = Rng::new(seed);
    SimConfig {
        offsets: Joints::from_array(std::array::from_fn(|_| rng.uniform(-0.15, 0.15))),
        psi: rng.uniform(-3.0, 3.0),
        imu: ImuKind::Accelerometer,
        noise,
        encoder_resolution: ENCODER_TICK,
        limits: JointLimits::symmetric(Joints::splat(0.4)),
        seed,
        ..SimConfig::default()
    }
}

fn norm(a: [f64; 3], b: [f64; 3]) -> f64 {
    (0..3).map(|k| (a[k] - b[k]).powi(2)).sum::<f64>().sqrt()
}

/// Moves to `target` and returns the time of "done".
fn move_to(h: &mut ServoHead, target: Joints) -> f64 {
    h.start_move(target, Joints::splat(SPEED)).unwrap();
    let done = h.done_at();
    h.advance(done).unwrap();
    done
}

#[test]
fn at_rest_and_settled_the_accelerometer_reads_g_up_to_noise() {
    let noise = crate::presets::ImuPreset::Bno055.spec().noise;
    for seed in 0..4 {
        let mut c = config(seed, noise);
        c.sources = crate::presets::ImuPreset::Bno055
            .spec()
            .spreads
            .draw(&mut Rng::new(seed + 100));
        let mut rng = Rng::new(seed + 7);
        let mut h = ServoHead::new(c.clone(), ServoPreset::Soft.params(), 100.0);
        let target = Joints::from_array(std::array::from_fn(|_| rng.uniform(-0.35, 0.35)));
        let done = move_to(&mut h, target);
        // Settled: well past the creep (20 time constants).
        h.advance(done + 30.0).unwrap();
        h.take_imu();
        h.take_gyro();
        h.advance(done + 34.0).unwrap();
        let imu = h.take_imu();
        let gyro = h.take_gyro();
        let n = imu.len() as f64;
        // What the kinematic head reads at rest at the same true displacement.
        let mut kin = SimulatedHead::new(c.clone());
        kin.set_encoders(h.displacement());
        let ImuReading::SpecificForce { force: want } = kin.ideal_reading() else {
            unreachable!()
        };
        let mut mean = [0.0; 3];
        let mut sq = [0.0; 3];
        for (_, o) in &imu {
            let ImuReading::SpecificForce { force } = o.imu else {
                unreachable!()
            };
            for k in 0..3 {
                mean[k] += force[k] / n;
                sq[k] += (force[k] - want[k]).powi(2) / n;
            }
        }
        let sd = noise.accel_std;
        for k in 0..3 {
            // The mean within 4.5 sigma of the mean; the spread within 4.5 sigma of its own
            // (relative sd of a sample sd: 1/sqrt(2n)).
            assert!(
                (mean[k] - want[k]).abs() < 4.5 * sd / n.sqrt(),
                "seed {seed} axis {k}: {} vs {}",
                mean[k],
                want[k]
            );
            let rel = sq[k].sqrt() / sd - 1.0;
            assert!(
                rel.abs() < 4.5 / (2.0 * n).sqrt(),
                "seed {seed}: spread {rel}"
            );
        }
        let gsd = h.params().gyro_std;
        for k in 0..3 {
            let m: f64 = gyro.iter().map(|g| g.1[k]).sum::<f64>() / n;
            assert!(m.abs() < 4.5 * gsd / n.sqrt(), "gyro axis {k}: {m}");
        }
        // The encoders read the settled displacement to the tick.
        let e = imu.last().unwrap().1.encoders;
        assert!((e - h.displacement()).max_abs() <= ENCODER_TICK / 2.0 + 1e-12);
    }
}

/// The static sag just after "done" (the deflection averaged over one servo period) and what
/// is left of it 4 s later, on the joint that sags most.
fn sag_and_creep(h: &mut ServoHead, target: Joints) -> (f64, f64) {
    let done = move_to(h, target);
    let period = 1.0 / h.params().natural_hz;
    let mut mean = Joints::ZERO;
    for k in 1..=50 {
        h.advance(done + period * k as f64 / 50.0).unwrap();
        mean = mean + (h.displacement() - target) * (1.0 / 50.0);
    }
    h.advance(done + 4.0).unwrap();
    let left = (h.displacement() - target).max_abs();
    (mean.max_abs(), left)
}

#[test]
fn the_sag_at_done_is_in_each_presets_range_and_creeps_back_over_4_s() {
    for preset in ServoPreset::ALL {
        let (lo, hi) = match preset {
            ServoPreset::Stiff => (0.0, 0.06),
            ServoPreset::Soft => (0.4, 1.0),
        };
        for seed in 0..3 {
            let mut h = ServoHead::new(config(seed, NoiseModel::none()), preset.params(), 100.0);
            let mut rng = Rng::new(seed + 50);
            for step_deg in [1.0, 3.0, 15.0] {
                let d = Joints::from_array(std::array::from_fn(|_| rng.uniform(-1.0, 1.0)));
                let d = d * (f64::to_radians(step_deg) / d.max_abs());
                let target = h.config().limits.clamp(h.reference() + d);
                let (sag, left) = sag_and_creep(&mut h, target);
                let sag = sag.to_degrees();
                assert!(
                    (lo..=hi).contains(&sag),
                    "{preset} seed {seed} {step_deg}°: sag {sag:.3}°"
                );
                assert!(
                    left.to_degrees() < 0.1 * hi,
                    "{preset}: {:.3}° left 4 s after done",
                    left.to_degrees()
                );
            }
        }
    }
}

#[test]
fn the_soft_head_still_rings_03_s_after_a_short_move_and_the_stiff_does_not() {
    for preset in ServoPreset::ALL {
        for deg in [1.0f64, 2.0, 3.0] {
            let mut h = ServoHead::new(config(3, NoiseModel::none()), preset.params(), 100.0);
            h.advance(0.5).unwrap();
            let target = h.reference() + Joints::new(deg.to_radians(), 0.0, 0.0);
            let mut rest = h.clone();
            rest.start_move(target, Joints::splat(SPEED)).unwrap();
            rest.advance(40.0).unwrap();
            let rest = rest.ideal_force();
            let done = move_to(&mut h, target);
            // The accelerometer's largest deviation from its rest value 0.25-0.35 s after.
            let mut peak = 0.0f64;
            for k in 0..=100 {
                h.advance(done + 0.25 + 0.001 * k as f64).unwrap();
                peak = peak.max(norm(h.ideal_force(), rest));
            }
            match preset {
                ServoPreset::Soft => {
                    assert!((0.5..=1.2).contains(&peak), "soft {deg}°: {peak:.3} m/s²")
                }
                ServoPreset::Stiff => assert!(peak < 0.05, "stiff {deg}°: {peak:.3} m/s²"),
            }
        }
    }
}

#[test]
fn the_integration_is_stable_and_converges_with_the_step() {
    let run = |step_s: f64| {
        let params = ServoParams {
            step_s,
            ..ServoPreset::Soft.params()
        };
        let mut h = ServoHead::new(config(9, NoiseModel::none()), params, 100.0);
        for target in [
            Joints::new(0.3, -0.2, 0.1),
            Joints::new(0.31, -0.2, 0.1),
            Joints::new(-0.35, 0.1, -0.3),
        ] {
            let done = move_to(&mut h, target);
            h.advance(done + 0.137).unwrap();
        }
        let x = h.displacement();
        h.advance(h.now() + 60.0).unwrap();
        (x, h.displacement(), h.rates(), h.ideal_force())
    };
    let (fine, ..) = run(0.00025);
    let (x, settled, rates, force) = run(0.001);
    // RK4: a step 4 times smaller changes the trajectory by far less than a tick (1.5e-3).
    assert!((x - fine).max_abs() < 1e-5, "{}", (x - fine).max_abs());
    // A long hold comes to rest (no growth, no drift): at the target, still, reading g.
    assert!(settled.is_finite() && rates.max_abs() < 1e-9, "{rates}");
    assert!((settled - Joints::new(-0.35, 0.1, -0.3)).max_abs() < 1e-6);
    let g = force.iter().map(|f| f * f).sum::<f64>().sqrt();
    assert!((g - 9.81).abs() < 1e-9, "{g}");
    // A coarse step (10 ms, a 25th of the soft servo's period) is still stable.
    let (_, coarse, coarse_rates, _) = run(0.01);
    assert!(coarse.is_finite() && coarse_rates.max_abs() < 1e-6);
}

#[test]
fn done_is_the_references_end_whatever_the_head_does() {
    let mut h = ServoHead::new(
        config(4, NoiseModel::none()),
        ServoPreset::Soft.params(),
        100.0,
    );
    h.start_move(Joints::new(0.2, 0.0, 0.0), Joints::splat(SPEED))
        .unwrap();
    assert!(h.is_moving());
    let done = h.done_at();
    assert!((done - 0.2 / SPEED).abs() < 1e-12);
    h.advance(done).unwrap();
    assert!(!h.is_moving());
    // Done, yet the head is off its target and still moving.
    assert!((h.displacement() - Joints::new(0.2, 0.0, 0.0)).max_abs() > 0.3f64.to_radians());
    assert!(h.rates().max_abs() > 1e-3 || h.take_gyro().iter().any(|g| g.1[1].abs() > 1e-3));
}
