//! The YARP name server's query, in its own plain-text protocol (`yarp_protocol.dox`,
//! "Manually interacting with ports"; issue 5, observed): the client sends
//! `NAME_SERVER query /icub/head/rpc:i\n` and reads
//! `registration name /icub/head/rpc:i ip 127.0.0.1 port 10002 type tcp\r\n*** end of message\r\n`;
//! an unknown name gives only `*** end of message\r\n`. This is the name server's protocol,
//! not the text carrier to a port.

use super::error::YarpError;
use std::io::{Read, Write};
use std::net::{SocketAddr, TcpStream, ToSocketAddrs};
use std::time::Duration;

/// End of every name server answer.
pub const END_OF_MESSAGE: &str = "*** end of message";
/// Longest answer read (a registration line is under 200 bytes).
const MAX_REPLY: usize = 8192;

/// Where a port listens, as the name server registers it.
#[derive(Clone, Debug, PartialEq, Eq)]
pub struct Contact {
    /// The port's name (`/icub/head/rpc:i`).
    pub name: String,
    /// Where it listens: the host.
    pub host: String,
    /// Where it listens: the TCP port.
    pub port: u16,
    /// The carrier the port registered (`tcp`); we always speak the binary tcp carrier.
    pub carrier: String,
}

impl Contact {
    /// The socket address, resolving the host if it is a name.
    pub fn socket_addr(&self) -> Result<SocketAddr, YarpError> {
        (self.host.as_str(), self.port)
            .to_socket_addrs()
            .ok()
            .and_then(|mut a| a.next())
            .ok_or_else(|| YarpError::Unreachable {
                what: self.name.clone(),
                reason: format!("cannot resolve host {:?}", self.host),
            })
    }
}

/// The query line for `name`.
pub fn query_line(name: &str) -> String {
    format!("NAME_SERVER query {name}\n")
}

/// The answer the name server gives for a registered contact.
pub fn registration_reply(c: &Contact) -> String {
    format!(
        "registration name {} ip {} port {} type {}\r\n{END_OF_MESSAGE}\r\n",
        c.name, c.host, c.port, c.carrier
    )
}

/// Why a name server's answer cannot be read: what listens at the configured address is
/// not a YARP name server, or it answered cut short (check `name_server`).
#[derive(Clone, Debug, PartialEq, Eq, thiserror::Error)]
pub enum NameReplyError {
    /// A `registration` line without its name, ip and port.
    #[error("incomplete registration line {0:?}")]
    Incomplete(String),
    /// A `registration` line whose port is not a TCP port number.
    #[error("bad port in registration line {0:?}")]
    BadPort(String),
    /// The answer never ended with YARP's end-of-message line.
    #[error("answer without {END_OF_MESSAGE:?} (is this a YARP name server?): {0:?}")]
    Unterminated(String),
}

/// Parses a query answer: `Ok(None)` when the name is unknown.
pub fn parse_reply(text: &str) -> Result<Option<Contact>, NameReplyError> {
    for line in text.lines() {
        let words: Vec<&str> = line.split_whitespace().collect();
        if words.first() != Some(&"registration") {
            continue;
        }
        let field = |key: &str| {
            words
                .windows(2)
                .find(|w| w[0] == key)
                .map(|w| w[1].to_string())
        };
        let (Some(name), Some(host), Some(port)) = (field("name"), field("ip"), field("port"))
        else {
            return Err(NameReplyError::Incomplete(line.to_string()));
        };
        let port = port
            .parse::<u16>()
            .map_err(|_| NameReplyError::BadPort(line.to_string()))?;
        return Ok(Some(Contact {
            name,
            host,
            port,
            carrier: field("type").unwrap_or_else(|| "tcp".into()),
        }));
    }
    if text.contains(END_OF_MESSAGE) {
        Ok(None)
    } else {
        Err(NameReplyError::Unterminated(text.to_string()))
    }
}

/// Asks the name server at `server` where `name` listens.
pub fn query(
    server: SocketAddr,
    name: &str,
    timeout: Duration,
) -> Result<Option<Contact>, YarpError> {
    let what = format!("the YARP name server at {server}");
    let mut s =
        TcpStream::connect_timeout(&server, timeout).map_err(|e| YarpError::NoNameServer {
            addr: server.to_string(),
            reason: e.to_string(),
        })?;
    let _ = s.set_read_timeout(Some(timeout));
    let _ = s.set_write_timeout(Some(timeout));
    s.write_all(query_line(name).as_bytes())
        .map_err(|e| YarpError::io(&what, &e, timeout))?;
    let mut buf = Vec::new();
    let mut chunk = [0u8; 1024];
    loop {
        match s.read(&mut chunk) {
            Ok(0) => break,
            Ok(n) => {
                buf.extend_from_slice(&chunk[..n]);
                if buf.len() > MAX_REPLY {
                    return Err(YarpError::protocol(&what, "answer too long"));
                }
                if String::from_utf8_lossy(&buf).contains(END_OF_MESSAGE) {
                    break;
                }
            }
            Err(e) if e.kind() == std::io::ErrorKind::Interrupted => {}
            Err(e) => return Err(YarpError::io(&what, &e, timeout)),
        }
    }
    parse_reply(&String::from_utf8_lossy(&buf)).map_err(|e| YarpError::protocol(&what, e))
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn query_and_replies_as_observed() {
        // Issue 5 (observed on YARP 3.12.3 and 4.0), and yarp_protocol.dox's telnet session.
        assert_eq!(
            query_line("/icub/head/rpc:i"),
            "NAME_SERVER query /icub/head/rpc:i\n"
        );
        let known = "registration name /icub/head/rpc:i ip 127.0.0.1 port 10002 type tcp\r\n*** end of message\r\n";
        let c = parse_reply(known).unwrap().unwrap();
        assert_eq!(
            c,
            Contact {
                name: "/icub/head/rpc:i".into(),
                host: "127.0.0.1".into(),
                port: 10002,
                carrier: "tcp".into()
            }
        );
        assert_eq!(registration_reply(&c), known);
        assert_eq!(parse_reply("*** end of message\r\n").unwrap(), None);
    }

    #[test]
    fn broken_replies_are_errors() {
        assert_eq!(
            parse_reply(""),
            Err(NameReplyError::Unterminated(String::new()))
        );
        assert_eq!(
            parse_reply("registration name /x ip 1.2.3.4 port 99999 type tcp\r\n"),
            Err(NameReplyError::BadPort(
                "registration name /x ip 1.2.3.4 port 99999 type tcp".into()
            ))
        );
        assert_eq!(
            parse_reply("registration name /x\r\n*** end of message\r\n"),
            Err(NameReplyError::Incomplete("registration name /x".into()))
        );
    }
}
