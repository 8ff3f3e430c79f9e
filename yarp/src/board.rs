//! The neck's control board, in whichever generation the robot speaks. Angles in degrees,
//! YARP axis numbers: this is the wire's view; the link converts to radians and chain order.
//!
//! - 3.x: the classic vocab RPC on `/<robot>/head/rpc:i` ([`super::board_v3`]).
//! - 4.x: thrift RPC on `/<robot>/head/nws/rpc:i` ([`super::board_v4`]).
//!
//! Motion checks and stops name the neck's axes only: the eyes on the same board (iCub head
//! axes 3-5) are neither waited for nor stopped.

use super::board_v3 as v3;
use super::board_v4 as v4;
use super::bottle::Value;
use super::error::YarpError;
use super::rpc::RpcPort;

/// The head's control board over its RPC port, in the YARP generation it speaks.
pub enum Board {
    /// YARP 3.x: vocab RPC on `/<robot>/head/rpc:i`.
    V3(RpcPort),
    /// YARP 4.x: thrift RPC on `/<robot>/head/nws/rpc:i`.
    V4(RpcPort),
}

/// How a stop was carried out.
#[derive(Clone, Debug, PartialEq)]
pub enum Stopped {
    /// The neck's axes only.
    Neck,
    /// The board refused the neck-only stop (`stopGroupRPC`, the reason given); every axis
    /// was stopped with `stopAllRPC` instead, the eyes too.
    AllAxes(String),
}

impl Board {
    fn port(&mut self) -> &mut RpcPort {
        match self {
            Board::V3(p) | Board::V4(p) => p,
        }
    }

    fn is_v4(&self) -> bool {
        matches!(self, Board::V4(_))
    }

    /// Whether the RPC connection is still usable (not closed by a failure).
    pub fn is_open(&self) -> bool {
        match self {
            Board::V3(p) | Board::V4(p) => p.is_open(),
        }
    }

    /// Sends `cmd`; returns what to call it in messages (port and call) and the reply.
    fn call(&mut self, cmd: Vec<Value>) -> Result<(String, Vec<Value>), YarpError> {
        // A thrift method's name is a string: said bare (`getAxesRPC`, not `"getAxesRPC"`).
        let text = match cmd.split_first() {
            Some((Value::String(method), [])) => method.clone(),
            Some((Value::String(method), args)) => {
                format!("{method} {}", super::bottle::to_text(args))
            }
            _ => super::bottle::to_text(&cmd),
        };
        let port = self.port();
        let what = format!("{} ({text})", port.what());
        match port.call(&cmd) {
            Ok(reply) => Ok((what, reply)),
            // Said with the call, as a refusal is.
            Err(YarpError::NoAnswer { .. }) => Err(YarpError::NoAnswer { what }),
            Err(e) => Err(e),
        }
    }

    /// Number of axes (iCub head: 6, the neck's 3 and the eyes' 3).
    pub fn axes(&mut self) -> Result<usize, YarpError> {
        if self.is_v4() {
            let (what, reply) = self.call(v4::get_axes())?;
            v4::parse_axes(&what, &reply)
        } else {
            let (what, reply) = self.call(v3::get_axes())?;
            v3::parse_axes(&what, &reply)
        }
    }

    /// The name of one axis (for the operator: which joints the configuration moves).
    pub fn axis_name(&mut self, axis: usize) -> Result<String, YarpError> {
        if self.is_v4() {
            let (what, reply) = self.call(v4::get_axis_name(axis))?;
            v4::parse_name(&what, &reply)
        } else {
            let (what, reply) = self.call(v3::get_name(axis))?;
            v3::parse_name(&what, &reply)
        }
    }

    /// All encoders (degrees).
    pub fn encoders(&mut self) -> Result<Vec<f64>, YarpError> {
        if self.is_v4() {
            let (what, reply) = self.call(v4::get_encoders())?;
            v4::parse_encoders(&what, &reply)
        } else {
            let (what, reply) = self.call(v3::get_encoders())?;
            v3::parse_encoders(&what, &reply)
        }
    }

    /// Sets the reference speed of one axis for position moves (degrees/s).
    pub fn set_speed(&mut self, axis: usize, deg_s: f64) -> Result<(), YarpError> {
        let cmd = if self.is_v4() {
            v4::set_speed(axis, deg_s)
        } else {
            v3::set_speed(axis, deg_s)
        };
        self.expect_ok(cmd)
    }

    /// Starts a position move of one axis (degrees).
    pub fn move_to(&mut self, axis: usize, deg: f64) -> Result<(), YarpError> {
        let cmd = if self.is_v4() {
            v4::position_move(axis, deg)
        } else {
            v3::position_move(axis, deg)
        };
        self.expect_ok(cmd)
    }

    /// Whether the moves of `axes` are done (4.x `checkMotionDoneGroupRPC`, 3.x
    /// `[get] [don] j` per axis).
    pub fn motion_done(&mut self, axes: &[usize]) -> Result<bool, YarpError> {
        if self.is_v4() {
            let (what, reply) = self.call(v4::motion_done_group(axes))?;
            return v4::parse_flag(&what, &reply);
        }
        for &a in axes {
            let (what, reply) = self.call(v3::motion_done(a))?;
            if !v3::parse_flag(&what, &reply)? {
                return Ok(false);
            }
        }
        Ok(true)
    }

    /// Stops `axes`: 4.x `stopGroupRPC` (and `stopAllRPC` if that is refused or not
    /// answered), 3.x `[set] [sto] j` for each, every axis tried even if one fails.
    pub fn stop(&mut self, axes: &[usize]) -> Result<Stopped, YarpError> {
        if self.is_v4() {
            return match self.expect_ok(v4::stop_group(axes)) {
                Ok(()) => Ok(Stopped::Neck),
                Err(e @ (YarpError::Refused { .. } | YarpError::NoAnswer { .. })) => self
                    .expect_ok(v4::stop_all())
                    .map(|()| Stopped::AllAxes(e.to_string())),
                Err(e) => Err(e),
            };
        }
        let mut first_err = None;
        for &a in axes {
            if let Err(e) = self.expect_ok(v3::stop(a)) {
                first_err.get_or_insert(e);
            }
            if !self.is_open() {
                break;
            }
        }
        first_err.map_or(Ok(Stopped::Neck), Err)
    }

    fn expect_ok(&mut self, cmd: Vec<Value>) -> Result<(), YarpError> {
        let v4 = self.is_v4();
        let (what, reply) = self.call(cmd)?;
        if v4 {
            v4::check_ok(&what, &reply)
        } else {
            v3::check_ok(&what, &reply).map(|_| ())
        }
    }
}
