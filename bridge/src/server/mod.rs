//! The bridge server: one TCP port for the console's static files (HTTP) and the protocol
//! (WebSocket on `/ws`), plain or TLS ([`tls`]), served by the [`edge`] (tokio tasks on one
//! thread: hyper, tokio-rustls, tokio-tungstenite), and one robot thread (the [`hub`]) that
//! owns the robot link and every safety rule. Connections never touch the robot: they parse and forward, so a misbehaving
//! client can at worst lose its own connection; [`admission`] keeps slow or idle ones from
//! taking everyone's place.

mod admission;
mod console;
mod edge;
mod http;
mod hub;
mod limits;
mod recorder;
mod tls;

pub use admission::{Caps, Deadlines};
pub use console::Console;
pub use hub::{HubOptions, Parting};
pub use limits::{clear_text_warning, new_token};
pub use tls::{TlsError, provider as tls_provider};

use admission::{Admission, Arrival, JoinRefused, Joining};
use std::collections::BTreeMap;
use std::io::Write;
use std::net::{Shutdown, TcpStream};
use std::sync::{Mutex, MutexGuard};

use crate::link::HeadLink;
use crate::link::sim::FaultHandle;
use headcal_core::protocol::SessionLimits;
use std::net::{SocketAddr, TcpListener};
use std::path::PathBuf;
use std::sync::Arc;
use std::sync::atomic::{AtomicU64, AtomicUsize, Ordering};
use std::sync::mpsc;
use std::thread::JoinHandle;

/// Why the server could not start.
#[derive(Debug, thiserror::Error)]
pub enum ServeError {
    /// The listen address is taken or not ours.
    #[error("cannot listen on {addr}: {source}")]
    Bind {
        addr: String,
        source: std::io::Error,
    },
    /// The data folder cannot be created.
    #[error("cannot use the data folder {path}: {source}")]
    DataDir {
        path: String,
        source: std::io::Error,
    },
    /// A thread could not be started.
    #[error("cannot start a thread: {0}")]
    Thread(std::io::Error),
    /// The TLS certificate or key cannot be used.
    #[error(transparent)]
    Tls(#[from] TlsError),
}

/// The PEM files of `--tls-cert` and `--tls-key`.
#[derive(Clone, Debug)]
pub struct TlsFiles {
    /// The certificate chain, the bridge's own certificate first.
    pub cert: PathBuf,
    pub key: PathBuf,
}

/// Everything `headcal serve` decides before starting.
#[derive(Clone, Debug)]
pub struct ServeOptions {
    pub listen: String,
    /// Where the console's files come from: embedded in the binary, or `--web DIR`.
    pub web_dir: Console,
    /// Where session recordings go; `None` disables recording.
    pub data_dir: Option<PathBuf>,
    /// The control token.
    pub token: String,
    /// Extra origins allowed to open the WebSocket (besides the bridge's own).
    pub allow_origins: Vec<String>,
    /// Robot time per wall second (1 on a real robot; tests run the simulator faster).
    pub time_scale: f64,
    /// Whether `inject` is honoured (simulator only).
    pub allow_faults: bool,
    pub limits: SessionLimits,
    /// HTTPS and `wss://` on the same port instead of HTTP and `ws://`.
    pub tls: Option<TlsFiles>,
    /// How many connections of each kind at once.
    pub caps: Caps,
    /// How long a request head and a hello may take, and an observer stay silent.
    pub deadlines: Deadlines,
    /// The IMU preset the robot's configuration names (`[imu] preset`), announced in every
    /// hello so that clients fit the model that IMU needs.
    pub imu_preset: Option<headcal_core::presets::ImuPreset>,
}

/// What the connection threads share.
pub(crate) struct Shared {
    pub options: ServeOptions,
    pub allowed_origins: Vec<String>,
    pub tls: Option<Arc<rustls::ServerConfig>>,
    pub deadlines: Deadlines,
    /// Connection ids (also the sessions' ids), growing with arrival.
    pub next_connection: AtomicU64,
    /// Connections open now (each holds a thread).
    pub connections: AtomicUsize,
    door: Mutex<Door>,
}

impl Shared {
    /// The admission and the waiting connections' sockets.
    pub fn door(&self) -> MutexGuard<'_, Door> {
        self.door.lock().unwrap_or_else(|e| e.into_inner())
    }
}

/// The admission's rules ([`admission::Admission`]) and what the shell needs to apply them:
/// the sockets of the connections still waiting, to wake one that must give its place up.
pub(crate) struct Door {
    pub admission: Admission,
    waiting: BTreeMap<u64, TcpStream>,
}

impl Door {
    /// Connection `id` arrived; a waiting connection it displaces has its reading side shut,
    /// which wakes its thread to say why and end.
    fn arrive(&mut self, id: u64, sock: &TcpStream) -> Arrival {
        let arrival = self.admission.arrive(id);
        if let Arrival::AdmittedEvicting { evict } = arrival
            && let Some(s) = self.waiting.remove(&evict)
        {
            let _ = s.shutdown(Shutdown::Read);
        }
        if arrival != Arrival::Full
            && let Ok(s) = sock.try_clone()
        {
            self.waiting.insert(id, s);
        }
        arrival
    }

    /// Connection `id`'s hello was accepted as `kind`, if its budget allows.
    pub fn join(&mut self, id: u64, kind: Joining) -> Result<(), JoinRefused> {
        self.admission.join(id, kind)?;
        self.waiting.remove(&id);
        Ok(())
    }

    /// Connection `id` ended (any number of times).
    pub fn leave(&mut self, id: u64) {
        self.admission.leave(id);
        self.waiting.remove(&id);
    }
}

/// A running server.
pub struct Server {
    local: SocketAddr,
    shared: Arc<Shared>,
    hub_tx: mpsc::Sender<hub::ToHub>,
    hub: Option<JoinHandle<hub::Parting>>,
}

impl Server {
    /// Binds, starts the robot thread and the accept loop, and returns at once.
    pub fn start(
        link: Box<dyn HeadLink>,
        faults: Option<FaultHandle>,
        options: ServeOptions,
    ) -> Result<Server, ServeError> {
        let listener = TcpListener::bind(&options.listen).map_err(|source| ServeError::Bind {
            addr: options.listen.clone(),
            source,
        })?;
        let local = listener.local_addr().map_err(|source| ServeError::Bind {
            addr: options.listen.clone(),
            source,
        })?;
        if let Some(dir) = &options.data_dir {
            std::fs::create_dir_all(dir).map_err(|source| ServeError::DataDir {
                path: dir.display().to_string(),
                source,
            })?;
        }
        let tls = match &options.tls {
            Some(files) => Some(tls::server_config(&files.cert, &files.key)?),
            None => None,
        };
        let allowed_origins = own_origins(local, tls.is_some(), &options.allow_origins);
        let (hub_tx, hub_rx) = mpsc::channel();
        let hub_options = HubOptions {
            data_dir: options.data_dir.clone(),
            time_scale: options.time_scale,
            allow_faults: options.allow_faults && faults.is_some(),
            limits: options.limits,
            imu_preset: options.imu_preset,
        };
        let hub = std::thread::Builder::new()
            .name("robot".into())
            .spawn({
                let answers = hub_tx.clone();
                move || hub::run(link, faults, hub_options, hub_rx, answers)
            })
            .map_err(ServeError::Thread)?;
        let shared = Arc::new(Shared {
            deadlines: options.deadlines,
            door: Mutex::new(Door {
                admission: Admission::new(options.caps),
                waiting: BTreeMap::new(),
            }),
            options,
            allowed_origins,
            tls,
            next_connection: AtomicU64::new(1),
            connections: AtomicUsize::new(0),
        });
        let accept_tx = hub_tx.clone();
        let accept_shared = shared.clone();
        edge::start(listener, accept_shared, accept_tx)?;
        Ok(Server {
            local,
            shared,
            hub_tx,
            hub: Some(hub),
        })
    }

    pub fn local_addr(&self) -> SocketAddr {
        self.local
    }

    /// A sender that asks the robot thread to stop the head and shut down (for Ctrl-C).
    pub fn shutdown_handle(&self) -> ShutdownHandle {
        ShutdownHandle(self.hub_tx.clone())
    }

    /// Waits until the robot thread has stopped the head and ended (after a shutdown), then
    /// up to a second for the connections to send their last messages and close. Says how
    /// the head was left: at rest only if the link confirmed the stop.
    pub fn wait(mut self) -> hub::Parting {
        let parting = match self.hub.take().map(JoinHandle::join) {
            Some(Ok(p)) => p,
            Some(Err(_)) => hub::Parting::Unconfirmed("the robot thread panicked".into()),
            None => hub::Parting::Unconfirmed("the robot thread had already ended".into()),
        };
        let deadline = std::time::Instant::now() + std::time::Duration::from_secs(1);
        while self.shared.connections.load(Ordering::SeqCst) > 0
            && std::time::Instant::now() < deadline
        {
            std::thread::sleep(std::time::Duration::from_millis(10));
        }
        parting
    }
}

/// Asks a server to shut down; cheap to clone and callable from a signal handler thread.
#[derive(Clone)]
pub struct ShutdownHandle(mpsc::Sender<hub::ToHub>);

impl ShutdownHandle {
    pub fn shutdown(&self) {
        let _ = self.0.send(hub::ToHub::Shutdown);
    }
}

/// The origins a browser shows for pages served by this bridge.
fn own_origins(local: SocketAddr, tls: bool, extra: &[String]) -> Vec<String> {
    let port = local.port();
    let scheme = if tls { "https" } else { "http" };
    let mut v = vec![
        format!("{scheme}://{local}"),
        format!("{scheme}://127.0.0.1:{port}"),
        format!("{scheme}://localhost:{port}"),
        format!("{scheme}://[::1]:{port}"),
    ];
    v.extend(extra.iter().map(|o| o.trim_end_matches('/').to_string()));
    v
}

/// Answers a connection beyond every budget at once: a 503 in one non-blocking
/// write when there is no TLS (with TLS there is no handshake to answer through: closed).
fn refuse_full(stream: TcpStream, tls: bool) {
    if !tls && stream.set_nonblocking(true).is_ok() {
        let body = "503: the bridge serves as many connections as it can; try again shortly\n";
        let _ = (&stream).write_all(
            format!(
                "HTTP/1.1 503 Service Unavailable\r\nContent-Type: text/plain; charset=utf-8\r\nContent-Length: {}\r\nRetry-After: 1\r\nConnection: close\r\n\r\n{body}",
                body.len()
            )
            .as_bytes(),
        );
        let _ = stream.shutdown(Shutdown::Write);
    }
}
