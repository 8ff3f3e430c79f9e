//! The facts as lines for a person: each value, then `(file:line)` where it is written.

use super::{IcubFacts, MotorKind};

fn nums(v: &[f64]) -> String {
    v.iter()
        .map(|x| format!("{x}"))
        .collect::<Vec<_>>()
        .join(" ")
}

pub(super) fn lines(f: &IcubFacts, names: &[String; 3]) -> Vec<String> {
    let mut out = vec![format!(
        "robot {} ({}), folder {}",
        f.robot.value,
        f.robot.at,
        f.root.display()
    )];
    match &f.portprefix {
        Some(p) => out.push(format!("portprefix {} ({})", p.value, p.at)),
        None => out.push(format!("portprefix: none in {}", f.main.display())),
    }
    if let Some((v, at)) = &f.head_version {
        out.push(format!("head_version {v} ({at})"));
    }
    let imu = &f.imu;
    out.push(format!(
        "IMU device {} ({}) -> preset {}",
        imu.device.value,
        imu.device.at,
        imu.preset.name()
    ));
    if let Some(s) = &imu.sensor {
        out.push(format!("IMU sensor {} ({})", s.value, s.at));
    }
    match &imu.period_ms {
        Some(p) => out.push(format!(
            "IMU acquisitionRate {} ms -> {:.1} Hz ({})",
            p.value,
            1000.0 / p.value,
            p.at
        )),
        None => out.push(format!(
            "IMU rate: the preset's {:.0} Hz (the device's file gives none)",
            imu.preset.spec().rate_hz
        )),
    }
    out.push(format!(
        "IMU port {} ({}) -> stream {}",
        imu.port.value,
        imu.port.at,
        f.imu_stream()
    ));
    let m = &f.motor;
    out.push(format!(
        "head port {} ({}) -> YARP robot prefix {}",
        m.port.value,
        m.port.at,
        f.yarp_robot()
    ));
    for b in &m.boards {
        out.push(format!("head board {} ({})", b.value, b.at));
    }
    out.push(format!(
        "motor control: {}",
        match m.kind {
            MotorKind::Eth => "Ethernet (embObjMotionControl): the zero is calibrationDelta",
            MotorKind::Can => "CAN (canmotioncontrol): the zero is the board's Zeros",
        }
    ));
    for (i, j) in m.joints.iter().enumerate() {
        let limits = j.limits.as_ref().map_or(String::new(), |l| {
            format!(", limits [{}, {}] deg ({})", l.value[0], l.value[1], l.at)
        });
        out.push(format!(
            "head joint {i}: {} (board {} joint {}; {}){limits}",
            j.name.as_deref().unwrap_or("unnamed"),
            j.device,
            j.local,
            j.at
        ));
    }
    match f.neck_indices(names) {
        Ok(Some(ix)) => out.push(format!(
            "neck joints {} at head indices {:?}",
            names.join(", "),
            ix
        )),
        Ok(None) => out.push("neck joints: the boards name no axes; indices 0, 1, 2".into()),
        Err(e) => out.push(format!("neck joints: {e}")),
    }
    let c = &f.calibrator;
    out.push(format!("calibrator {} ({})", c.kind.value, c.kind.at));
    if let Some(j) = &c.joints {
        out.push(format!("calibrator joints {} ({})", j.value, j.at));
    }
    for (name, row) in [("calibrationZero", &c.zero), ("calibrationDelta", &c.delta)] {
        if let Some(r) = row {
            let unused = if m.kind == MotorKind::Can {
                " (not applied by a CAN head)"
            } else {
                ""
            };
            out.push(format!("{name} {} ({}){unused}", nums(&r.value), r.at));
        }
    }
    match f.eyes() {
        Ok(e) => {
            let t = e.calibration.types;
            let level = |k: u8| {
                use headcal_core::export::eye_deltas::{JOINT_LEVEL_TYPES, MOTOR_LEVEL_TYPES};
                if m.kind == MotorKind::Can {
                    "CAN: the zero is the board's Zeros"
                } else if MOTOR_LEVEL_TYPES.contains(&k) {
                    "the delta acts at the motor"
                } else if JOINT_LEVEL_TYPES.contains(&k) {
                    "the delta acts at the joint"
                } else {
                    "a type headcal has not checked"
                }
            };
            out.push(format!(
                "eyes tilt, version, vergence at head indices {:?}: calibrationType {} {} {} \
                 ({}; {}; {})",
                e.indices,
                t[0],
                t[1],
                t[2],
                level(t[0]),
                level(t[1]),
                level(t[2])
            ));
            if let Some(at) = &e.coupling_at {
                let m = e.calibration.m2j;
                out.push(format!(
                    "eyes version = {} m{} + {} m{}, vergence = {} m{} + {} m{} (matrixM2J, {at})",
                    m[0][0],
                    e.indices[1],
                    m[0][1],
                    e.indices[2],
                    m[1][0],
                    e.indices[1],
                    m[1][1],
                    e.indices[2]
                ));
            }
        }
        Err(e) => out.push(format!("eyes: {e}")),
    }
    for z in &m.zeros {
        out.push(format!(
            "Zeros of board {}: {} ({})",
            z.device,
            nums(&z.values),
            z.param.at
        ));
    }
    out
}
