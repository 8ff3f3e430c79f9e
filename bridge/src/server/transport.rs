//! A connection's bytes, plain TCP or TLS, in the two phases of a connection:
//! - the HTTP phase ([`HttpStream`]): one thread reads a request head and writes an answer,
//!   blocking, every read bounded by the connection's deadline ([`TimedSocket`]);
//! - the WebSocket phase ([`Wire`]): one `tungstenite::WebSocket<Wire>` per connection, the
//!   single encoder and decoder of its frames. Its input is what the connection's reading
//!   thread took off the socket and [`Wire::feed`]s in; its output (encrypted when there is
//!   TLS) collects in memory until the writing thread [`Wire::take_output`]s it and writes
//!   it to the socket, outside the WebSocket's lock: no thread ever waits on a slow peer
//!   while holding it, so the reading thread always gets to the next frame (a `stop`).

use rustls::ServerConnection;
use std::collections::VecDeque;
use std::io::{self, ErrorKind, Read, Write};
use std::net::{Shutdown, TcpStream};
use std::time::{Duration, Instant};

/// How long one write may block before the peer counts as gone (it stopped reading).
pub const WRITE_TIMEOUT: Duration = Duration::from_secs(5);

/// A socket whose reads end at a deadline: each read waits at most until then, and a read
/// at or after it fails with `TimedOut`, however the peer trickles its bytes. Under TLS too:
/// the handshake's reads go through here.
#[derive(Debug)]
pub struct TimedSocket {
    pub sock: TcpStream,
    /// `None`: reads wait as long as the socket's own timeout says.
    deadline: Option<Instant>,
}

impl TimedSocket {
    pub fn new(sock: TcpStream, deadline: Instant) -> Self {
        let _ = sock.set_write_timeout(Some(WRITE_TIMEOUT));
        TimedSocket {
            sock,
            deadline: Some(deadline),
        }
    }

    pub fn set_deadline(&mut self, deadline: Instant) {
        self.deadline = Some(deadline);
    }

    /// Sets the socket's read timeout to what is left before the deadline; `TimedOut` when
    /// nothing is.
    pub fn arm(&self) -> io::Result<()> {
        if let Some(d) = self.deadline {
            let left = d.saturating_duration_since(Instant::now());
            if left.is_zero() {
                return Err(io::Error::new(ErrorKind::TimedOut, "deadline passed"));
            }
            self.sock.set_read_timeout(Some(left))?;
        }
        Ok(())
    }
}

impl Read for TimedSocket {
    fn read(&mut self, buf: &mut [u8]) -> io::Result<usize> {
        self.arm()?;
        self.sock.read(buf)
    }
}

impl Write for TimedSocket {
    fn write(&mut self, buf: &[u8]) -> io::Result<usize> {
        self.sock.write(buf)
    }

    fn flush(&mut self) -> io::Result<()> {
        self.sock.flush()
    }
}

/// The stream of the HTTP phase: plain, or TLS over the same timed socket.
pub enum HttpStream {
    Plain(TimedSocket),
    Tls(Box<rustls::StreamOwned<ServerConnection, TimedSocket>>),
}

impl HttpStream {
    fn timed(&mut self) -> &mut TimedSocket {
        match self {
            HttpStream::Plain(s) => s,
            HttpStream::Tls(s) => &mut s.sock,
        }
    }

    pub fn set_deadline(&mut self, deadline: Instant) {
        self.timed().set_deadline(deadline);
    }

    /// The TCP socket under it.
    pub fn socket(&self) -> &TcpStream {
        match self {
            HttpStream::Plain(s) => &s.sock,
            HttpStream::Tls(s) => &s.sock.sock,
        }
    }

    /// Ends our side of the exchange: TLS's close_notify (when there is TLS), then TCP's FIN.
    pub fn shutdown_write(&mut self) {
        if let HttpStream::Tls(s) = self {
            s.conn.send_close_notify();
            let _ = s.flush();
        }
        let _ = self.socket().shutdown(Shutdown::Write);
    }

    /// The WebSocket phase's stream, with whatever the peer already sent after the head
    /// (`early`, and under TLS what rustls decrypted but nobody read yet).
    pub fn into_wire(self, early: Vec<u8>) -> io::Result<Wire> {
        let mut wire = match self {
            HttpStream::Plain(s) => Wire {
                input: VecDeque::from(early),
                ended: false,
                output: Vec::new(),
                tls: None,
                sock: s.sock,
            },
            HttpStream::Tls(s) => {
                let rustls::StreamOwned { conn, sock } = *s;
                Wire {
                    input: VecDeque::from(early),
                    ended: false,
                    output: Vec::new(),
                    tls: Some(Box::new(conn)),
                    sock: sock.sock,
                }
            }
        };
        wire.socket().set_read_timeout(None)?;
        wire.drain_plaintext()?;
        Ok(wire)
    }
}

impl Read for HttpStream {
    fn read(&mut self, buf: &mut [u8]) -> io::Result<usize> {
        match self {
            HttpStream::Plain(s) => s.read(buf),
            HttpStream::Tls(s) => s.read(buf),
        }
    }
}

impl Write for HttpStream {
    fn write(&mut self, buf: &[u8]) -> io::Result<usize> {
        match self {
            HttpStream::Plain(s) => s.write(buf),
            HttpStream::Tls(s) => s.write(buf),
        }
    }

    fn flush(&mut self) -> io::Result<()> {
        match self {
            HttpStream::Plain(s) => s.flush(),
            HttpStream::Tls(s) => s.flush(),
        }
    }
}

/// The WebSocket phase's stream (see the module's doc). Reading gives what was fed and then
/// `WouldBlock` (tungstenite keeps a partial frame for the next call), or the end once the
/// peer ended its side; writing never blocks: the bytes for the socket collect in order
/// until taken.
pub struct Wire {
    input: VecDeque<u8>,
    /// The peer ended its side (TCP FIN or TLS close_notify): after `input`, the end.
    ended: bool,
    /// Bytes for the socket, in order (TLS records when there is TLS).
    output: Vec<u8>,
    tls: Option<Box<ServerConnection>>,
    /// The TCP socket under it (never written here).
    sock: TcpStream,
}

impl Wire {
    /// The TCP socket under it.
    pub fn socket(&self) -> &TcpStream {
        &self.sock
    }

    /// The bytes for the socket queued so far, oldest first.
    pub fn take_output(&mut self) -> Vec<u8> {
        std::mem::take(&mut self.output)
    }

    /// Whether bytes wait to be written to the socket.
    pub fn has_output(&self) -> bool {
        !self.output.is_empty()
    }

    /// Takes bytes the reading thread received from the socket. Under TLS they are
    /// decrypted here; a TLS error (a forged or garbled record) is an `InvalidData` error and
    /// the connection's end.
    pub fn feed(&mut self, mut bytes: &[u8]) -> io::Result<()> {
        if self.tls.is_none() {
            self.input.extend(bytes);
            return Ok(());
        }
        while !bytes.is_empty() {
            if let Some(conn) = self.tls.as_mut() {
                conn.read_tls(&mut bytes)?;
                conn.process_new_packets()
                    .map_err(|e| io::Error::new(ErrorKind::InvalidData, e))?;
            }
            self.drain_plaintext()?;
        }
        // Alerts, key updates: whatever TLS has to say goes out too.
        self.seal();
        Ok(())
    }

    /// The peer ended its side of the TCP connection.
    pub fn end(&mut self) {
        self.ended = true;
    }

    fn drain_plaintext(&mut self) -> io::Result<()> {
        let Some(conn) = self.tls.as_mut() else {
            return Ok(());
        };
        let mut chunk = [0u8; 4096];
        loop {
            match conn.reader().read(&mut chunk) {
                Ok(0) => {
                    self.ended = true;
                    return Ok(());
                }
                Ok(n) => self.input.extend(&chunk[..n]),
                Err(e) if e.kind() == ErrorKind::WouldBlock => return Ok(()),
                Err(e) => return Err(e),
            }
        }
    }

    /// Moves TLS's records for the socket into the output.
    fn seal(&mut self) {
        if let Some(conn) = self.tls.as_mut() {
            while conn.wants_write() {
                // Writing into a Vec cannot fail.
                let _ = conn.write_tls(&mut self.output);
            }
        }
    }

    /// Queues the end of our side's TLS (close_notify); TCP's FIN is the caller's, once the
    /// output is written.
    pub fn close_tls(&mut self) {
        if let Some(conn) = self.tls.as_mut() {
            conn.send_close_notify();
        }
        self.seal();
    }
}

impl Read for Wire {
    fn read(&mut self, buf: &mut [u8]) -> io::Result<usize> {
        if self.input.is_empty() {
            return if self.ended {
                Ok(0)
            } else {
                Err(ErrorKind::WouldBlock.into())
            };
        }
        self.input.read(buf)
    }
}

impl Write for Wire {
    fn write(&mut self, buf: &[u8]) -> io::Result<usize> {
        let Some(conn) = self.tls.as_mut() else {
            self.output.extend_from_slice(buf);
            return Ok(buf.len());
        };
        // rustls takes what fits in its buffer; sealed into records at once, it is empty
        // again for the rest.
        let mut done = 0;
        while done < buf.len() {
            let n = conn.writer().write(&buf[done..])?;
            while conn.wants_write() {
                let _ = conn.write_tls(&mut self.output);
            }
            if n == 0 {
                return Err(io::Error::new(ErrorKind::WriteZero, "TLS took nothing"));
            }
            done += n;
        }
        Ok(done)
    }

    fn flush(&mut self) -> io::Result<()> {
        self.seal();
        Ok(())
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use std::net::TcpListener;

    fn pair() -> (TcpStream, TcpStream) {
        let l = TcpListener::bind("127.0.0.1:0").unwrap();
        let a = TcpStream::connect(l.local_addr().unwrap()).unwrap();
        let (b, _) = l.accept().unwrap();
        (a, b)
    }

    #[test]
    fn a_plain_wire_gives_what_was_fed_then_would_block_then_the_end() {
        let (_peer, sock) = pair();
        let stream = HttpStream::Plain(TimedSocket::new(sock, Instant::now() + SECS));
        let mut wire = stream.into_wire(b"ab".to_vec()).unwrap();
        wire.write_all(b"out").unwrap();
        assert_eq!(wire.take_output(), b"out");
        assert!(!wire.has_output());
        wire.feed(b"cd").unwrap();
        let mut buf = [0u8; 8];
        assert_eq!(wire.read(&mut buf).unwrap(), 4);
        assert_eq!(&buf[..4], b"abcd");
        assert_eq!(
            wire.read(&mut buf).unwrap_err().kind(),
            ErrorKind::WouldBlock
        );
        wire.end();
        assert_eq!(wire.read(&mut buf).unwrap(), 0);
    }

    const SECS: Duration = Duration::from_secs(1);

    #[test]
    fn a_timed_socket_stops_reading_at_its_deadline_whatever_trickles_in() {
        let (mut peer, sock) = pair();
        let mut s = TimedSocket::new(sock, Instant::now() + Duration::from_millis(300));
        let start = Instant::now();
        let trickle = std::thread::spawn(move || {
            for _ in 0..20 {
                if peer.write_all(b"x").is_err() {
                    break;
                }
                std::thread::sleep(Duration::from_millis(50));
            }
        });
        let mut buf = [0u8; 1];
        let err = loop {
            match s.read(&mut buf) {
                Ok(n) => assert!(n <= 1),
                Err(e) => break e,
            }
        };
        assert!(matches!(
            err.kind(),
            ErrorKind::TimedOut | ErrorKind::WouldBlock
        ));
        let took = start.elapsed();
        assert!(
            took >= Duration::from_millis(300) && took < Duration::from_millis(600),
            "{took:?}"
        );
        trickle.join().unwrap();
    }
}
