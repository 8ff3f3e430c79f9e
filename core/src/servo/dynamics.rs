//! One position servo per joint and the reference it follows, integrated in fixed steps.
//!
//! Each joint `i` (displacement `x`, rate `v`) follows its reference `r(t)` as a damped
//! second-order system with natural frequency `ω` and damping ratio `ζ`, pulled by gravity:
//!
//! `ẍ = ω²·(r − x + I/τc) + 2ζω·(ṙ − v) + ω²·sag·γ(q)`
//!
//! where `γ(q)` is gravity's torque on the joint as a fraction of its largest
//! ([`super::body::Body::gravity`]), so `sag` is the static deflection under the full lever,
//! and `I` is the controller's integral of the error. The integral is cleared when a new
//! reference starts and integrates from the reference's end (`İ = r − x`): each hold begins
//! with the full sag, which creeps back with the time constant `τc`. The reference is a
//! minimum-jerk profile at the commanded speed; the board calls the move done when it ends.

use super::body::Body;
use crate::Joints;

/// A minimum-jerk reference from `from` to `to` over `duration` seconds from `start`.
#[derive(Clone, Copy, Debug, PartialEq)]
pub(crate) struct MinJerk {
    pub from: Joints,
    pub to: Joints,
    pub start: f64,
    pub duration: f64,
}

impl MinJerk {
    /// A reference at rest at `at`.
    pub fn hold(at: Joints) -> Self {
        MinJerk {
            from: at,
            to: at,
            start: f64::NEG_INFINITY,
            duration: 0.0,
        }
    }

    /// When the reference ends (the board's "done").
    pub fn end(&self) -> f64 {
        self.start + self.duration
    }

    /// Position and velocity of the reference at `t`.
    pub fn at(&self, t: f64) -> (Joints, Joints) {
        if self.duration <= 0.0 || t >= self.end() {
            return (self.to, Joints::ZERO);
        }
        let s = ((t - self.start) / self.duration).clamp(0.0, 1.0);
        let p = s * s * s * (10.0 - 15.0 * s + 6.0 * s * s);
        let dp = 30.0 * s * s * (1.0 - s) * (1.0 - s) / self.duration;
        let d = self.to - self.from;
        (self.from + d * p, d * dp)
    }
}

/// The servo's gains and the head's load, the same on every joint.
#[derive(Clone, Copy, Debug, PartialEq)]
pub(crate) struct Gains {
    /// Natural frequency `ω` (rad/s).
    pub omega: f64,
    /// Damping ratio `ζ`.
    pub zeta: f64,
    /// Static deflection under the full gravity lever (rad).
    pub sag: f64,
    /// Time constant of the integral's creep back (s).
    pub creep_s: f64,
}

/// The joints' state: displacement, rate and the integral.
#[derive(Clone, Copy, Debug, PartialEq)]
pub(crate) struct State {
    pub x: Joints,
    pub v: Joints,
    pub integral: Joints,
}

impl State {
    /// At rest at `x` with the integral holding gravity: no sag (the head has been still for
    /// long).
    pub fn settled(x: Joints, body: &Body, gains: &Gains) -> Self {
        State {
            x,
            v: Joints::ZERO,
            integral: body.gravity(x) * (-gains.sag * gains.creep_s),
        }
    }
}

/// The joints' accelerations in state `s` at `t` under `reference`.
pub(crate) fn acceleration(
    s: &State,
    t: f64,
    reference: &MinJerk,
    body: &Body,
    g: &Gains,
) -> Joints {
    let (r, dr) = reference.at(t);
    let w2 = g.omega * g.omega;
    let gravity = body.gravity(s.x);
    Joints::from_array(std::array::from_fn(|i| {
        w2 * (r.get(i) - s.x.get(i) + s.integral.get(i) / g.creep_s)
            + 2.0 * g.zeta * g.omega * (dr.get(i) - s.v.get(i))
            + w2 * g.sag * gravity.get(i)
    }))
}

fn derivative(s: &State, t: f64, reference: &MinJerk, body: &Body, g: &Gains) -> State {
    let holding = t >= reference.end();
    let (r, _) = reference.at(t);
    State {
        x: s.v,
        v: acceleration(s, t, reference, body, g),
        integral: if holding { r - s.x } else { Joints::ZERO },
    }
}

fn add(s: &State, d: &State, h: f64) -> State {
    State {
        x: s.x + d.x * h,
        v: s.v + d.v * h,
        integral: s.integral + d.integral * h,
    }
}

/// One classical Runge-Kutta step of `h` seconds from `t`.
pub(crate) fn step(
    s: &State,
    t: f64,
    h: f64,
    reference: &MinJerk,
    body: &Body,
    g: &Gains,
) -> State {
    let k1 = derivative(s, t, reference, body, g);
    let k2 = derivative(&add(s, &k1, h / 2.0), t + h / 2.0, reference, body, g);
    let k3 = derivative(&add(s, &k2, h / 2.0), t + h / 2.0, reference, body, g);
    let k4 = derivative(&add(s, &k3, h), t + h, reference, body, g);
    let sum = State {
        x: k1.x + (k2.x + k3.x) * 2.0 + k4.x,
        v: k1.v + (k2.v + k3.v) * 2.0 + k4.v,
        integral: k1.integral + (k2.integral + k3.integral) * 2.0 + k4.integral,
    };
    add(s, &sum, h / 6.0)
}
