//! What the 3D view shows, as plain data: the renderer draws a [`HeadScene`] and knows
//! nothing of calibration. Geometry is built on the CPU every frame (a few hundred
//! triangles) so the GPU side is one pipeline and one uniform, which keeps WebGL2 happy.
//!
//! Frames: the world is the body frame `{0}` of the core (Z up, X forward). Lengths are in
//! "head units" (the head is about 0.3 across); nothing here is to scale of a real robot.

use headcal_core::{HeadModel, Joints};
use nalgebra::{Matrix3, Matrix4, Point3, Rotation3, Unit, Vector3};

/// Everything the view needs for one frame.
#[derive(Clone, Debug, PartialEq)]
pub struct HeadScene {
    pub head: HeadModel,
    /// Joint angles to draw the head at (true angles as best known: encoders + estimate).
    pub angles: Joints,
    /// The up direction the IMU reports, in the sensor frame (row 3 of `GRS`); drawn as
    /// the gravity vector (its opposite) attached to the IMU.
    pub up_in_sensor: Option<[f64; 3]>,
    /// Draw the zero pose (all joint angles zero, head upright) as a translucent ghost.
    pub ghost: bool,
}

impl HeadScene {
    pub fn at(angles: Joints) -> Self {
        HeadScene {
            head: HeadModel::icub(),
            angles,
            up_in_sensor: None,
            ghost: true,
        }
    }
}

/// One vertex as the GPU sees it: world position and a colour with lighting baked in.
#[repr(C)]
#[derive(Clone, Copy, Debug, PartialEq)]
#[cfg_attr(target_arch = "wasm32", derive(bytemuck::Pod, bytemuck::Zeroable))]
pub struct Vertex {
    pub position: [f32; 3],
    pub color: [f32; 4],
}

/// Triangles, opaque and translucent kept apart so the ghost is drawn last.
#[derive(Clone, Debug, Default)]
pub struct Mesh {
    pub opaque: Vec<Vertex>,
    pub translucent: Vec<Vertex>,
}

/// The colours, chosen to stay apart under SwiftShader and for colour-blind eyes.
pub mod palette {
    pub const BACKGROUND: [f64; 4] = [0.082, 0.098, 0.125, 1.0];
    pub const BODY: [f64; 4] = [0.36, 0.40, 0.47, 1.0];
    pub const NECK: [f64; 4] = [0.55, 0.58, 0.63, 1.0];
    /// The head shell: the render test looks for this hue at the head's centre.
    pub const HEAD: [f64; 4] = [0.93, 0.62, 0.22, 1.0];
    pub const FACE: [f64; 4] = [0.15, 0.16, 0.20, 1.0];
    pub const AXIS_X: [f64; 4] = [0.90, 0.30, 0.30, 1.0];
    pub const AXIS_Y: [f64; 4] = [0.35, 0.80, 0.40, 1.0];
    pub const AXIS_Z: [f64; 4] = [0.35, 0.55, 0.95, 1.0];
    pub const GRAVITY: [f64; 4] = [0.95, 0.90, 0.30, 1.0];
    pub const GHOST: [f64; 4] = [0.80, 0.90, 1.00, 0.16];
    pub const FLOOR: [f64; 4] = [0.13, 0.15, 0.19, 1.0];
}

/// Where the head box sits in the head frame `{3}`.
pub const HEAD_CENTER: [f64; 3] = [0.0, 0.0, 0.28];
const HEAD_HALF: [f64; 3] = [0.17, 0.15, 0.14];
/// The IMU sits in a pod on the head's left side, so the gravity arrow hanging from it
/// stays in view instead of running through the head.
const IMU_AT: [f64; 3] = [0.0, 0.21, 0.30];

/// A rigid placement: rotation then translation.
#[derive(Clone, Copy, Debug)]
struct Pose {
    r: Matrix3<f64>,
    t: Vector3<f64>,
}

impl Pose {
    fn apply(&self, p: Vector3<f64>) -> Vector3<f64> {
        self.r * p + self.t
    }
}

const LIGHT: [f64; 3] = [0.45, 0.3, 0.85];

fn shade(color: [f64; 4], normal: Vector3<f64>) -> [f32; 4] {
    let l = Vector3::from(LIGHT).normalize();
    let k = 0.45 + 0.55 * normal.normalize().dot(&l).max(0.0);
    [
        (color[0] * k) as f32,
        (color[1] * k) as f32,
        (color[2] * k) as f32,
        color[3] as f32,
    ]
}

fn vertex(p: Vector3<f64>, c: [f32; 4]) -> Vertex {
    Vertex {
        position: [p.x as f32, p.y as f32, p.z as f32],
        color: c,
    }
}

fn push_quad(out: &mut Vec<Vertex>, q: [Vector3<f64>; 4], color: [f64; 4]) {
    let n = (q[1] - q[0]).cross(&(q[2] - q[0]));
    let c = shade(color, n);
    for i in [0, 1, 2, 0, 2, 3] {
        out.push(vertex(q[i], c));
    }
}

fn push_box(
    out: &mut Vec<Vertex>,
    pose: Pose,
    center: Vector3<f64>,
    half: [f64; 3],
    color: [f64; 4],
) {
    let corner = |sx: f64, sy: f64, sz: f64| {
        pose.apply(center + Vector3::new(sx * half[0], sy * half[1], sz * half[2]))
    };
    // Six faces, counter-clockwise seen from outside.
    let faces = [
        [(1., -1., -1.), (1., 1., -1.), (1., 1., 1.), (1., -1., 1.)],
        [
            (-1., 1., -1.),
            (-1., -1., -1.),
            (-1., -1., 1.),
            (-1., 1., 1.),
        ],
        [(1., 1., -1.), (-1., 1., -1.), (-1., 1., 1.), (1., 1., 1.)],
        [
            (-1., -1., -1.),
            (1., -1., -1.),
            (1., -1., 1.),
            (-1., -1., 1.),
        ],
        [(-1., -1., 1.), (1., -1., 1.), (1., 1., 1.), (-1., 1., 1.)],
        [
            (-1., 1., -1.),
            (1., 1., -1.),
            (1., -1., -1.),
            (-1., -1., -1.),
        ],
    ];
    for f in faces {
        let q = f.map(|(x, y, z)| corner(x, y, z));
        push_quad(out, q, color);
    }
}

/// A prism of `n` sides from `a` to `b`: joint drums, axis shafts, arrow shafts.
fn push_cylinder(
    out: &mut Vec<Vertex>,
    a: Vector3<f64>,
    b: Vector3<f64>,
    radius: f64,
    color: [f64; 4],
) {
    let axis = b - a;
    if axis.norm() < 1e-9 {
        return;
    }
    let (u, v) = basis(axis);
    let n = 10;
    let ring = |i: usize| {
        let ang = i as f64 / n as f64 * std::f64::consts::TAU;
        (u * ang.cos() + v * ang.sin()) * radius
    };
    for i in 0..n {
        let (r0, r1) = (ring(i), ring(i + 1));
        push_quad(out, [a + r0, a + r1, b + r1, b + r0], color);
        let c = shade(color, axis);
        out.extend([vertex(b, c), vertex(b + r0, c), vertex(b + r1, c)]);
        let c = shade(color, -axis);
        out.extend([vertex(a, c), vertex(a + r1, c), vertex(a + r0, c)]);
    }
}

fn push_cone(
    out: &mut Vec<Vertex>,
    base: Vector3<f64>,
    tip: Vector3<f64>,
    radius: f64,
    color: [f64; 4],
) {
    let axis = tip - base;
    let (u, v) = basis(axis);
    let n = 12;
    for i in 0..n {
        let a0 = i as f64 / n as f64 * std::f64::consts::TAU;
        let a1 = (i + 1) as f64 / n as f64 * std::f64::consts::TAU;
        let r0 = (u * a0.cos() + v * a0.sin()) * radius;
        let r1 = (u * a1.cos() + v * a1.sin()) * radius;
        let c = shade(color, (r0 + r1).normalize() + axis.normalize() * 0.3);
        out.extend([vertex(base + r0, c), vertex(base + r1, c), vertex(tip, c)]);
        let c = shade(color, -axis);
        out.extend([vertex(base, c), vertex(base + r1, c), vertex(base + r0, c)]);
    }
}

fn push_arrow(
    out: &mut Vec<Vertex>,
    from: Vector3<f64>,
    dir: Vector3<f64>,
    len: f64,
    radius: f64,
    color: [f64; 4],
) {
    let d = dir.normalize();
    let tip_len = (len * 0.25).min(radius * 6.0);
    let base = from + d * (len - tip_len);
    push_cylinder(out, from, base, radius, color);
    push_cone(out, base, from + d * len, radius * 2.4, color);
}

fn basis(axis: Vector3<f64>) -> (Vector3<f64>, Vector3<f64>) {
    let a = axis.normalize();
    let helper = if a.x.abs() < 0.9 {
        Vector3::x()
    } else {
        Vector3::y()
    };
    let u = a.cross(&helper).normalize();
    (u, a.cross(&u))
}

/// The drawn head's placement at joint angles `q`: the neck pivot is the world origin. The
/// drawing's frame is the head frame turned by the base's tilt (`0R3(q) · 0RBᵀ`), so the
/// head is drawn upright and facing +X at zero whatever the base link's axes (a URDF's
/// chest has +y up).
fn head_pose(model: &HeadModel, q: Joints) -> Pose {
    Pose {
        r: model.head_rotation(q) * model.base_matrix().transpose(),
        t: Vector3::zeros(),
    }
}

/// Where the head's centre is in the world at joint angles `q` (the render test aims here).
pub fn head_center_world(model: &HeadModel, q: Joints) -> Vector3<f64> {
    head_pose(model, q).apply(Vector3::from(HEAD_CENTER))
}

/// Builds the triangles of one frame.
pub fn build_mesh(scene: &HeadScene) -> Mesh {
    let mut m = Mesh::default();
    let o = &mut m.opaque;
    let id = Pose {
        r: Matrix3::identity(),
        t: Vector3::zeros(),
    };
    // Floor and body: the torso below the neck, shoulders wider than the head.
    push_box(
        o,
        id,
        Vector3::new(0.0, 0.0, -1.02),
        [0.6, 0.6, 0.01],
        palette::FLOOR,
    );
    push_box(
        o,
        id,
        Vector3::new(0.0, 0.0, -0.52),
        [0.16, 0.30, 0.48],
        palette::BODY,
    );
    push_box(
        o,
        id,
        Vector3::new(0.0, 0.0, -0.09),
        [0.13, 0.36, 0.05],
        palette::BODY,
    );

    // Joints: each drum lies along its axis, the axis as it is after the joints before it.
    let model = &scene.head;
    let q = scene.angles.to_array();
    // `r` maps base-frame vectors into the world: the base's tilt, then the joints so far.
    let base = model.base_matrix();
    let mut r = base;
    let colors = [palette::AXIS_Y, palette::AXIS_X, palette::AXIS_Z];
    let heights = [0.0, 0.05, 0.10];
    for i in 0..3 {
        let axis_local = model.axes[i].unit();
        let axis = r * axis_local;
        let c = r * base.transpose() * Vector3::new(0.0, 0.0, heights[i]);
        let color = axis_color(base * axis_local, &colors);
        push_cylinder(o, c - axis * 0.035, c + axis * 0.035, 0.03, palette::NECK);
        push_arrow(o, c, axis, 0.16, 0.007, color);
        r *= Rotation3::from_axis_angle(&Unit::new_normalize(axis_local), q[i]).into_inner();
    }

    let pose = head_pose(model, scene.angles);
    push_cylinder(
        o,
        Vector3::zeros(),
        pose.apply(Vector3::new(0.0, 0.0, 0.15)),
        0.03,
        palette::NECK,
    );
    push_box(
        o,
        pose,
        Vector3::from(HEAD_CENTER),
        HEAD_HALF,
        palette::HEAD,
    );
    // Eyes on the +X face so the head's heading reads at a glance.
    for y in [-0.06, 0.06] {
        push_box(
            o,
            pose,
            Vector3::new(HEAD_HALF[0] + 0.004, y, 0.31),
            [0.006, 0.025, 0.02],
            palette::FACE,
        );
    }

    // The IMU frame on its pod, rotated by the mount 3RS.
    let imu = pose.apply(Vector3::from(IMU_AT));
    let r0s = model.body_sensor_rotation(scene.angles);
    push_box(
        o,
        pose,
        Vector3::new(0.0, 0.175, 0.30),
        [0.035, 0.03, 0.035],
        palette::FACE,
    );
    for (k, color) in [palette::AXIS_X, palette::AXIS_Y, palette::AXIS_Z]
        .into_iter()
        .enumerate()
    {
        let mut e = Vector3::zeros();
        e[k] = 1.0;
        push_arrow(o, imu, r0s * e, 0.13, 0.006, color);
    }
    // Gravity as the IMU sees it: the opposite of the reported up, into the world through
    // the pose we draw. When the pose is right it points straight down.
    if let Some(up) = scene.up_in_sensor {
        let g = -(r0s * Vector3::from(up));
        if g.norm() > 1e-6 {
            push_arrow(o, imu, g, 0.42, 0.011, palette::GRAVITY);
        }
    }

    if scene.ghost {
        let zero = head_pose(model, Joints::ZERO);
        push_box(
            &mut m.translucent,
            zero,
            Vector3::from(HEAD_CENTER),
            HEAD_HALF,
            palette::GHOST,
        );
    }
    m
}

fn axis_color(axis: Vector3<f64>, colors: &[[f64; 4]; 3]) -> [f64; 4] {
    let dominant =
        headcal_core::JointAxis::new(axis).map_or(headcal_core::Axis::X, |a| a.dominant().0);
    match dominant {
        headcal_core::Axis::X => colors[1],
        headcal_core::Axis::Y => colors[0],
        headcal_core::Axis::Z => colors[2],
    }
}

/// An orbiting camera around the neck: drag to orbit, wheel to zoom.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Camera {
    /// Around the vertical, radians (0 looks from +X, the face).
    pub yaw: f64,
    /// Above the horizon, radians.
    pub pitch: f64,
    pub distance: f64,
    pub target: [f64; 3],
    pub fov_y: f64,
}

impl Default for Camera {
    fn default() -> Self {
        Camera {
            yaw: 0.95,
            pitch: 0.32,
            distance: 1.85,
            target: [0.0, 0.05, 0.06],
            fov_y: 0.75,
        }
    }
}

impl Camera {
    pub fn orbit(&mut self, dx: f64, dy: f64) {
        self.yaw -= dx * 0.008;
        self.pitch = (self.pitch + dy * 0.008).clamp(-1.4, 1.4);
    }

    pub fn zoom(&mut self, wheel: f64) {
        self.distance = (self.distance * (wheel * 0.0015).exp()).clamp(0.8, 8.0);
    }

    pub fn eye(&self) -> Vector3<f64> {
        let t = Vector3::from(self.target);
        t + Vector3::new(
            self.pitch.cos() * self.yaw.cos(),
            self.pitch.cos() * self.yaw.sin(),
            self.pitch.sin(),
        ) * self.distance
    }

    /// View-projection for a depth range of [0, 1] (wgpu's clip space).
    pub fn view_projection(&self, aspect: f64) -> Matrix4<f64> {
        let view = Matrix4::look_at_rh(
            &Point3::from(self.eye()),
            &Point3::from(Vector3::from(self.target)),
            &Vector3::z(),
        );
        let (near, far) = (0.05, 50.0);
        let f = 1.0 / (self.fov_y / 2.0).tan();
        #[rustfmt::skip]
        let proj = Matrix4::new(
            f / aspect.max(1e-6), 0.0, 0.0, 0.0,
            0.0, f, 0.0, 0.0,
            0.0, 0.0, far / (near - far), near * far / (near - far),
            0.0, 0.0, -1.0, 0.0,
        );
        proj * view
    }

    /// Pixel (x right, y down) where a world point lands in a `width` x `height` target.
    pub fn project(&self, p: Vector3<f64>, width: u32, height: u32) -> Option<(f64, f64)> {
        let vp = self.view_projection(width as f64 / height as f64);
        let c = vp * p.push(1.0);
        if c.w <= 0.0 {
            return None;
        }
        let (x, y) = (c.x / c.w, c.y / c.w);
        Some((
            (x + 1.0) * 0.5 * width as f64,
            (1.0 - y) * 0.5 * height as f64,
        ))
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn mesh_has_head_ghost_and_gravity() {
        let mut s = HeadScene::at(Joints::new(0.3, -0.2, 0.5));
        let base = build_mesh(&s).opaque.len();
        s.up_in_sensor = Some([0.0, 0.0, 1.0]);
        let m = build_mesh(&s);
        assert!(m.opaque.len() > base, "gravity arrow adds triangles");
        assert_eq!(m.opaque.len() % 3, 0);
        assert_eq!(m.translucent.len(), 36);
    }

    #[test]
    fn head_centre_projects_inside_the_view() {
        let cam = Camera::default();
        let p = head_center_world(&HeadModel::icub(), Joints::ZERO);
        let (x, y) = cam.project(p, 200, 150).unwrap();
        assert!((0.0..200.0).contains(&x) && (0.0..150.0).contains(&y));
        // The head sits above the body's centre on screen.
        let (_, yb) = cam.project(Vector3::new(0.0, 0.0, -0.5), 200, 150).unwrap();
        assert!(y < yb);
    }
}
