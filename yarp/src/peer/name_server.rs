//! The peer's name server: answers `NAME_SERVER query <port>` lines as YARP's does, then
//! closes the connection.

use super::super::name::{END_OF_MESSAGE, registration_reply};
use super::Shared;
use std::io::{BufRead, BufReader, Write};
use std::net::{SocketAddr, TcpListener};
use std::sync::Arc;
use std::sync::atomic::{AtomicBool, Ordering};
use std::thread::JoinHandle;
use std::time::Duration;

pub struct NameServer {
    pub addr: SocketAddr,
    alive: Arc<AtomicBool>,
    thread: Option<JoinHandle<()>>,
}

impl NameServer {
    pub fn start(port: u16, shared: Arc<Shared>) -> std::io::Result<NameServer> {
        let listener = TcpListener::bind(("127.0.0.1", port))?;
        listener.set_nonblocking(true)?;
        let addr = listener.local_addr()?;
        let alive = Arc::new(AtomicBool::new(true));
        let a = Arc::clone(&alive);
        let thread = std::thread::spawn(move || {
            while a.load(Ordering::SeqCst) {
                let Ok((s, _)) = listener.accept() else {
                    std::thread::sleep(Duration::from_millis(5));
                    continue;
                };
                let _ = s.set_nonblocking(false);
                let _ = s.set_read_timeout(Some(Duration::from_secs(2)));
                let mut line = String::new();
                let mut reader = BufReader::new(&s);
                if reader.read_line(&mut line).is_err() {
                    continue;
                }
                let words: Vec<&str> = line.split_whitespace().collect();
                let reply = match words.as_slice() {
                    ["NAME_SERVER", "query", name] => shared
                        .lookup(name)
                        .map(|c| registration_reply(&c))
                        .unwrap_or_else(|| format!("{END_OF_MESSAGE}\r\n")),
                    _ => format!("{END_OF_MESSAGE}\r\n"),
                };
                let mut w = &s;
                let _ = w.write_all(reply.as_bytes());
            }
        });
        Ok(NameServer {
            addr,
            alive,
            thread: Some(thread),
        })
    }

    pub fn stop(&mut self) {
        self.alive.store(false, Ordering::SeqCst);
        if let Some(t) = self.thread.take() {
            let _ = t.join();
        }
    }
}
