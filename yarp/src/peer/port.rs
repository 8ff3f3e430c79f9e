//! One YARP port of the peer: a TCP listener registered with the peer's name server,
//! speaking the binary carrier. An RPC port answers `~d` messages; a streaming port, once
//! a reader sends `~r`, writes its data and waits for an ack after each message.
//!
//! The text carrier is refused and counted, and every request must be byte-for-byte the
//! canonical encoding of what it decodes to (counted as a violation otherwise), so tests
//! can assert the link never speaks anything else.

use super::super::bottle::{self, Generation, ListStyle};
use super::super::carrier::{CMD_DATA_NO_REPLY, Connection, split_command};
use super::super::error::YarpError;
use super::super::name::Contact;
use super::Shared;
use std::net::{TcpListener, TcpStream};
use std::sync::atomic::{AtomicBool, Ordering};
use std::sync::{Arc, Mutex};
use std::thread::JoinHandle;
use std::time::{Duration, Instant};

/// What a port does.
pub enum Service {
    /// The control board's RPC.
    Rpc {
        generation: Generation,
        style: ListStyle,
    },
    /// A stream: every `period`, `make` gives an optional envelope and a Bottle's bytes.
    Stream { period: Duration, make: Make },
}

/// Makes one stream message: an optional envelope and the Bottle's bytes. It takes the
/// robot's lock itself ([`Shared::with_robot`]) for as short as it can: a camera renders
/// outside it.
pub type Make = Box<dyn Fn(&Shared) -> (Option<String>, Vec<u8>) + Send + Sync>;

const POLL: Duration = Duration::from_millis(5);
const IO_TIMEOUT: Duration = Duration::from_secs(2);

pub struct PortServer {
    pub name: String,
    alive: Arc<AtomicBool>,
    conns: Arc<Mutex<Vec<TcpStream>>>,
    thread: Option<JoinHandle<()>>,
}

impl PortServer {
    /// Opens the port on an ephemeral local TCP port and registers it.
    pub fn open(name: &str, service: Service, shared: Arc<Shared>) -> std::io::Result<PortServer> {
        let listener = TcpListener::bind("127.0.0.1:0")?;
        listener.set_nonblocking(true)?;
        let port = listener.local_addr()?.port();
        shared.register(Contact {
            name: name.to_string(),
            host: "127.0.0.1".into(),
            port,
            carrier: "tcp".into(),
        });
        let alive = Arc::new(AtomicBool::new(true));
        let conns = Arc::new(Mutex::new(Vec::new()));
        let service = Arc::new(service);
        let (a, c, n) = (Arc::clone(&alive), Arc::clone(&conns), name.to_string());
        let thread = std::thread::spawn(move || {
            while a.load(Ordering::SeqCst) {
                match listener.accept() {
                    Ok((s, _)) => {
                        let _ = s.set_nonblocking(false);
                        if let Ok(clone) = s.try_clone() {
                            c.lock().unwrap_or_else(|p| p.into_inner()).push(clone);
                        }
                        let (a2, sv, sh, n2) = (
                            Arc::clone(&a),
                            Arc::clone(&service),
                            Arc::clone(&shared),
                            n.clone(),
                        );
                        std::thread::spawn(move || serve(s, &n2, &sv, &sh, &a2));
                    }
                    Err(_) => std::thread::sleep(POLL),
                }
            }
        });
        Ok(PortServer {
            name: name.to_string(),
            alive,
            conns,
            thread: Some(thread),
        })
    }

    /// The port disappears: unregistered, its listener closed, its connections cut.
    pub fn vanish(&mut self, shared: &Shared) {
        self.alive.store(false, Ordering::SeqCst);
        shared.unregister(&self.name);
        for c in self
            .conns
            .lock()
            .unwrap_or_else(|p| p.into_inner())
            .drain(..)
        {
            let _ = c.shutdown(std::net::Shutdown::Both);
        }
        if let Some(t) = self.thread.take() {
            let _ = t.join();
        }
    }
}

fn serve(stream: TcpStream, name: &str, service: &Service, shared: &Shared, alive: &AtomicBool) {
    let mut conn = match Connection::accept(stream, name, IO_TIMEOUT) {
        Ok((c, _client)) => c,
        Err(_) => {
            shared.count_bad_handshake();
            return;
        }
    };
    while alive.load(Ordering::SeqCst) {
        let payload = match conn.read_message(Instant::now() + Duration::from_millis(200)) {
            Ok(p) => p,
            Err(YarpError::Timeout { .. }) => continue,
            Err(_) => return,
        };
        let Ok((cmd, body)) = split_command(&payload) else {
            shared.count_violation();
            return;
        };
        let ok = match (cmd.key, service) {
            (b'd' | b'D', Service::Rpc { generation, style }) => answer(
                &mut conn,
                body,
                cmd.key == b'd',
                *generation,
                *style,
                shared,
                alive,
            ),
            (b'r', Service::Stream { period, make }) => {
                if conn.send_ack(IO_TIMEOUT).is_ok() {
                    write_stream(&mut conn, name, *period, make, shared, alive);
                }
                return;
            }
            _ => conn.send_ack(IO_TIMEOUT).is_ok(),
        };
        if !ok {
            return;
        }
    }
}

fn answer(
    conn: &mut Connection,
    body: &[u8],
    reply_wanted: bool,
    generation: Generation,
    style: ListStyle,
    shared: &Shared,
    alive: &AtomicBool,
) -> bool {
    let Ok(req) = bottle::decode(body, generation) else {
        shared.count_violation();
        return false;
    };
    if bottle::encode(&req, generation, style) != body {
        shared.count_violation();
    }
    let reply = shared.handle(generation, &req, body);
    // A slow robot: the reply comes late (or, with a long delay, never).
    let until = Instant::now() + shared.reply_delay();
    while Instant::now() < until {
        if !alive.load(Ordering::SeqCst) {
            return false;
        }
        std::thread::sleep(POLL);
    }
    // A call the board cannot read gets no reply, only the ack (YARP 4.0.0:
    // `read() Command failed`).
    if let (true, Some((reply, reply_style))) = (reply_wanted, reply) {
        let bytes = bottle::encode(&reply, generation, reply_style);
        if conn.send_raw(&bytes, IO_TIMEOUT).is_err() {
            return false;
        }
    }
    conn.send_ack(IO_TIMEOUT).is_ok()
}

fn write_stream(
    conn: &mut Connection,
    name: &str,
    period: Duration,
    make: &Make,
    shared: &Shared,
    alive: &AtomicBool,
) {
    let mut next = Instant::now();
    while alive.load(Ordering::SeqCst) {
        if !shared.is_silent(name) {
            let (envelope, body) = make(shared);
            let sent = match envelope {
                // PortCore::sendHelper: `PortCommand('\0', "D <envelope>")`.
                Some(env) => {
                    let text = format!("D {env}\0");
                    let mut header = (text.len() as i32).to_le_bytes().to_vec();
                    header.extend([b'~', 0, 0, 1]);
                    conn.send_message(&[&header, text.as_bytes(), &body], IO_TIMEOUT)
                }
                None => conn.send_message(&[&CMD_DATA_NO_REPLY, &body], IO_TIMEOUT),
            };
            if sent.is_err() || conn.read_ack(Instant::now() + IO_TIMEOUT).is_err() {
                return;
            }
        }
        next += period;
        let now = Instant::now();
        if next > now {
            std::thread::sleep(next - now);
        } else {
            next = now;
        }
    }
}
