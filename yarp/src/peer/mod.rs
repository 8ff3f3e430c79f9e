//! A YARP robot in-process, for tests and demos without a robot: a name server, the head's
//! control board in either generation (3.x vocab RPC or 4.x thrift), its encoder stream,
//! and an IMU (multiple-analog-sensors or legacy `/inertial`) whose accelerometer follows
//! the commanded head pose. All over the binary carrier, on 127.0.0.1.
//!
//! The head is the paper's iCub chain ([`HeadModel::icub`]) or any [`HeadModel`], such as
//! one read from a robot's URDF ([`urdf_head`], the core's reader, as the bridge's
//! `[model]` reads it).
//!
//! The board can play YARP's `fakeMotionControl` ([`Quirks`]: never done, stops ignored,
//! no `IAxisInfo`), and the eyes on the same board can move on their own the whole time.
//! Faults can be injected while it runs: a port vanishes, replies come late, a stream
//! falls silent. It records every RPC request, every handshake it refused (the text
//! carrier among them) and every request that was not canonically encoded.

mod name_server;
mod port;
mod robot;
mod rpc;
mod scene;
mod wire;

pub use robot::{Quirks, Robot};
pub use scene::{EyesScene, SceneRenderer};

use super::bottle::{self, Generation, ListStyle, Value};
use super::image::{self, Image, PixelCode};
use super::imu::ImuFormat;
use super::name::Contact;
use headcal_core::urdf::{ChainSpec, Urdf, UrdfError, UrdfHead};
use headcal_core::{HeadModel, Joints};
use port::{PortServer, Service};
use std::collections::{HashMap, HashSet};
use std::net::SocketAddr;
use std::path::Path;
use std::sync::atomic::{AtomicI32, AtomicU64, AtomicUsize, Ordering};
use std::sync::{Arc, Mutex, MutexGuard};
use std::time::{Duration, Instant};

/// What the peer plays.
#[derive(Clone, Debug)]
pub struct PeerConfig {
    /// The YARP generation its board and carrier speak.
    pub generation: Generation,
    /// The robot prefix (`/icub`).
    pub robot: String,
    /// The chain the IMU follows: the axes, the mount and the base (its accelerometer is
    /// `gravity · head.up_in_sensor(encoders + offsets)`).
    pub head: HeadModel,
    /// How the IMU port writes its data.
    pub imu_format: ImuFormat,
    /// The IMU port's name (`{robot}` is replaced).
    pub imu_port: String,
    /// True neck offsets (radians, chain order).
    pub offsets: Joints,
    /// Accelerometer noise per component (m/s²).
    pub accel_std: f64,
    /// The seed of the IMU's noise.
    pub seed: u64,
    /// The IMU stream's period.
    pub imu_period: Duration,
    /// The encoder stream's period.
    pub state_period: Duration,
    /// The name server's TCP port (0: any free one).
    pub name_server_port: u16,
    /// Where the board departs from a truthful one (`fakeMotionControl`'s ways).
    pub quirks: Quirks,
    /// The eyes (axes 3-5) keep moving on their own.
    pub eyes_moving: bool,
    /// Cameras at `{robot}/cam/left` and `{robot}/cam/right`, if any.
    pub cameras: Option<Cameras>,
}

/// The peer's two cameras: `ImageOf<PixelRgb>` streams as `frameGrabber_nws_yarp` writes
/// them, showing [`Show`]. Each frame's first pixel's red and green bytes count the frames
/// (little-endian), so a reader can tell a fresh frame from an old one.
#[derive(Clone, Debug, PartialEq)]
pub struct Cameras {
    /// Columns.
    pub width: usize,
    /// Rows.
    pub height: usize,
    /// The frames' period.
    pub period: Duration,
    /// The rows' alignment in bytes (YARP's default is 8).
    pub quantum: usize,
    /// What the frames show.
    pub show: Show,
}

/// What the peer's cameras show.
#[derive(Clone, Debug, PartialEq)]
pub enum Show {
    /// A gradient that tells left from right ([`test_pattern`]).
    TestPattern,
    /// The calibration board from the head's pose (grey in all three channels); the frame's
    /// size is the scene's cameras', which must match [`Cameras`]' width and height.
    Board(Box<EyesScene>),
}

impl Default for Cameras {
    /// The iCub's 320 x 240 at 30 Hz, showing the board ([`EyesScene::default`]).
    fn default() -> Self {
        Cameras {
            width: 320,
            height: 240,
            period: Duration::from_millis(33),
            quantum: 8,
            show: Show::Board(Box::default()),
        }
    }
}

/// Frame `n` of the board as `eye` sees it from the head's `encoders` (degrees), RGB, with
/// the frame count in the first pixel as [`Cameras`] says.
pub fn board_frame(renderer: &SceneRenderer, side: Side, encoders: [f64; 6], n: u64) -> Image {
    let eye = match side {
        Side::Left => headcal_core::eyes::Eye::Left,
        Side::Right => headcal_core::eyes::Eye::Right,
    };
    let (width, height) = renderer.size(eye);
    let grey = renderer.frame(eye, encoders);
    let mut data = Vec::with_capacity(grey.len() * 3);
    for v in grey {
        let b = (v.clamp(0.0, 1.0) * 255.0).round() as u8;
        data.extend([b, b, b]);
    }
    stamp(&mut data, n);
    Image {
        pixel: PixelCode::Rgb,
        width,
        height,
        data,
    }
}

fn stamp(data: &mut [u8], n: u64) {
    data[0] = (n & 0xff) as u8;
    data[1] = ((n >> 8) & 0xff) as u8;
}

/// Which camera.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Side {
    /// `{robot}/cam/left`.
    Left,
    /// `{robot}/cam/right`.
    Right,
}

/// Frame `n` of the `side` camera's test pattern (see [`Cameras`]).
pub fn test_pattern(cameras: &Cameras, side: Side, n: u64) -> Image {
    let (w, h) = (cameras.width, cameras.height);
    let mut data = Vec::with_capacity(w * h * 3);
    for y in 0..h {
        for x in 0..w {
            let (a, b) = ((x * 255 / w.max(1)) as u8, (y * 255 / h.max(1)) as u8);
            match side {
                Side::Left => data.extend([a, b, 0]),
                Side::Right => data.extend([b, a, 255]),
            }
        }
    }
    stamp(&mut data, n);
    Image {
        pixel: PixelCode::Rgb,
        width: w,
        height: h,
        data,
    }
}

impl Default for PeerConfig {
    fn default() -> Self {
        PeerConfig {
            generation: Generation::V3,
            robot: "/icub".into(),
            head: HeadModel::icub(),
            imu_format: ImuFormat::MultipleAnalogSensors { sensor: 0 },
            imu_port: "{robot}/head/inertials/measures:o".into(),
            offsets: Joints::new(0.12, -0.08, 0.1),
            accel_std: 0.05,
            seed: 7,
            imu_period: Duration::from_millis(10),
            state_period: Duration::from_millis(10),
            name_server_port: 0,
            quirks: Quirks::default(),
            eyes_moving: false,
            cameras: None,
        }
    }
}

/// Which of the peer's ports.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum PeerPort {
    /// The control board's RPC port (`rpc:i`, 3.x, or `nws/rpc:i`, 4.x).
    Rpc,
    /// The encoder stream (`state:o`).
    State,
    /// The IMU's stream.
    Imu,
    /// A camera's stream (when [`PeerConfig::cameras`] is set).
    Camera(Side),
}

/// Why a URDF gives the peer no head.
#[derive(Debug, thiserror::Error)]
pub enum PeerUrdfError {
    /// The file cannot be read.
    #[error("reading the URDF {path}: {error}")]
    Read {
        /// The file.
        path: String,
        /// Why.
        error: std::io::Error,
    },
    /// The file is not a URDF with the chain asked for (the core's reader says what is
    /// missing: a link, a joint, the chain's order).
    #[error("the URDF {path}: {error}")]
    Urdf {
        /// The file.
        path: String,
        /// Why.
        error: UrdfError,
    },
}

/// The head the URDF at `path` describes along `spec`'s chain (the names of the bridge's
/// `[model]`: base link, the three neck joints, the IMU's link), read by the core's reader
/// as `headcal serve` reads it, so that the peer simulates the very head the bridge models.
pub fn urdf_head(path: &Path, spec: &ChainSpec) -> Result<UrdfHead, PeerUrdfError> {
    let shown = path.display().to_string();
    let text = std::fs::read_to_string(path).map_err(|error| PeerUrdfError::Read {
        path: shown.clone(),
        error,
    })?;
    Urdf::parse(&text)
        .and_then(|u| u.head_chain(spec))
        .map_err(|error| PeerUrdfError::Urdf { path: shown, error })
}

/// State shared by the peer's threads.
pub struct Shared {
    robot: Mutex<Robot>,
    registry: Mutex<HashMap<String, Contact>>,
    reply_delay: Mutex<Duration>,
    silent: Mutex<HashSet<String>>,
    log: Mutex<Vec<(Instant, String)>>,
    bad_handshakes: AtomicUsize,
    violations: AtomicUsize,
    unread: AtomicUsize,
    counter: AtomicI32,
    /// What the cameras render, when they show the board.
    scene: Option<SceneRenderer>,
}

fn lock<T>(m: &Mutex<T>) -> MutexGuard<'_, T> {
    m.lock().unwrap_or_else(|p| p.into_inner())
}

impl Shared {
    fn register(&self, c: Contact) {
        lock(&self.registry).insert(c.name.clone(), c);
    }

    fn unregister(&self, name: &str) {
        lock(&self.registry).remove(name);
    }

    fn lookup(&self, name: &str) -> Option<Contact> {
        lock(&self.registry).get(name).cloned()
    }

    fn count_bad_handshake(&self) {
        self.bad_handshakes.fetch_add(1, Ordering::SeqCst);
    }

    fn count_violation(&self) {
        self.violations.fetch_add(1, Ordering::SeqCst);
    }

    fn reply_delay(&self) -> Duration {
        *lock(&self.reply_delay)
    }

    fn is_silent(&self, port: &str) -> bool {
        lock(&self.silent).contains(port)
    }

    fn with_robot<R>(&self, f: impl FnOnce(&mut Robot) -> R) -> R {
        f(&mut lock(&self.robot))
    }

    /// The reply to `req` (decoded from `body`), or `None` if the board cannot read it.
    fn handle(
        &self,
        generation: Generation,
        req: &[Value],
        body: &[u8],
    ) -> Option<(Vec<Value>, ListStyle)> {
        lock(&self.log).push((Instant::now(), bottle::to_text(req)));
        let n = self.counter.fetch_add(1, Ordering::SeqCst);
        let reply = self.with_robot(|r| rpc::handle(generation, req, body, r, n));
        if reply.is_none() {
            self.unread.fetch_add(1, Ordering::SeqCst);
        }
        reply
    }
}

/// A running peer. Dropping it closes everything.
pub struct Peer {
    config: PeerConfig,
    shared: Arc<Shared>,
    name_server: name_server::NameServer,
    ports: Vec<(PeerPort, PortServer)>,
}

impl Peer {
    /// Starts the name server and the robot's ports on 127.0.0.1 (each on a free TCP
    /// port; the name server on `config.name_server_port`), each served by its own thread.
    pub fn start(config: PeerConfig) -> std::io::Result<Peer> {
        let scene = match &config.cameras {
            Some(
                c @ Cameras {
                    show: Show::Board(scene),
                    ..
                },
            ) => {
                if (c.width, c.height) != (scene.left.width as usize, scene.left.height as usize)
                    || (scene.left.width, scene.left.height)
                        != (scene.right.width, scene.right.height)
                {
                    return Err(std::io::Error::new(
                        std::io::ErrorKind::InvalidInput,
                        format!(
                            "the cameras are {}x{} but the scene's are {}x{} and {}x{}",
                            c.width,
                            c.height,
                            scene.left.width,
                            scene.left.height,
                            scene.right.width,
                            scene.right.height
                        ),
                    ));
                }
                Some(SceneRenderer::new(scene, config.offsets))
            }
            _ => None,
        };
        let mut robot = Robot::new(config.offsets, config.accel_std, config.seed);
        robot.head = config.head;
        robot.quirks = config.quirks;
        robot.eyes_moving = config.eyes_moving;
        let shared = Arc::new(Shared {
            robot: Mutex::new(robot),
            registry: Mutex::new(HashMap::new()),
            reply_delay: Mutex::new(Duration::ZERO),
            silent: Mutex::new(HashSet::new()),
            log: Mutex::new(Vec::new()),
            bad_handshakes: AtomicUsize::new(0),
            violations: AtomicUsize::new(0),
            unread: AtomicUsize::new(0),
            counter: AtomicI32::new(0),
            scene,
        });
        let name_server =
            name_server::NameServer::start(config.name_server_port, Arc::clone(&shared))?;
        let mut ports = Vec::new();
        let mut which_ports = vec![PeerPort::Rpc, PeerPort::State, PeerPort::Imu];
        if config.cameras.is_some() {
            which_ports.extend([PeerPort::Camera(Side::Left), PeerPort::Camera(Side::Right)]);
        }
        for which in which_ports {
            let (name, service) = service(&config, which);
            ports.push((
                which,
                PortServer::open(&name, service, Arc::clone(&shared))?,
            ));
        }
        Ok(Peer {
            config,
            shared,
            name_server,
            ports,
        })
    }

    /// A vanished port comes back (as when the robot's process restarts): a new TCP port,
    /// registered again.
    pub fn restore(&mut self, which: PeerPort) -> std::io::Result<()> {
        // The old one goes first: vanishing unregisters its name.
        self.vanish(which);
        self.ports.retain(|(p, _)| *p != which);
        let (name, service) = service(&self.config, which);
        let server = PortServer::open(&name, service, Arc::clone(&self.shared))?;
        self.ports.push((which, server));
        Ok(())
    }

    /// What it plays.
    pub fn config(&self) -> &PeerConfig {
        &self.config
    }

    /// The name server's address, `127.0.0.1:<port>`.
    pub fn name_server(&self) -> SocketAddr {
        self.name_server.addr
    }

    /// The port disappears (as when the robot's process dies).
    pub fn vanish(&mut self, which: PeerPort) {
        for (p, server) in &mut self.ports {
            if *p == which {
                server.vanish(&self.shared);
            }
        }
    }

    /// Every RPC reply comes this much later.
    pub fn set_reply_delay(&self, delay: Duration) {
        *lock(&self.shared.reply_delay) = delay;
    }

    /// A stream stops writing (its connections stay open).
    pub fn set_silent(&self, which: PeerPort, silent: bool) {
        let Some((_, server)) = self.ports.iter().find(|(p, _)| *p == which) else {
            return;
        };
        let mut s = lock(&self.shared.silent);
        if silent {
            s.insert(server.name.clone());
        } else {
            s.remove(&server.name);
        }
    }

    /// The RPC requests received, in YARP's text form, oldest first.
    pub fn commands(&self) -> Vec<String> {
        lock(&self.shared.log)
            .iter()
            .map(|(_, c)| c.clone())
            .collect()
    }

    /// Handshakes refused (the text carrier, an unknown carrier, garbage).
    pub fn bad_handshakes(&self) -> usize {
        self.shared.bad_handshakes.load(Ordering::SeqCst)
    }

    /// Requests that were malformed or not canonically encoded.
    pub fn violations(&self) -> usize {
        self.shared.violations.load(Ordering::SeqCst)
    }

    /// Requests the board could not read (answered with the carrier's ack alone, as YARP
    /// 4.0.0 answers a `list<i32>` written as a mixed list).
    pub fn unread(&self) -> usize {
        self.shared.unread.load(Ordering::SeqCst)
    }

    /// The truth the cameras render (the eyes' offsets, the neck's, the board in iKin's
    /// root frame), when they show the board.
    pub fn scene_truth(&self) -> Option<headcal_core::eyes::sim::EyesTruth> {
        self.shared.scene.as_ref().map(|s| *s.truth())
    }

    /// The true neck offsets (radians, chain order): true angle = encoder + offset.
    pub fn true_offsets(&self) -> Joints {
        self.config.offsets
    }

    /// Moves `axis` to `deg` (at its reference speed) behind the link's back, as another
    /// program's command or a hand would: nothing is received on the RPC port. Returns
    /// whether the board accepted the target (inside its range).
    pub fn move_head(&self, axis: usize, deg: f64) -> bool {
        self.shared.with_robot(|r| r.move_to(axis, deg))
    }

    /// Every axis's encoder now (degrees).
    pub fn encoders(&self) -> [f64; robot::AXES] {
        self.shared.with_robot(|r| r.encoders())
    }

    /// Whether any neck axis is still moving toward its target.
    pub fn is_moving(&self) -> bool {
        !self.shared.with_robot(|r| r.at_target(0..3))
    }

    /// Whether any eye axis is moving.
    pub fn eyes_are_moving(&self) -> bool {
        !self.shared.with_robot(|r| r.at_target(robot::EYES))
    }

    /// Stop commands received per axis (neck 0-2, eyes 3-5).
    pub fn stops(&self) -> [u32; robot::AXES] {
        self.shared.with_robot(|r| r.stops())
    }
}

impl Drop for Peer {
    fn drop(&mut self) {
        for (_, p) in &mut self.ports {
            p.vanish(&self.shared);
        }
        self.name_server.stop();
    }
}

/// The name and the service of one of the peer's ports.
fn service(config: &PeerConfig, which: PeerPort) -> (String, Service) {
    let g = config.generation;
    let robot = &config.robot;
    match which {
        PeerPort::Rpc => {
            let (name, style) = match g {
                Generation::V3 => (format!("{robot}/head/rpc:i"), ListStyle::Bottle),
                Generation::V4 => (format!("{robot}/head/nws/rpc:i"), ListStyle::Wire),
            };
            (
                name,
                Service::Rpc {
                    generation: g,
                    style,
                },
            )
        }
        PeerPort::State => (
            format!("{robot}/head/state:o"),
            Service::Stream {
                period: config.state_period,
                make: Box::new(move |s: &Shared| {
                    let encs: Vec<Value> = s
                        .with_robot(|r| r.encoders())
                        .iter()
                        .map(|&d| Value::Float64(d))
                        .collect();
                    // A Vector<double>, stamped with an envelope as the real port does.
                    (
                        Some("0 0.0".into()),
                        bottle::encode(&encs, g, ListStyle::Bottle),
                    )
                }),
            },
        ),
        PeerPort::Imu => {
            let format = config.imu_format;
            (
                config.imu_port.replace("{robot}", robot),
                Service::Stream {
                    period: config.imu_period,
                    make: Box::new(move |s: &Shared| {
                        (None, s.with_robot(|r| imu_message(r, format, g)))
                    }),
                },
            )
        }
        PeerPort::Camera(side) => {
            let cameras = config.cameras.clone().unwrap_or_default();
            let name = match side {
                Side::Left => format!("{robot}/cam/left"),
                Side::Right => format!("{robot}/cam/right"),
            };
            let frames = AtomicU64::new(0);
            (
                name,
                Service::Stream {
                    period: cameras.period,
                    make: Box::new(move |s: &Shared| {
                        let n = frames.fetch_add(1, Ordering::SeqCst);
                        let frame = match &s.scene {
                            Some(scene) => {
                                // The encoders under the lock, the drawing outside it.
                                let encoders = s.with_robot(|r| r.encoders());
                                board_frame(scene, side, encoders, n)
                            }
                            None => test_pattern(&cameras, side, n),
                        };
                        (None, image::encode(&frame, cameras.quantum, g))
                    }),
                },
            )
        }
    }
}

fn sensor(values: &[f64], stamp: f64) -> Value {
    Value::List(vec![
        Value::List(values.iter().map(|&x| Value::Float64(x)).collect()),
        Value::Float64(stamp),
    ])
}

/// One IMU message in `format`.
fn imu_message(r: &mut Robot, format: ImuFormat, g: Generation) -> Vec<u8> {
    let f = r.accelerometer();
    match format {
        ImuFormat::Legacy => {
            // roll, pitch, yaw (deg), accel (m/s²), gyro (deg/s), magnetometer.
            let mut v = vec![0.0; 3];
            v.extend(f);
            v.extend([0.0; 6]);
            let items: Vec<Value> = v.into_iter().map(Value::Float64).collect();
            bottle::encode(&items, g, ListStyle::Bottle)
        }
        ImuFormat::MultipleAnalogSensors { sensor: index } => {
            let mut fields = vec![Value::List(vec![]); super::imu::MAS_FIELDS];
            fields[0] = Value::List(vec![sensor(&[0.0, 0.0, 0.0], 0.0)]);
            let mut accels: Vec<Value> =
                (0..index).map(|_| sensor(&[0.0, 0.0, 0.0], 0.0)).collect();
            accels.push(sensor(&f, 0.0));
            fields[super::imu::MAS_ACCELEROMETERS] = Value::List(accels);
            bottle::encode(&fields, g, ListStyle::Wire)
        }
    }
}
