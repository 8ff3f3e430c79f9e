//! The head as a rigid body on its three joints: the gravity torque of its lumped mass on
//! each joint, and what an IMU fixed in it feels (specific force and angular rate) while it
//! moves. Every joint axis passes through one point, the neck's centre, the origin here.

use crate::sim::{chest_matrix, misalignment_matrix};
use crate::{HeadModel, Joints, SimConfig};
use nalgebra::{Matrix3, Vector3};

/// Where the head's mass or the IMU sits, in metres from the neck's centre, in the level body
/// frame at zero: `forward` along `a1 × up` (perpendicular to the first joint's axis and to
/// up: the first joint swings the point along it), `up` along up.
#[derive(Clone, Copy, Debug, PartialEq)]
pub(crate) struct Lever {
    pub forward: f64,
    pub up: f64,
}

/// The head's geometry and the IMU's placement, precomputed for one configuration.
#[derive(Clone, Debug)]
pub(crate) struct Body {
    head: HeadModel,
    /// The chest's tilt `C`.
    chest: Matrix3<f64>,
    /// Up in the level body frame `{0}` (the chest's tilt applied): `Cᵀ · z`.
    up0: Vector3<f64>,
    /// The unit direction of the centre of mass in the head frame `{3}`.
    com3: Vector3<f64>,
    /// The IMU's position in the head frame `{3}` (m).
    imu3: Vector3<f64>,
    /// `3RS · M`: the sensor in the head frame, misalignment included.
    sensor: Matrix3<f64>,
    /// The true start-up offsets: true angle = displacement + offset.
    offsets: Joints,
}

/// What the IMU feels at one instant, in its own frame.
#[derive(Clone, Copy, Debug, PartialEq)]
pub(crate) struct Feel {
    /// Specific force (m/s²): the IMU's acceleration minus gravity's, `a + g · up`.
    pub force: Vector3<f64>,
    /// Angular rate (rad/s).
    pub rate: Vector3<f64>,
    /// The up direction (unit).
    pub up: Vector3<f64>,
    /// `GRS` without the azimuth: the sensor's orientation in the chest-tilted level frame.
    pub orientation: Matrix3<f64>,
}

impl Body {
    /// The body of the head `config` describes, with its mass and IMU at `com` and `imu`.
    pub fn new(config: &SimConfig, com: Lever, imu: Lever) -> Self {
        let head = config.head;
        let chest = chest_matrix(&config.chest);
        let up0 = chest.transpose() * Vector3::z();
        let b = head.base_matrix();
        let a1 = b * head.axes[0].unit();
        let forward = a1.cross(&up0);
        let forward = if forward.norm() > 1e-9 {
            forward.normalize()
        } else {
            // A vertical first joint: any horizontal direction.
            up0.cross(&Vector3::x()).normalize()
        };
        let at = |l: Lever| b.transpose() * (forward * l.forward + up0 * l.up);
        Body {
            head,
            chest,
            up0,
            com3: at(com).normalize(),
            imu3: at(imu),
            sensor: head.mount_matrix() * misalignment_matrix(&config.sources),
            offsets: config.offsets,
        }
    }

    /// The joints' axes in `{0}` at true angles `q`, and the head's rotation `0R3(q)`.
    fn axes_at(&self, q: Joints) -> ([Vector3<f64>; 3], Matrix3<f64>) {
        let b = self.head.base_matrix();
        let r: [Matrix3<f64>; 3] = [0, 1, 2].map(|i| self.head.axes[i].rotation(q.get(i)));
        let a = [
            b * self.head.axes[0].unit(),
            b * r[0] * self.head.axes[1].unit(),
            b * r[0] * r[1] * self.head.axes[2].unit(),
        ];
        (a, b * r[0] * r[1] * r[2])
    }

    /// Gravity's torque on each joint at displacement `x`, as a fraction of the largest it
    /// can be (the lever horizontal and perpendicular to the joint's axis).
    pub fn gravity(&self, x: Joints) -> Joints {
        let (a, r) = self.axes_at(x + self.offsets);
        let torque = (r * self.com3).cross(&(-self.up0));
        Joints::new(a[0].dot(&torque), a[1].dot(&torque), a[2].dot(&torque))
    }

    /// What the IMU feels at displacement `x`, joint rates `v` and joint accelerations `acc`.
    pub fn feel(&self, x: Joints, v: Joints, acc: Joints, gravity: f64) -> Feel {
        let (a, r) = self.axes_at(x + self.offsets);
        let v = v.to_array();
        let acc = acc.to_array();
        // Angular velocity and acceleration of the head in {0}: each joint turns about its
        // axis, and that axis turns with the joints before it.
        let mut omega = Vector3::zeros();
        let mut alpha = Vector3::zeros();
        for i in 0..3 {
            alpha += a[i] * acc[i] + omega.cross(&a[i]) * v[i];
            omega += a[i] * v[i];
        }
        let p = r * self.imu3;
        let accel = alpha.cross(&p) + omega.cross(&omega.cross(&p));
        let to_sensor = (r * self.sensor).transpose();
        Feel {
            force: to_sensor * (accel + self.up0 * gravity),
            rate: to_sensor * omega,
            up: to_sensor * self.up0,
            orientation: self.chest * r * self.sensor,
        }
    }
}
