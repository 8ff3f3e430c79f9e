//! The bridge server: one TCP port for the console's static files (HTTP) and the protocol
//! (WebSocket on `/ws`), one thread per connection, and one robot thread (the [`hub`]) that
//! owns the robot link and every safety rule. Connections never touch the robot: they parse
//! and forward, so a misbehaving client can at worst lose its own connection.

mod http;
mod hub;
mod limits;
mod recorder;
mod session;
mod writer;

pub use hub::HubOptions;
pub use limits::new_token;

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
}

/// Everything `headcal serve` decides before starting.
#[derive(Clone, Debug)]
pub struct ServeOptions {
    pub listen: String,
    /// The console's root: `index.html`, `web/pkg/`, `assets/`.
    pub web_dir: PathBuf,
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
}

/// What the connection threads share (read-only, cheap to clone).
#[derive(Debug)]
pub(crate) struct Shared {
    pub options: ServeOptions,
    pub allowed_origins: Vec<String>,
    pub next_session: AtomicU64,
    /// Connections open now (each holds a thread).
    pub connections: AtomicUsize,
}

/// Connections beyond this are closed at once: each costs a thread.
pub(crate) const MAX_CONNECTIONS: usize = 64;

impl Shared {
    pub fn new_session_id(&self) -> u64 {
        self.next_session.fetch_add(1, Ordering::Relaxed)
    }
}

/// A running server.
pub struct Server {
    local: SocketAddr,
    shared: Arc<Shared>,
    hub_tx: mpsc::Sender<hub::ToHub>,
    hub: Option<JoinHandle<()>>,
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
        let allowed_origins = own_origins(local, &options.allow_origins);
        let (hub_tx, hub_rx) = mpsc::channel();
        let hub_options = HubOptions {
            token: options.token.clone(),
            data_dir: options.data_dir.clone(),
            time_scale: options.time_scale,
            allow_faults: options.allow_faults && faults.is_some(),
            limits: options.limits,
        };
        let hub = std::thread::Builder::new()
            .name("robot".into())
            .spawn(move || hub::run(link, faults, hub_options, hub_rx))
            .map_err(ServeError::Thread)?;
        let shared = Arc::new(Shared {
            options,
            allowed_origins,
            next_session: AtomicU64::new(1),
            connections: AtomicUsize::new(0),
        });
        let accept_tx = hub_tx.clone();
        let accept_shared = shared.clone();
        std::thread::Builder::new()
            .name("accept".into())
            .spawn(move || accept_loop(listener, accept_shared, accept_tx))
            .map_err(ServeError::Thread)?;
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
    /// up to a second for the connections to send their last messages and close.
    pub fn wait(mut self) {
        if let Some(h) = self.hub.take() {
            let _ = h.join();
        }
        let deadline = std::time::Instant::now() + std::time::Duration::from_secs(1);
        while self.shared.connections.load(Ordering::SeqCst) > 0
            && std::time::Instant::now() < deadline
        {
            std::thread::sleep(std::time::Duration::from_millis(10));
        }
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
fn own_origins(local: SocketAddr, extra: &[String]) -> Vec<String> {
    let port = local.port();
    let mut v = vec![
        format!("http://{local}"),
        format!("http://127.0.0.1:{port}"),
        format!("http://localhost:{port}"),
        format!("http://[::1]:{port}"),
    ];
    v.extend(extra.iter().map(|o| o.trim_end_matches('/').to_string()));
    v
}

fn accept_loop(listener: TcpListener, shared: Arc<Shared>, hub: mpsc::Sender<hub::ToHub>) {
    for stream in listener.incoming() {
        let Ok(stream) = stream else { continue };
        if shared.connections.fetch_add(1, Ordering::SeqCst) >= MAX_CONNECTIONS {
            shared.connections.fetch_sub(1, Ordering::SeqCst);
            continue;
        }
        let shared_count = shared.clone();
        let shared = shared.clone();
        let hub = hub.clone();
        let spawned = std::thread::Builder::new()
            .name("conn".into())
            .spawn(move || {
                session::serve_connection(stream, &shared, hub);
                shared.connections.fetch_sub(1, Ordering::SeqCst);
            });
        if spawned.is_err() {
            // Out of threads: the stream was dropped (closed); the server goes on.
            shared_count.connections.fetch_sub(1, Ordering::SeqCst);
        }
    }
}
