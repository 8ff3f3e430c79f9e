//! The edge, on the ecosystem's async stack (issue 17.4): one thread runs a tokio runtime
//! with every connection as tasks: hyper for HTTP, tokio-rustls for TLS, tokio-tungstenite
//! for the WebSocket. The robot thread stays a plain thread driving the hub; connections
//! talk to it over channels ([`super::hub::ToHub`], each client's bounded
//! [`super::hub::Outbox`]). The rules are sans-IO and tested apart: the admission
//! ([`super::admission`]), the session machine ([`headcal_hub::Session`]), the Origin check
//! and the console's files ([`super::http`]).

mod conn;
mod ws;

use super::hub::ToHub;
use super::{Arrival, ServeError, Shared};
use std::net::TcpListener;
use std::sync::Arc;
use std::sync::atomic::Ordering;
use std::sync::mpsc::Sender;
use std::time::Instant;

/// The runtime's worker threads, whatever the number of connections.
const EDGE_THREADS: usize = 2;

/// Starts the edge's thread, accepting on `listener` until the process ends.
pub(super) fn start(
    listener: TcpListener,
    shared: Arc<Shared>,
    hub: Sender<ToHub>,
) -> Result<(), ServeError> {
    let runtime = tokio::runtime::Builder::new_multi_thread()
        .worker_threads(EDGE_THREADS)
        .thread_name("edge")
        .enable_all()
        .build()
        .map_err(ServeError::Thread)?;
    listener.set_nonblocking(true).map_err(ServeError::Thread)?;
    std::thread::Builder::new()
        .name("edge".into())
        .spawn(move || runtime.block_on(accept_loop(listener, shared, hub)))
        .map_err(ServeError::Thread)?;
    Ok(())
}

async fn accept_loop(listener: TcpListener, shared: Arc<Shared>, hub: Sender<ToHub>) {
    let Ok(listener) = tokio::net::TcpListener::from_std(listener) else {
        return;
    };
    let tls = shared.tls.clone().map(tokio_rustls::TlsAcceptor::from);
    loop {
        let Ok((stream, _)) = listener.accept().await else {
            // Out of file descriptors, most likely: wait a little rather than spin.
            tokio::time::sleep(std::time::Duration::from_millis(10)).await;
            continue;
        };
        let accepted = Instant::now();
        let id = shared.next_connection.fetch_add(1, Ordering::Relaxed);
        // A handle on the same socket, outside tokio: the admission's to wake a waiting
        // connection it evicts, the robot thread's to cut one, and ours for the answers
        // written outside hyper.
        let Ok(std) = stream.into_std() else { continue };
        if shared.door().arrive(id, &std) == Arrival::Full {
            super::refuse_full(std, shared.tls.is_some());
            continue;
        }
        let (Ok(raw), Ok(stream)) = (std.try_clone(), tokio::net::TcpStream::from_std(std)) else {
            shared.door().leave(id);
            continue;
        };
        shared.connections.fetch_add(1, Ordering::SeqCst);
        let (shared, hub, tls) = (shared.clone(), hub.clone(), tls.clone());
        tokio::spawn(async move {
            conn::serve(id, stream, raw, accepted, shared.clone(), hub, tls).await;
            shared.door().leave(id);
            shared.connections.fetch_sub(1, Ordering::SeqCst);
        });
    }
}
