//! The writing half of a WebSocket connection. Each connection has a reader thread (the
//! session, blocked in `read` so it wakes the moment a frame arrives) and this writer thread
//! (blocked on the outbox, so it wakes the moment a reply is queued). Everything written to
//! the socket goes through the writer, in order: the robot thread's messages, and whatever the
//! reader's WebSocket writes (error replies, pongs, close frames) via [`Duplex`].

use super::hub::Outgoing;
use std::io::{Read, Write};
use std::net::{Shutdown, TcpStream};
use std::sync::Arc;
use std::sync::atomic::{AtomicBool, Ordering};
use std::sync::mpsc::{Receiver, SyncSender};
use std::time::Duration;

/// The reader's stream: reads from the socket, writes into the writer's queue.
pub struct Duplex {
    pub stream: TcpStream,
    pub out: SyncSender<Outgoing>,
}

impl Read for Duplex {
    fn read(&mut self, buf: &mut [u8]) -> std::io::Result<usize> {
        self.stream.read(buf)
    }
}

impl Write for Duplex {
    fn write(&mut self, buf: &[u8]) -> std::io::Result<usize> {
        self.out
            .send(Outgoing::Raw(buf.to_vec()))
            .map_err(|_| std::io::Error::new(std::io::ErrorKind::BrokenPipe, "writer ended"))?;
        Ok(buf.len())
    }

    fn flush(&mut self) -> std::io::Result<()> {
        Ok(())
    }
}

/// An unmasked server-to-client frame (RFC 6455 §5.2): FIN, the opcode, the length.
pub fn encode_frame(opcode: u8, payload: &[u8]) -> Vec<u8> {
    let n = payload.len();
    let mut v = Vec::with_capacity(n + 10);
    v.push(0x80 | opcode);
    if n < 126 {
        v.push(n as u8);
    } else if n <= 0xFFFF {
        v.push(126);
        v.extend_from_slice(&(n as u16).to_be_bytes());
    } else {
        v.push(127);
        v.extend_from_slice(&(n as u64).to_be_bytes());
    }
    v.extend_from_slice(payload);
    v
}

const OP_TEXT: u8 = 0x1;
const OP_CLOSE: u8 = 0x8;
/// WebSocket close code "going away".
const CLOSE_AWAY: u16 = 1001;

/// Writes the outbox to the socket until every sender is gone or a write fails. On
/// `Close`, sends a close frame, sets `closing` and gives the reader a second to finish.
pub fn run(mut stream: TcpStream, outbox: Receiver<Outgoing>, closing: Arc<AtomicBool>) {
    while let Ok(item) = outbox.recv() {
        let ok = match item {
            Outgoing::Text(_) if closing.load(Ordering::SeqCst) => Ok(()),
            Outgoing::Text(t) => stream.write_all(&encode_frame(OP_TEXT, t.as_bytes())),
            // After our close frame nothing more may go out (the reader's WebSocket would
            // answer the peer's close reply with a second close frame).
            Outgoing::Raw(_) if closing.load(Ordering::SeqCst) => Ok(()),
            Outgoing::Raw(bytes) => stream.write_all(&bytes),
            Outgoing::Close(why) => {
                let mut payload = CLOSE_AWAY.to_be_bytes().to_vec();
                payload.extend_from_slice(&why.as_bytes()[..why.len().min(120)]);
                let r = stream.write_all(&encode_frame(OP_CLOSE, &payload));
                closing.store(true, Ordering::SeqCst);
                let _ = stream.set_read_timeout(Some(Duration::from_secs(1)));
                r
            }
        };
        if ok.is_err() {
            // The peer is gone or stuck: wake the reader so the session ends.
            let _ = stream.shutdown(Shutdown::Both);
            break;
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn frame_lengths_use_the_three_encodings() {
        assert_eq!(encode_frame(1, b"hi"), vec![0x81, 2, b'h', b'i']);
        let f = encode_frame(1, &[0u8; 300]);
        assert_eq!(&f[..4], &[0x81, 126, 1, 44]);
        let f = encode_frame(1, &vec![0u8; 70_000]);
        assert_eq!(f[1], 127);
        assert_eq!(u64::from_be_bytes(f[2..10].try_into().unwrap()), 70_000);
        assert_eq!(f.len(), 70_010);
    }
}
