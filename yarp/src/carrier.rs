//! YARP's binary `tcp` carrier (`doc/yarp_protocol.dox`, "The tcp carrier";
//! `AbstractCarrier.cpp`, `TcpCarrier.cpp`, `PortCommand.cpp`), both sides of it.
//!
//! Only this carrier is ever spoken: over YARP's text carrier, thrift RPC services hang
//! and a text-mode reader on a streaming port crashes the robot's writing process (issue 5,
//! observed on YARP 3.12 and 4.0). Nothing here can produce the text carrier's `CONNECT `.
//!
//! - Handshake: the 8-byte protocol specifier (`YA\xe4\x1e\0\0RP` with acks, the `tcp`
//!   carrier; `YA\x64\x1e\0\0RP` without, `fast_tcp`), then an int32 LE of the sender
//!   name's length + 1, the name and a NUL. The receiver answers `YA <u16 port> \0\0 RP`.
//! - Message: `YA\x0a\0\0\0RP` (an index of 10 bytes follows), `[n, 1, 0xff x 8]`, n int32
//!   block lengths, an int32 0 (reply length), then the n blocks. The first block is a port
//!   command: `[int32 len, '~', ch, 0, 1]` (`~d` data expecting a reply, `~D` data without,
//!   `~r` "reverse this connection into a reader"); with `ch = 0` a NUL-terminated text of
//!   `len` bytes follows (`"d <envelope>"` when the writer stamps its data).
//! - An RPC reply is the reply Bottle's bytes with no index (`Carrier::reply`), then the
//!   ack. An ack is `YA <int32 n> RP` and n extra bytes; the receiver of each message sends
//!   one when the connection asked for acks.

use super::error::YarpError;
use std::io::{Read, Write};
use std::net::{SocketAddr, TcpStream};
use std::time::{Duration, Instant};

/// The `tcp` carrier's specifier, with acknowledgements (7777 + 3 + 128, LE).
pub const SPEC_TCP_ACK: [u8; 8] = *b"YA\xe4\x1e\x00\x00RP";
/// The `fast_tcp` carrier's specifier, without acknowledgements (7777 + 3, LE).
pub const SPEC_TCP_NO_ACK: [u8; 8] = *b"YA\x64\x1e\x00\x00RP";
/// The text carrier's specifier. Never sent; the test peer watches for it.
pub const SPEC_TEXT: [u8; 8] = *b"CONNECT ";

/// Port command: data for the port's owner, a reply expected.
pub const CMD_DATA: [u8; 8] = [0, 0, 0, 0, b'~', b'd', 0, 1];
/// Port command: data, no reply expected (what a streaming writer sends).
pub const CMD_DATA_NO_REPLY: [u8; 8] = [0, 0, 0, 0, b'~', b'D', 0, 1];
/// Port command: turn this connection around, the port writes its output to us.
pub const CMD_REVERSE: [u8; 8] = [0, 0, 0, 0, b'~', b'r', 0, 1];

/// Largest message or reply accepted from a peer (a 6-joint state or an IMU bottle is
/// well under 1 KiB; this only stops a broken peer from exhausting memory).
pub const MAX_MESSAGE_BYTES: usize = 1 << 20;
/// Longest sender name accepted (YARP itself caps it at 1000).
const MAX_NAME_BYTES: usize = 1000;

/// `YA <int32 LE> RP`: how the carrier frames numbers.
pub fn yarp_number(n: i32) -> [u8; 8] {
    let b = n.to_le_bytes();
    [b'Y', b'A', b[0], b[1], b[2], b[3], b'R', b'P']
}

/// The number in `YA <int32> RP`, or `None` if the 8 bytes are not so framed.
pub fn parse_yarp_number(h: &[u8; 8]) -> Option<i32> {
    (h[0] == b'Y' && h[1] == b'A' && h[6] == b'R' && h[7] == b'P')
        .then(|| i32::from_le_bytes([h[2], h[3], h[4], h[5]]))
}

/// The sender-name part of the handshake: int32 LE length + 1, the name, NUL.
pub fn sender_name(name: &str) -> Vec<u8> {
    let mut out = Vec::with_capacity(name.len() + 5);
    out.extend_from_slice(&(name.len() as i32 + 1).to_le_bytes());
    out.extend_from_slice(name.as_bytes());
    out.push(0);
    out
}

/// A whole message: the index and the blocks.
pub fn encode_message(blocks: &[&[u8]]) -> Vec<u8> {
    let mut out = Vec::new();
    out.extend_from_slice(&yarp_number(10));
    out.push(blocks.len() as u8);
    out.push(1);
    out.extend_from_slice(&[0xff; 8]);
    for b in blocks {
        out.extend_from_slice(&(b.len() as i32).to_le_bytes());
    }
    out.extend_from_slice(&0i32.to_le_bytes());
    for b in blocks {
        out.extend_from_slice(b);
    }
    out
}

/// A port command read from the start of a message's payload.
#[derive(Clone, Debug, PartialEq, Eq)]
pub struct PortCommand {
    /// `d`, `D`, `r`, ... (for `ch = 0` commands, the text's first character).
    pub key: u8,
    /// The text after the header, for `ch = 0` commands (`"d <envelope>"`), else empty.
    pub text: String,
}

/// Why a message's payload does not start with a port command: the sender does not speak
/// YARP's binary carrier as `PortCommand.cpp` writes it (the peer's fault).
#[derive(Clone, Debug, PartialEq, Eq, thiserror::Error)]
pub enum CommandError {
    /// Fewer than the 8 bytes of a port command's header.
    #[error("message of {0} bytes has no port command (8 bytes at least)")]
    TooShort(usize),
    /// The header's fifth byte is not `~`.
    #[error("port command header {0:02x?} lacks '~'")]
    NoTilde([u8; 8]),
    /// A text command (`ch = 0`) whose text has no terminating NUL.
    #[error("port command text is not NUL-terminated")]
    Unterminated,
}

/// Splits a message payload into its port command and the bytes after it.
pub fn split_command(payload: &[u8]) -> Result<(PortCommand, &[u8]), CommandError> {
    let Some(header) = payload.get(..8) else {
        return Err(CommandError::TooShort(payload.len()));
    };
    if header[4] != b'~' {
        let mut h = [0; 8];
        h.copy_from_slice(header);
        return Err(CommandError::NoTilde(h));
    }
    let rest = &payload[8..];
    if header[5] != 0 {
        return Ok((
            PortCommand {
                key: header[5],
                text: String::new(),
            },
            rest,
        ));
    }
    // `ch = 0`: NUL-terminated text follows (PortCommand::read, `expectText('\0')`).
    let Some(nul) = rest.iter().position(|&b| b == 0) else {
        return Err(CommandError::Unterminated);
    };
    let text = String::from_utf8_lossy(&rest[..nul]).into_owned();
    let key = text.bytes().next().unwrap_or(0);
    Ok((PortCommand { key, text }, &rest[nul + 1..]))
}

/// One side of a binary-carrier connection, with a read buffer and deadlines. Every read
/// has a deadline: a peer that stops talking is a [`YarpError::Timeout`], never a hang.
pub struct Connection {
    stream: TcpStream,
    buf: Vec<u8>,
    /// What this connection is, for error messages (`/icub/head/rpc:i`).
    what: String,
    acks: bool,
}

impl Connection {
    /// Connects to a port as `own_name` over the `tcp` carrier with acknowledgements.
    pub fn connect(
        addr: SocketAddr,
        what: &str,
        own_name: &str,
        timeout: Duration,
    ) -> Result<Connection, YarpError> {
        let stream =
            TcpStream::connect_timeout(&addr, timeout).map_err(|e| YarpError::Unreachable {
                what: format!("{what} at {addr}"),
                reason: e.to_string(),
            })?;
        let _ = stream.set_nodelay(true);
        let mut c = Connection {
            stream,
            buf: Vec::new(),
            what: what.to_string(),
            acks: true,
        };
        let mut hello = SPEC_TCP_ACK.to_vec();
        hello.extend(sender_name(own_name));
        c.write_all(&hello, timeout)?;
        let reply = c.read_array::<8>(Instant::now() + timeout)?;
        if parse_yarp_number(&reply).is_none() {
            return Err(YarpError::protocol(
                what,
                format!("handshake reply {reply:02x?} is not YA..RP"),
            ));
        }
        Ok(c)
    }

    /// Accepts the handshake on a connection a client opened to us (the test peer's side).
    /// Returns the connection and the client's name. The text carrier is refused.
    pub fn accept(
        stream: TcpStream,
        what: &str,
        timeout: Duration,
    ) -> Result<(Connection, String), YarpError> {
        let _ = stream.set_nodelay(true);
        let local_port = stream.local_addr().map(|a| a.port()).unwrap_or(0);
        let mut c = Connection {
            stream,
            buf: Vec::new(),
            what: what.to_string(),
            acks: true,
        };
        let deadline = Instant::now() + timeout;
        let spec = c.read_array::<8>(deadline)?;
        c.acks = match spec {
            SPEC_TCP_ACK => true,
            SPEC_TCP_NO_ACK => false,
            SPEC_TEXT => return Err(YarpError::protocol(what, "text carrier (CONNECT) refused")),
            other => {
                return Err(YarpError::protocol(
                    what,
                    format!("unknown carrier specifier {other:02x?}"),
                ));
            }
        };
        let len = i32::from_le_bytes(c.read_array::<4>(deadline)?);
        if len < 1 || len as usize > MAX_NAME_BYTES {
            return Err(YarpError::protocol(
                what,
                format!("sender name length {len}"),
            ));
        }
        let name = c.read_exact(len as usize, deadline)?;
        let name = String::from_utf8_lossy(name.strip_suffix(&[0]).unwrap_or(&name)).into_owned();
        let p = local_port.to_le_bytes();
        c.write_all(&[b'Y', b'A', p[0], p[1], 0, 0, b'R', b'P'], timeout)?;
        Ok((c, name))
    }

    /// What this connection is, for messages (`/icub/head/rpc:i`).
    pub fn what(&self) -> &str {
        &self.what
    }

    /// Sends a message made of `blocks`.
    pub fn send_message(&mut self, blocks: &[&[u8]], timeout: Duration) -> Result<(), YarpError> {
        self.write_all(&encode_message(blocks), timeout)
    }

    /// Sends raw bytes (an RPC reply Bottle: no index).
    pub fn send_raw(&mut self, bytes: &[u8], timeout: Duration) -> Result<(), YarpError> {
        self.write_all(bytes, timeout)
    }

    /// Sends an acknowledgement, if this connection uses them.
    pub fn send_ack(&mut self, timeout: Duration) -> Result<(), YarpError> {
        if self.acks {
            self.write_all(&yarp_number(0), timeout)?;
        }
        Ok(())
    }

    /// Reads an acknowledgement (`YA <n> RP` and n bytes), if this connection uses them.
    pub fn read_ack(&mut self, deadline: Instant) -> Result<(), YarpError> {
        if !self.acks {
            return Ok(());
        }
        let h = self.read_array::<8>(deadline)?;
        let n = parse_yarp_number(&h)
            .filter(|&n| n >= 0 && (n as usize) <= MAX_MESSAGE_BYTES)
            .ok_or_else(|| YarpError::protocol(&self.what, format!("bad ack {h:02x?}")))?;
        self.read_exact(n as usize, deadline)?;
        Ok(())
    }

    /// Reads one message and returns its payload (the blocks, concatenated).
    pub fn read_message(&mut self, deadline: Instant) -> Result<Vec<u8>, YarpError> {
        let h = self.read_array::<8>(deadline)?;
        if parse_yarp_number(&h) != Some(10) {
            return Err(YarpError::protocol(
                &self.what,
                format!("message index header {h:02x?} is not YA 10 RP"),
            ));
        }
        let index = self.read_array::<10>(deadline)?;
        let blocks = usize::from(index[0]) + usize::from(index[1]);
        let mut total = 0usize;
        for _ in 0..blocks {
            let len = i32::from_le_bytes(self.read_array::<4>(deadline)?);
            if len < 0 {
                return Err(YarpError::protocol(
                    &self.what,
                    format!("block length {len}"),
                ));
            }
            total = total.saturating_add(len as usize);
        }
        if total > MAX_MESSAGE_BYTES {
            return Err(YarpError::protocol(
                &self.what,
                format!("message of {total} bytes is too large"),
            ));
        }
        self.read_exact(total, deadline)
    }

    /// Reads an RPC reply Bottle. It comes with no length, so bytes are read until they
    /// decode as one complete Bottle; what follows it (the ack) stays buffered.
    ///
    /// A board that could not read the call answers with the ack alone (`YA 0 RP`): that
    /// ack is consumed and the answer is [`YarpError::NoAnswer`], not a malformed reply
    /// (a Bottle never starts with `YA`: its first tag would be 16729, no YARP tag).
    pub fn read_reply(
        &mut self,
        generation: super::bottle::Generation,
        deadline: Instant,
    ) -> Result<Vec<super::bottle::Value>, YarpError> {
        loop {
            if self.acks && self.buf.starts_with(b"YA") {
                if self.buf.len() < 8 {
                    self.fill(deadline)?;
                    continue;
                }
                self.read_ack(deadline)?;
                return Err(YarpError::NoAnswer {
                    what: self.what.clone(),
                });
            }
            match super::bottle::decode_prefix(&self.buf, generation) {
                Ok((items, used)) => {
                    self.buf.drain(..used);
                    return Ok(items);
                }
                Err(e) if e.needs_more() && self.buf.len() < MAX_MESSAGE_BYTES => {
                    self.fill(deadline)?;
                }
                Err(e) => return Err(YarpError::protocol(&self.what, e)),
            }
        }
    }

    /// Shuts the socket down both ways (wakes a thread blocked reading it).
    pub fn shutdown(&self) {
        let _ = self.stream.shutdown(std::net::Shutdown::Both);
    }

    /// A handle on the same socket, to shut it down from another thread.
    pub fn try_clone_stream(&self) -> Option<TcpStream> {
        self.stream.try_clone().ok()
    }

    fn write_all(&mut self, bytes: &[u8], timeout: Duration) -> Result<(), YarpError> {
        let _ = self.stream.set_write_timeout(Some(timeout));
        self.stream
            .write_all(bytes)
            .and_then(|()| self.stream.flush())
            .map_err(|e| YarpError::io(&self.what, &e, timeout))
    }

    /// Reads more bytes into the buffer, waiting no later than `deadline`.
    fn fill(&mut self, deadline: Instant) -> Result<(), YarpError> {
        let now = Instant::now();
        let timeout = deadline.saturating_duration_since(now);
        if timeout.is_zero() {
            return Err(YarpError::Timeout {
                what: self.what.clone(),
                after: Duration::ZERO,
            });
        }
        let _ = self.stream.set_read_timeout(Some(timeout));
        let mut chunk = [0u8; 4096];
        match self.stream.read(&mut chunk) {
            Ok(0) => Err(YarpError::Closed(self.what.clone())),
            Ok(n) => {
                self.buf.extend_from_slice(&chunk[..n]);
                Ok(())
            }
            Err(e) if e.kind() == std::io::ErrorKind::Interrupted => Ok(()),
            Err(e) => Err(YarpError::io(&self.what, &e, timeout)),
        }
    }

    fn read_exact(&mut self, n: usize, deadline: Instant) -> Result<Vec<u8>, YarpError> {
        while self.buf.len() < n {
            self.fill(deadline)?;
        }
        Ok(self.buf.drain(..n).collect())
    }

    fn read_array<const N: usize>(&mut self, deadline: Instant) -> Result<[u8; N], YarpError> {
        let v = self.read_exact(N, deadline)?;
        let mut a = [0u8; N];
        a.copy_from_slice(&v);
        Ok(a)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn specifiers_match_yarp_protocol_dox() {
        // yarp_protocol.dox, "Known protocol specifiers": tcp with acks
        // `Y A 0xE4 0x1E 0x00 0x00 R P`, without `Y A 0x64 0x1E 0x00 0x00 R P`;
        // AbstractCarrier::createStandardHeader(7777 + specifier), TcpCarrier code 3, +128
        // for acks.
        assert_eq!(SPEC_TCP_ACK, yarp_number(7777 + 3 + 128));
        assert_eq!(SPEC_TCP_NO_ACK, yarp_number(7777 + 3));
        assert_eq!(&SPEC_TCP_ACK, b"YA\xe4\x1e\x00\x00RP");
    }

    #[test]
    fn sender_name_counts_its_nul() {
        // Issue 5 / AbstractCarrier::sendSenderSpecifier: int32 LE (len + 1), name, NUL.
        assert_eq!(sender_name("/hc"), b"\x04\x00\x00\x00/hc\x00".to_vec());
    }

    #[test]
    fn message_framing_matches_yarp_protocol_dox() {
        // yarp_protocol.dox, "Index, payload, and acknowledgement": `YA 0x0A 0 0 0 RP`,
        // `[LEN, 1, 0xFF x 8]`, LEN block lengths, a zero reply length, then the blocks.
        let msg = encode_message(&[&CMD_DATA, b"abc"]);
        let mut expected = b"YA\x0a\x00\x00\x00RP".to_vec();
        expected.extend([2, 1, 0xff, 0xff, 0xff, 0xff, 0xff, 0xff, 0xff, 0xff]);
        expected.extend([8, 0, 0, 0, 3, 0, 0, 0, 0, 0, 0, 0]);
        expected.extend(CMD_DATA);
        expected.extend(b"abc");
        assert_eq!(msg, expected);
    }

    #[test]
    fn port_commands_match_port_command_cpp() {
        // PortCommand::write: `[len, '~', ch, 0, 1]`, len 0 when ch != 0;
        // PortCore::sendHelper writes `~D` when no reply is wanted, or
        // `('\0', "d <envelope>")` when the port stamps its data.
        let (c, rest) = split_command(&[0, 0, 0, 0, b'~', b'r', 0, 1]).unwrap();
        assert_eq!((c.key, rest.len()), (b'r', 0));
        let mut stamped = vec![12, 0, 0, 0, b'~', 0, 0, 1];
        stamped.extend(b"D 17 1.25\0");
        stamped.extend(b"BOTTLE");
        let (c, rest) = split_command(&stamped).unwrap();
        assert_eq!(
            (c.key, c.text.as_str(), rest),
            (b'D', "D 17 1.25", &b"BOTTLE"[..])
        );
        assert_eq!(split_command(b"short"), Err(CommandError::TooShort(5)));
        let header = [0, 0, 0, 0, b'x', b'd', 0, 1];
        assert_eq!(split_command(&header), Err(CommandError::NoTilde(header)));
        assert_eq!(
            split_command(&[0, 0, 0, 0, b'~', 0, 0, 1, b'd']),
            Err(CommandError::Unterminated)
        );
    }

    #[test]
    fn acks_are_yarp_numbers() {
        assert_eq!(parse_yarp_number(&yarp_number(0)), Some(0));
        assert_eq!(parse_yarp_number(b"CONNECT "), None);
    }
}
