//! When a move is over: a rule on the caller's clock, with no I/O ([`MotionTracker`]).
//!
//! A board's "motion done" flag cannot always be trusted: YARP's `fakeMotionControl` sets it
//! false unconditionally (`checkMotionDoneRaw`, `src/devices/fake/fakeMotionControl/
//! FakeMotionControl.cpp` in robotology/yarp), although its encoders reach the target at
//! once (issue 12, observed on YARP 3.12.3 and 4.0.0). So a move ends on either of two
//! pieces of evidence, as [`MoveDoneRule`] allows:
//! - the board says done, and the settling time then passes ([`MoveEnd::BoardDone`]);
//! - the encoders are within the arrival tolerance of the target on every joint and stay
//!   within the still tolerance of one reading for the settling time
//!   ([`MoveEnd::EncodersSettled`]).
//!
//! One rule, not a race: with [`MoveDoneRule::BoardOrEncoders`] a board that reports moves
//! done decides when they end, and the encoders end a move only when the board has not said
//! done [`Completion::board_grace_s`] after the encoders settled. From then on the board is
//! taken for one that does not report moves done and only the encoders end moves, so every
//! move of a session ends by the same evidence (at most one change, said once by the link).
//! (Before, whichever came first ended each move: on a real servo the encoders come within
//! the tolerance a little before the board's reference trajectory ends, so long moves ended
//! by the encoders and short ones by the board, alternately.)
//!
//! A move that meets neither within the move timeout is [`Unfinished`], with what the board
//! and the encoders last said.
//!
//! Driving it: [`MotionTracker::start`] when the move is commanded; every encoder reading
//! to [`MotionTracker::on_encoders`]; when [`MotionTracker::wants_board_check`] says so, ask
//! the board and give its answer to [`MotionTracker::on_board`]; then
//! [`MotionTracker::poll`], which reports the end of the move once.

use headcal_core::Joints;
use serde::{Deserialize, Serialize};
use std::fmt;

/// Which evidence may end a move (the `[link]` table's `move_done`).
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum MoveDoneRule {
    /// The board's done flag or the encoders settling, whichever comes first.
    #[default]
    BoardOrEncoders,
    /// Only the board's done flag (the encoders never end a move).
    Board,
    /// Only the encoders settling (the board is never asked).
    Encoders,
}

impl MoveDoneRule {
    fn asks_board(self) -> bool {
        self != MoveDoneRule::Encoders
    }

    fn watches_encoders(self) -> bool {
        self != MoveDoneRule::Board
    }
}

/// How a move ended.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum MoveEnd {
    /// The board reported the move done, and the settling time passed.
    BoardDone,
    /// The encoders were at the target and still for the settling time (the board had not
    /// said done, or was not asked).
    EncodersSettled,
}

impl fmt::Display for MoveEnd {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        f.write_str(match self {
            MoveEnd::BoardDone => "the board reported the move done",
            MoveEnd::EncodersSettled => "the encoders settled at the target",
        })
    }
}

/// The rule's parameters. Angles in radians, times in seconds.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Completion {
    /// Which evidence may end a move.
    pub rule: MoveDoneRule,
    /// Largest distance from the target, per joint, that counts as arrived.
    pub arrival: f64,
    /// Largest wander, per joint, that counts as still.
    pub still: f64,
    /// Time the head takes to come to rest; also how long the encoders must be still.
    pub settle_s: f64,
    /// How often the board is asked whether the move is done.
    pub check_every_s: f64,
    /// Longest a move may take.
    pub timeout_s: f64,
    /// With [`MoveDoneRule::BoardOrEncoders`]: how long after the encoders settled the
    /// board may still report the move done ([`BOARD_GRACE_S`]).
    pub board_grace_s: f64,
}

/// How long after the encoders settle a board that reports moves done is waited for (s):
/// a real board reports done when its reference trajectory ends, a little after the
/// encoders come within the arrival tolerance (0.17 s on a long move, issue 18).
pub const BOARD_GRACE_S: f64 = 1.0;

/// A move that did not end within the move timeout.
#[derive(Clone, Debug, PartialEq, thiserror::Error)]
#[error("the move to {target} did not finish within {timeout_s} s: {board}; {encoders}")]
pub struct Unfinished {
    /// Where the move was going.
    pub target: Joints,
    /// The move timeout it exceeded.
    pub timeout_s: f64,
    /// What the board said.
    pub board: String,
    /// Where the encoders were.
    pub encoders: String,
}

struct Moving {
    target: Joints,
    started: f64,
    next_check: f64,
    /// Board answers "not done" so far.
    not_done: u32,
    /// The latest encoder reading.
    last: Option<Joints>,
    /// Since when the encoders have been at the target and within `still` of `anchor`.
    still_since: Option<(f64, Joints)>,
    /// When the encoders settled (at the target, still for the settling time), while the
    /// board may still say done.
    settled_at: Option<f64>,
}

enum State {
    Idle,
    Moving(Moving),
    /// The board said done; the move is over at `until`.
    Settling {
        until: f64,
    },
}

/// The state of the current move (see the module's documentation).
pub struct MotionTracker {
    rule: Completion,
    state: State,
    /// Set when a move ends, taken by `poll`.
    ended: Option<MoveEnd>,
    last_end: Option<MoveEnd>,
}

impl MotionTracker {
    /// An idle tracker that ends moves by `rule`.
    pub fn new(rule: Completion) -> MotionTracker {
        MotionTracker {
            rule,
            state: State::Idle,
            ended: None,
            last_end: None,
        }
    }

    /// A move to `target` was commanded at `now`. The board is first asked one check
    /// interval later.
    pub fn start(&mut self, now: f64, target: Joints) {
        self.ended = None;
        self.state = State::Moving(Moving {
            target,
            started: now,
            next_check: now + self.rule.check_every_s,
            not_done: 0,
            last: None,
            still_since: None,
            settled_at: None,
        });
    }

    /// The head was stopped: no move is in progress, and none ended.
    pub fn stop(&mut self) {
        self.state = State::Idle;
        self.ended = None;
    }

    /// The board does not offer the motion check: from now on only the encoders end a
    /// move (when the rule allows them; else the move times out, saying so).
    pub fn give_up_on_board(&mut self) {
        if self.rule.rule == MoveDoneRule::BoardOrEncoders {
            self.rule.rule = MoveDoneRule::Encoders;
        }
    }

    /// Whether a move is in progress (settling included).
    pub fn is_moving(&self) -> bool {
        !matches!(self.state, State::Idle)
    }

    /// How the last move that ended did.
    pub fn last_end(&self) -> Option<MoveEnd> {
        self.last_end
    }

    /// Whether the board should be asked now whether the move is done.
    pub fn wants_board_check(&self, now: f64) -> bool {
        match &self.state {
            State::Moving(m) => self.rule.rule.asks_board() && now >= m.next_check,
            _ => false,
        }
    }

    /// The board answered at `now`.
    pub fn on_board(&mut self, now: f64, done: bool) {
        let State::Moving(m) = &mut self.state else {
            return;
        };
        if done {
            self.state = State::Settling {
                until: now + self.rule.settle_s,
            };
        } else {
            m.not_done += 1;
            m.next_check = now + self.rule.check_every_s;
        }
    }

    /// An encoder reading `q` (chain order, radians) taken at `t`.
    pub fn on_encoders(&mut self, t: f64, q: Joints) {
        let rule = self.rule;
        let State::Moving(m) = &mut self.state else {
            return;
        };
        m.last = Some(q);
        if !rule.rule.watches_encoders() {
            return;
        }
        if (q - m.target).max_abs() > rule.arrival {
            m.still_since = None;
            m.settled_at = None;
            return;
        }
        match m.still_since {
            Some((since, anchor)) if (q - anchor).max_abs() <= rule.still => {
                if t - since >= rule.settle_s {
                    if rule.rule == MoveDoneRule::Encoders {
                        self.finish(MoveEnd::EncodersSettled);
                    } else {
                        // The board may still say done, within its grace.
                        m.settled_at.get_or_insert(t);
                    }
                }
            }
            _ => {
                m.still_since = Some((t, q));
                m.settled_at = None;
            }
        }
    }

    fn finish(&mut self, end: MoveEnd) {
        self.state = State::Idle;
        self.ended = Some(end);
        self.last_end = Some(end);
    }

    /// Advances to `now`: ends the board's settling time, enforces the move timeout.
    /// Returns how the move ended, once, in the call after it ended.
    pub fn poll(&mut self, now: f64) -> Result<Option<MoveEnd>, Unfinished> {
        match &self.state {
            State::Settling { until } if now >= *until => self.finish(MoveEnd::BoardDone),
            State::Moving(Moving {
                settled_at: Some(at),
                ..
            }) if now >= at + self.rule.board_grace_s => {
                // The board did not say done in its grace: it is one that does not report
                // moves done, and from now on the encoders alone end moves.
                self.rule.rule = MoveDoneRule::Encoders;
                self.finish(MoveEnd::EncodersSettled);
            }
            State::Moving(m) if now - m.started > self.rule.timeout_s => {
                let err = self.unfinished(m);
                self.state = State::Idle;
                return Err(err);
            }
            _ => {}
        }
        Ok(self.ended.take())
    }

    fn unfinished(&self, m: &Moving) -> Unfinished {
        let r = &self.rule;
        let board = match r.rule {
            MoveDoneRule::Encoders => "the board was not asked (move_done = \"encoders\")".into(),
            _ if m.not_done == 0 => "the board never answered whether it was done".into(),
            _ => format!(
                "the board answered all {} checks but never reported the move done",
                m.not_done
            ),
        };
        let deg = |x: f64| format!("{:.2}°", x.to_degrees());
        let encoders = match m.last {
            None => "no encoder reading arrived".to_string(),
            Some(q) => {
                let off = (q - m.target).max_abs();
                if off > r.arrival {
                    format!(
                        "the encoders are {} from the target (arrival tolerance {})",
                        deg(off),
                        deg(r.arrival)
                    )
                } else if !r.rule.watches_encoders() {
                    format!(
                        "the encoders are {} from the target, but move_done = \"board\" \
                         ignores them",
                        deg(off)
                    )
                } else {
                    format!(
                        "the encoders are {} from the target but did not stay within {} \
                         for {} s",
                        deg(off),
                        deg(r.still),
                        r.settle_s
                    )
                }
            }
        };
        Unfinished {
            target: m.target,
            timeout_s: r.timeout_s,
            board,
            encoders,
        }
    }
}

/// How far back [`IdleWatch`] compares the encoders (s).
pub const IDLE_WINDOW_S: f64 = 0.5;

/// Watches the encoders while no move is commanded: a head that moves anyway (another
/// program's command, a hand) counts as moving until it is still again, so that nothing
/// takes its readings from before for the pose it is in (issue 18: a calibration started
/// from samples of the pose the head had been moved away from).
///
/// It moves when a joint's encoder changes by more than the arrival tolerance within
/// [`IDLE_WINDOW_S`] (faster than 1°/s with the defaults: a slow creep after a move, or
/// the jitter of a still board, does not count); it is still again once the encoders stay
/// within the still tolerance of one reading for the settling time.
pub struct IdleWatch {
    threshold: f64,
    still: f64,
    settle_s: f64,
    recent: std::collections::VecDeque<(f64, Joints)>,
    /// While it moves: since when the encoders have been within `still` of `anchor`.
    moving: Option<(f64, Joints)>,
}

impl IdleWatch {
    /// A watch with `rule`'s tolerances and settling time, that has seen nothing.
    pub fn new(rule: &Completion) -> IdleWatch {
        IdleWatch {
            threshold: rule.arrival,
            still: rule.still,
            settle_s: rule.settle_s,
            recent: std::collections::VecDeque::new(),
            moving: None,
        }
    }

    /// Forgets what it saw (a commanded move starts or ends: that motion is not one).
    pub fn reset(&mut self) {
        self.recent.clear();
        self.moving = None;
    }

    /// Whether the head is moving without a command.
    pub fn is_moving(&self) -> bool {
        self.moving.is_some()
    }

    /// An encoder reading `q` at `t` while no move is commanded. Returns how far the head
    /// moved within the window when it starts moving without a command.
    pub fn on_encoders(&mut self, t: f64, q: Joints) -> Option<Joints> {
        if let Some((since, anchor)) = self.moving {
            if (q - anchor).max_abs() > self.still {
                self.moving = Some((t, q));
            } else if t - since >= self.settle_s {
                self.moving = None;
                self.recent.clear();
                self.recent.push_back((t, q));
            }
            return None;
        }
        while self
            .recent
            .front()
            .is_some_and(|&(old, _)| old < t - IDLE_WINDOW_S)
        {
            self.recent.pop_front();
        }
        let moved = self.recent.front().map(|&(_, old)| q - old);
        self.recent.push_back((t, q));
        let moved = moved.filter(|d| d.max_abs() > self.threshold)?;
        self.moving = Some((t, q));
        Some(moved)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_head_moved_without_a_command_moves_until_still() {
        let mut w = IdleWatch::new(&rule(MoveDoneRule::BoardOrEncoders));
        let mut t: f64 = 0.0;
        // Still, with a tick of jitter, then a creep of 0.25°/s: not moving.
        while t < 3.0 {
            let jitter: f64 = if (t * 100.0) as i64 % 2 == 0 {
                0.088
            } else {
                0.0
            };
            let creep = 0.25 * (t - 1.0).max(0.0);
            let q = TARGET + Joints::new((jitter + creep).to_radians(), 0.0, 0.0);
            assert_eq!(w.on_encoders(t, q), None, "at {t}");
            t += 0.01;
        }
        assert!(!w.is_moving());
        // Another program moves pan at 10°/s for 1 s: moving within a tenth of a second.
        let base = TARGET + Joints::new(0.5f64.to_radians(), 0.0, 0.0);
        let pan =
            |t: f64| base + Joints::new(0.0, 0.0, (10.0 * (t - 3.0).clamp(0.0, 1.0)).to_radians());
        let mut started = None;
        while t < 4.0 {
            if let Some(d) = w.on_encoders(t, pan(t)) {
                started.get_or_insert((t, d));
            }
            t += 0.01;
        }
        let (at, moved) = started.expect("seen moving");
        assert!(at < 3.1 && moved.get(2) > 0.0, "{at} {moved:?}");
        assert!(w.is_moving());
        // Still at the new pose: still again after the settling time (0.3 s).
        while t < 4.29 {
            w.on_encoders(t, pan(t));
            assert!(w.is_moving(), "at {t}");
            t += 0.01;
        }
        while t < 4.4 {
            w.on_encoders(t, pan(t));
            t += 0.01;
        }
        assert!(!w.is_moving());
    }

    fn rule(r: MoveDoneRule) -> Completion {
        Completion {
            rule: r,
            arrival: 0.5f64.to_radians(),
            still: 0.1f64.to_radians(),
            settle_s: 0.3,
            check_every_s: 0.05,
            timeout_s: 10.0,
            board_grace_s: BOARD_GRACE_S,
        }
    }

    const TARGET: Joints = Joints::new(-1.0, 0.0, -1.0);

    /// Feeds encoders at 100 Hz from `t0` to `t1`, at `q(t)`, asking the board when the
    /// tracker wants (answering `done(t)`). Returns when and how the move ended.
    fn drive(
        m: &mut MotionTracker,
        t0: f64,
        t1: f64,
        q: impl Fn(f64) -> Joints,
        done: impl Fn(f64) -> bool,
    ) -> Result<Option<(f64, MoveEnd)>, Unfinished> {
        let mut t = t0;
        while t <= t1 {
            m.on_encoders(t, q(t));
            if m.wants_board_check(t) {
                m.on_board(t, done(t));
            }
            if let Some(end) = m.poll(t)? {
                return Ok(Some((t, end)));
            }
            t += 0.01;
        }
        Ok(None)
    }

    #[test]
    fn a_board_that_never_says_done_ends_by_the_encoders() {
        // fakeMotionControl: the encoders jump to the target, done is always false.
        let mut m = MotionTracker::new(rule(MoveDoneRule::BoardOrEncoders));
        m.start(0.0, TARGET);
        let (t, end) = drive(&mut m, 0.0, 5.0, |_| TARGET, |_| false)
            .unwrap()
            .unwrap();
        assert_eq!(end, MoveEnd::EncodersSettled);
        // Settled at 0.3 s, then the board's grace.
        assert!((1.3..1.32).contains(&t), "ended at {t}");
        assert!(!m.is_moving());
        assert_eq!(m.last_end(), Some(MoveEnd::EncodersSettled));
        assert_eq!(m.poll(t + 1.0), Ok(None), "reported once");
        // The board is not asked again: the next move ends as soon as the encoders settle.
        m.start(10.0, TARGET);
        assert!(!m.wants_board_check(11.0));
        let (t, end) = drive(&mut m, 10.0, 15.0, |_| TARGET, |_| panic!("asked"))
            .unwrap()
            .unwrap();
        assert_eq!(end, MoveEnd::EncodersSettled);
        assert!((10.3..10.32).contains(&t), "ended at {t}");
    }

    #[test]
    fn a_board_that_says_done_after_the_encoders_settle_ends_every_move() {
        // Issue 18: on a real servo the encoders settle 0.17 s before the board's reference
        // ends on a long move (and after it on a short one); each move ended by whichever
        // came first, and the link said so alternately. The board decides, every time.
        let mut m = MotionTracker::new(rule(MoveDoneRule::BoardOrEncoders));
        for (i, lag) in [0.17, -0.1, 0.5, 0.17, 0.9].into_iter().enumerate() {
            let t0 = 10.0 * i as f64;
            m.start(t0, TARGET);
            // At the target from 1 s on; the board says done at 1.3 s + lag, after the
            // encoders settled at 1.3 s when the lag is positive.
            let at = |t: f64| {
                if t - t0 >= 1.0 {
                    TARGET
                } else {
                    TARGET + Joints::splat(0.1)
                }
            };
            let (t, end) = drive(&mut m, t0, t0 + 5.0, at, |t| t - t0 >= 1.3 + lag)
                .unwrap()
                .unwrap();
            assert_eq!(end, MoveEnd::BoardDone, "move {i}, lag {lag}");
            let done = t0 + 1.3 + lag;
            assert!(
                // (after one check interval at most, and the 10 ms steps' rounding)
                t >= done + 0.3 && t < done + 0.38,
                "move {i}: ended at {t}, done at {done}"
            );
        }
    }

    #[test]
    fn the_board_saying_done_ends_after_the_settling_time() {
        // Encoders 1° short of the target (outside the tolerance), the board done at 1 s.
        let short = TARGET + Joints::new(1f64.to_radians(), 0.0, 0.0);
        let mut m = MotionTracker::new(rule(MoveDoneRule::BoardOrEncoders));
        m.start(0.0, TARGET);
        let (t, end) = drive(&mut m, 0.0, 5.0, |_| short, |t| t >= 1.0)
            .unwrap()
            .unwrap();
        assert_eq!(end, MoveEnd::BoardDone);
        assert!((1.3..1.36).contains(&t), "ended at {t}");
    }

    #[test]
    fn a_head_still_moving_near_the_target_is_not_settled() {
        // Within the arrival tolerance but creeping 0.5°/s: never still for 0.3 s.
        let creep = |t: f64| TARGET + Joints::new((0.45 - 0.5 * t.min(0.9)).to_radians(), 0.0, 0.0);
        let mut m = MotionTracker::new(rule(MoveDoneRule::BoardOrEncoders));
        m.start(0.0, TARGET);
        assert_eq!(drive(&mut m, 0.0, 0.8, creep, |_| false).unwrap(), None);
        // It stops on the target at 0.9 s: settled within 0.3 s of its last 0.1° of creep,
        // then the board's grace (it never says done).
        let (t, _) = drive(&mut m, 0.8, 3.0, creep, |_| false).unwrap().unwrap();
        assert!((2.1..2.25).contains(&t), "ended at {t}");
    }

    #[test]
    fn board_only_waits_for_the_board_and_times_out_saying_why() {
        let mut m = MotionTracker::new(rule(MoveDoneRule::Board));
        m.start(0.0, TARGET);
        let err = drive(&mut m, 0.0, 20.0, |_| TARGET, |_| false).unwrap_err();
        let text = err.to_string();
        assert!(
            text.starts_with(
                "the move to tilt -1.0000, swing 0.0000, pan -1.0000 did not finish within 10 s"
            ) && text.contains("checks but never reported the move done")
                && text.contains("0.00° from the target, but move_done = \"board\" ignores them"),
            "{text}"
        );
        assert!(!m.is_moving());
    }

    #[test]
    fn encoders_only_never_asks_the_board() {
        let mut m = MotionTracker::new(rule(MoveDoneRule::Encoders));
        m.start(0.0, TARGET);
        assert!(!m.wants_board_check(1.0));
        let far = TARGET + Joints::new(0.0, 0.1, 0.0);
        let err = drive(&mut m, 0.0, 11.0, |_| far, |_| panic!("asked")).unwrap_err();
        assert!(err.board.contains("not asked"), "{err}");
        assert!(err.encoders.contains("5.73° from the target"), "{err}");
    }

    #[test]
    fn the_timeout_is_to_the_deadline_on_virtual_time() {
        let mut m = MotionTracker::new(rule(MoveDoneRule::Board));
        m.start(100.0, TARGET);
        assert_eq!(m.poll(110.0), Ok(None));
        assert!(m.poll(110.000001).is_err());
        let mut silent = MotionTracker::new(rule(MoveDoneRule::Board));
        silent.start(0.0, TARGET);
        let err = silent.poll(10.5).unwrap_err();
        assert!(err.board.contains("never answered") && err.encoders.contains("no encoder"));
    }

    #[test]
    fn a_stop_ends_nothing() {
        let mut m = MotionTracker::new(rule(MoveDoneRule::BoardOrEncoders));
        m.start(0.0, TARGET);
        m.on_encoders(0.0, TARGET);
        m.stop();
        m.on_encoders(1.0, TARGET);
        assert_eq!(m.poll(1.0), Ok(None));
        assert!(!m.is_moving());
        assert_eq!(m.last_end(), None);
    }
}
