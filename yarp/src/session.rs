//! Opening the robot's ports: the name server's lookups, the generation, the control board
//! and both streams. Each failure names the port, the call and the reply.

use super::board::Board;
use super::bottle::{Generation, ListStyle};
use super::config::{HeadSpec, YarpConfig};
use super::error::YarpError;
use super::name::{self, Contact};
use super::notice::Notices;
use super::rpc::RpcPort;
use super::stream::StreamReader;
use std::net::{SocketAddr, ToSocketAddrs};

/// What a reconnect rebuilds: the RPC connection and both streams.
pub struct Session {
    /// The control board's RPC connection.
    pub board: Board,
    /// The encoder stream (`state:o`).
    pub state: StreamReader,
    /// The IMU stream.
    pub imu: StreamReader,
    /// The generation the robot speaks (configured or detected).
    pub generation: Generation,
    /// The encoders read when the session opened (degrees, every axis).
    pub encoders: Vec<f64>,
}

/// Finds and opens the robot's ports for one link.
pub struct Ports<'a> {
    /// Where the robot is and what its ports are called.
    pub config: &'a YarpConfig,
    /// Counts connections, so each gets its own sender name.
    pub connections: &'a mut u64,
}

impl Ports<'_> {
    fn name_server(&self) -> Result<SocketAddr, YarpError> {
        let ns = &self.config.name_server;
        ns.to_socket_addrs()
            .ok()
            .and_then(|mut a| a.next())
            .ok_or_else(|| YarpError::NoNameServer {
                addr: ns.clone(),
                reason: "that is not a host:port address".into(),
            })
    }

    fn lookup(&self, port: &str) -> Result<Option<Contact>, YarpError> {
        name::query(self.name_server()?, port, self.config.connect_timeout())
    }

    fn find(&self, port: &str) -> Result<Contact, YarpError> {
        self.lookup(port)?
            .ok_or_else(|| YarpError::NotRegistered(port.to_string()))
    }

    /// A fresh sender name (`/headcal/<pid>-<n>/<role>`): YARP drops an older input that
    /// reuses a name.
    fn own_name(&mut self, role: &str) -> String {
        *self.connections += 1;
        format!(
            "{}/{}-{}/{role}",
            self.config.local,
            std::process::id(),
            self.connections
        )
    }

    /// Which generation the robot speaks: which RPC port the name server knows (4.x first).
    fn detect(&self) -> Result<Generation, YarpError> {
        if let Some(g) = self.config.generation {
            return Ok(g);
        }
        let (v4, v3) = (
            self.config.port(&self.config.rpc_v4),
            self.config.port(&self.config.rpc_v3),
        );
        if self.lookup(&v4)?.is_some() {
            return Ok(Generation::V4);
        }
        if self.lookup(&v3)?.is_some() {
            return Ok(Generation::V3);
        }
        Err(YarpError::NotRegistered(format!(
            "{v4} (YARP 4) nor {v3} (YARP 3): is the robot's yarprobotinterface running, and is \
             the robot prefix {:?} right?",
            self.config.robot
        )))
    }

    /// Opens the control board's RPC port.
    pub fn open_board(&mut self, generation: Generation) -> Result<Board, YarpError> {
        let (template, style) = match generation {
            Generation::V3 => (&self.config.rpc_v3, ListStyle::Bottle),
            Generation::V4 => (&self.config.rpc_v4, ListStyle::Wire),
        };
        let contact = self.find(&self.config.port(template))?;
        let own = self.own_name("rpc");
        let port = RpcPort::open(
            &contact,
            &own,
            generation,
            style,
            self.config.connect_timeout(),
            self.config.reply_timeout(),
        )?;
        Ok(match generation {
            Generation::V3 => Board::V3(port),
            Generation::V4 => Board::V4(port),
        })
    }

    fn open_stream(
        &mut self,
        template: &str,
        role: &str,
        generation: Generation,
    ) -> Result<StreamReader, YarpError> {
        let contact = self.find(&self.config.port(template))?;
        let own = self.own_name(role);
        StreamReader::open(
            &contact,
            &own,
            generation,
            self.config.connect_timeout(),
            self.config.stream_timeout(),
        )
    }

    /// Opens everything: detects the generation, opens the board, checks the configured
    /// axes exist, reads the encoders once, and opens both streams.
    pub fn open_session(
        &mut self,
        spec: &HeadSpec,
        notices: &mut Notices,
    ) -> Result<Session, YarpError> {
        let generation = self.detect()?;
        let mut board = self.open_board(generation)?;
        let rpc = self.config.port(match generation {
            Generation::V3 => &self.config.rpc_v3,
            Generation::V4 => &self.config.rpc_v4,
        });
        let counted = match board.axes() {
            Ok(n) => Some(n),
            // A board without IAxisInfo answers getAxesRPC `([err6]) 0` (YARP 4.0.0): its
            // encoder count says as much.
            Err(e @ (YarpError::Refused { .. } | YarpError::NoAnswer { .. })) => {
                notices.say(
                    "axes",
                    format!("{e}; counting the axes from the encoder reading instead"),
                );
                None
            }
            Err(e) => return Err(e),
        };
        let encoders = board.encoders()?;
        let axes = counted.unwrap_or(encoders.len());
        if let Some(&bad) = spec.axes.iter().find(|&&a| a >= axes.min(encoders.len())) {
            return Err(YarpError::protocol(
                &rpc,
                format!(
                    "the board has {axes} axes ({} encoders), axis {bad} is configured \
                     (joints.indices)",
                    encoders.len()
                ),
            ));
        }
        let names = describe_axes(&mut board, spec)?;
        notices.say("names", names);
        let state = self.open_stream(&self.config.state, "state", generation)?;
        let imu = self.open_stream(&self.config.imu_port, "imu", generation)?;
        Ok(Session {
            board,
            state,
            imu,
            generation,
            encoders,
        })
    }
}

/// The neck's axes with the names the board gives them, for the operator to check the
/// configuration moves the joints meant. A board that cannot name them is not at fault.
fn describe_axes(board: &mut Board, spec: &HeadSpec) -> Result<String, YarpError> {
    let mut parts = Vec::new();
    for (joint, &axis) in ["tilt", "swing", "pan"].iter().zip(&spec.axes) {
        let name = match board.axis_name(axis) {
            Ok(n) => format!("{n:?}"),
            Err(
                YarpError::Refused { .. } | YarpError::NoAnswer { .. } | YarpError::Protocol { .. },
            ) if board.is_open() => "(no name)".into(),
            Err(e) => return Err(e),
        };
        parts.push(format!("{joint} = axis {axis} {name}"));
    }
    Ok(format!("the neck's joints: {}", parts.join(", ")))
}
