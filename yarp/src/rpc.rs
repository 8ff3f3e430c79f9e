//! An RPC port: one binary-carrier connection on which each call is a `~d` message with a
//! Bottle, answered by a reply Bottle and an ack.
//!
//! A call that fails in any way (a reply that never comes, one that comes late, garbage)
//! leaves the connection out of step: the next reply read could be the previous call's.
//! So the connection is shut and never reused; the owner must open a new one. This is what
//! keeps a late `[ok]` from being taken as the answer to a later command. The one
//! exception is a call answered by the ack alone ([`YarpError::NoAnswer`]): the ack ends
//! the exchange, so nothing more can come for it.

use super::bottle::{self, Generation, ListStyle, Value};
use super::carrier::{CMD_DATA, Connection};
use super::error::YarpError;
use super::name::Contact;
use std::time::{Duration, Instant};

/// An RPC connection to one port (a control board's `rpc:i`): a request, then its reply,
/// with a deadline; closed for good after a failure.
pub struct RpcPort {
    conn: Option<Connection>,
    generation: Generation,
    style: ListStyle,
    reply_timeout: Duration,
    what: String,
}

impl RpcPort {
    /// Connects to the RPC port at `contact` as `own_name`.
    pub fn open(
        contact: &Contact,
        own_name: &str,
        generation: Generation,
        style: ListStyle,
        connect_timeout: Duration,
        reply_timeout: Duration,
    ) -> Result<RpcPort, YarpError> {
        let addr = contact.socket_addr()?;
        let conn = Connection::connect(addr, &contact.name, own_name, connect_timeout)?;
        Ok(RpcPort {
            conn: Some(conn),
            generation,
            style,
            reply_timeout,
            what: contact.name.clone(),
        })
    }

    /// The port's name, for messages.
    pub fn what(&self) -> &str {
        &self.what
    }

    /// Whether the connection is still usable (no call has failed on it).
    pub fn is_open(&self) -> bool {
        self.conn.is_some()
    }

    /// Sends `items` and waits for the reply, no longer than the reply timeout.
    pub fn call(&mut self, items: &[Value]) -> Result<Vec<Value>, YarpError> {
        let Some(conn) = self.conn.as_mut() else {
            return Err(YarpError::Closed(format!(
                "{} (connection dropped after an earlier failure)",
                self.what
            )));
        };
        let body = bottle::encode(items, self.generation, self.style);
        let timeout = self.reply_timeout;
        let generation = self.generation;
        let result = (|| {
            conn.send_message(&[&CMD_DATA, &body], timeout)?;
            let deadline = Instant::now() + timeout;
            let reply = conn.read_reply(generation, deadline)?;
            conn.read_ack(deadline)?;
            Ok(reply)
        })();
        // A call the board could not read ends with its ack: the connection is in step.
        if result
            .as_ref()
            .is_err_and(|e| !matches!(e, YarpError::NoAnswer { .. }))
        {
            if let Some(c) = self.conn.take() {
                c.shutdown();
            }
        }
        result
    }
}

impl Drop for RpcPort {
    fn drop(&mut self) {
        if let Some(c) = &self.conn {
            c.shutdown();
        }
    }
}
