//! The neck's control board, in whichever generation the robot speaks. Angles in degrees,
//! YARP axis numbers: this is the wire's view; the link converts to radians and chain order.
//!
//! - 3.x: the classic vocab RPC on `/<robot>/head/rpc:i` ([`super::board_v3`]).
//! - 4.x: thrift RPC on `/<robot>/head/nws/rpc:i` ([`super::board_v4`]).

use super::board_v3 as v3;
use super::board_v4 as v4;
use super::bottle::Value;
use super::error::YarpError;
use super::rpc::RpcPort;

pub enum Board {
    V3(RpcPort),
    V4(RpcPort),
}

impl Board {
    fn port(&mut self) -> &mut RpcPort {
        match self {
            Board::V3(p) | Board::V4(p) => p,
        }
    }

    pub fn is_open(&self) -> bool {
        match self {
            Board::V3(p) | Board::V4(p) => p.is_open(),
        }
    }

    fn call(&mut self, cmd: Vec<Value>) -> Result<(String, Vec<Value>), YarpError> {
        let text = super::bottle::to_text(&cmd);
        let port = self.port();
        let what = format!("{} ({text})", port.what());
        port.call(&cmd).map(|reply| (what, reply))
    }

    /// Number of axes (iCub head: 6, the neck's 3 and the eyes' 3).
    pub fn axes(&mut self) -> Result<usize, YarpError> {
        let v4 = matches!(self, Board::V4(_));
        let (what, reply) = self.call(if v4 { v4::get_axes() } else { v3::get_axes() })?;
        if v4 {
            v4::parse_axes(&what, &reply)
        } else {
            v3::parse_axes(&what, &reply)
        }
    }

    /// All encoders (degrees).
    pub fn encoders(&mut self) -> Result<Vec<f64>, YarpError> {
        let v4 = matches!(self, Board::V4(_));
        let (what, reply) = self.call(if v4 {
            v4::get_encoders()
        } else {
            v3::get_encoders()
        })?;
        if v4 {
            v4::parse_encoders(&what, &reply)
        } else {
            v3::parse_encoders(&what, &reply)
        }
    }

    /// Sets the reference speed of one axis for position moves (degrees/s).
    pub fn set_speed(&mut self, axis: usize, deg_s: f64) -> Result<(), YarpError> {
        let v4 = matches!(self, Board::V4(_));
        let cmd = if v4 {
            v4::set_speed(axis, deg_s)
        } else {
            v3::set_speed(axis, deg_s)
        };
        self.expect_ok(cmd)
    }

    /// Starts a position move of one axis (degrees).
    pub fn move_to(&mut self, axis: usize, deg: f64) -> Result<(), YarpError> {
        let v4 = matches!(self, Board::V4(_));
        let cmd = if v4 {
            v4::position_move(axis, deg)
        } else {
            v3::position_move(axis, deg)
        };
        self.expect_ok(cmd)
    }

    /// Whether the moves of `axes` are done. 4.x asks once for all axes (the observed
    /// `checkMotionDoneAllRPC`), 3.x asks per axis (`[get] [don] j`).
    pub fn motion_done(&mut self, axes: &[usize]) -> Result<bool, YarpError> {
        match self {
            Board::V4(_) => {
                let (what, reply) = self.call(v4::motion_done_all())?;
                v4::parse_flag(&what, &reply)
            }
            Board::V3(_) => {
                for &a in axes {
                    let (what, reply) = self.call(v3::motion_done(a))?;
                    if !v3::parse_flag(&what, &reply)? {
                        return Ok(false);
                    }
                }
                Ok(true)
            }
        }
    }

    /// Stops `axes` (4.x: all axes, `stopAllRPC`; 3.x: `[set] [sto] j` for each).
    pub fn stop(&mut self, axes: &[usize]) -> Result<(), YarpError> {
        match self {
            Board::V4(_) => self.expect_ok(v4::stop_all()),
            Board::V3(_) => {
                let mut first_err = None;
                // Try every axis even if one fails: stopping is never skipped.
                for &a in axes {
                    if let Err(e) = self.expect_ok(v3::stop(a)) {
                        first_err.get_or_insert(e);
                    }
                    if !self.is_open() {
                        break;
                    }
                }
                first_err.map_or(Ok(()), Err)
            }
        }
    }

    fn expect_ok(&mut self, cmd: Vec<Value>) -> Result<(), YarpError> {
        let v4 = matches!(self, Board::V4(_));
        let (what, reply) = self.call(cmd)?;
        if v4 {
            v4::check_ok(&what, &reply)
        } else {
            v3::check_ok(&what, &reply).map(|_| ())
        }
    }
}
