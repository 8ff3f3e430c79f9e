//! Who gets a connection: the rules that keep slow or idle clients from locking others out,
//! as a small state machine with no sockets and no clock (the connection threads enforce
//! the deadlines it hands out).
//!
//! Every connection is *waiting* (for its request head, then for its WebSocket hello) until
//! its hello is accepted, then an *observer* or a *controller* (a hello with the control
//! token). Each kind has its own budget:
//! - waiting connections: at most [`Caps::waiting`]; a newcomer beyond it takes the place of
//!   the connection that has waited longest, which is told so (503 or a close frame). A
//!   crowd of slow connections cannot keep a new client out: each new one is served, and
//!   the slow ones are cut at their deadline anyway;
//! - observers: at most [`Caps::observers`]; one more is refused at its hello;
//! - controllers: token holders, never counted against the observers' budget, at most
//!   [`Caps::controllers`] at once.
//!
//! Beyond [`Caps::total`] open connections (evicted ones still finishing their answer
//! count), a newcomer is refused at once with a 503.

use std::collections::BTreeMap;
use std::time::Duration;

/// The budgets (see the module's doc).
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct Caps {
    pub waiting: usize,
    pub observers: usize,
    pub controllers: usize,
    pub total: usize,
}

impl Default for Caps {
    fn default() -> Self {
        Caps::with(128, 32)
    }
}

impl Caps {
    /// `waiting` and `observers` as given, 4 controllers, and room for 32 evicted
    /// connections still finishing their answer.
    pub fn with(waiting: usize, observers: usize) -> Self {
        let controllers = 4;
        Caps {
            waiting,
            observers,
            controllers,
            total: waiting + observers + controllers + 32,
        }
    }
}

/// How long a connection may take, and an observer may stay silent.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct Deadlines {
    /// From the TCP accept to a complete request head (the TLS handshake included).
    pub head: Duration,
    /// From the WebSocket upgrade to an accepted hello.
    pub hello: Duration,
    /// An observer that sends nothing (not even a ping) for this long is closed.
    pub observer_idle: Duration,
}

impl Default for Deadlines {
    fn default() -> Self {
        Deadlines {
            head: Duration::from_secs(5),
            hello: Duration::from_secs(5),
            observer_idle: Duration::from_secs(60),
        }
    }
}

/// What a connection is now.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Slot {
    Waiting,
    Observer,
    Controller,
    /// Told to go (its place was taken); still open while it says so.
    Evicted,
}

/// The answer to a new connection.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Arrival {
    /// Served.
    Admitted,
    /// Served, and connection `evict` (the longest waiting) must go to make room.
    AdmittedEvicting { evict: u64 },
    /// Refused at once: too many connections open.
    Full,
}

/// The kind of client a hello asks to be.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Joining {
    Observer,
    /// A hello for control with the right token.
    Controller,
}

/// Why a hello was refused.
#[derive(Clone, Copy, Debug, PartialEq, Eq, thiserror::Error)]
pub enum JoinRefused {
    #[error("the bridge already serves {0} observers (its limit)")]
    Observers(usize),
    #[error("the bridge already serves {0} clients holding the control token (its limit)")]
    Controllers(usize),
    /// The connection is not waiting (evicted, or already joined).
    #[error("this connection cannot join now")]
    NotWaiting,
}

/// The state machine (see the module's doc). Connection ids must grow with arrival time.
#[derive(Debug, Default)]
pub struct Admission {
    caps: Caps,
    open: BTreeMap<u64, Slot>,
}

impl Admission {
    pub fn new(caps: Caps) -> Self {
        Admission {
            caps,
            open: BTreeMap::new(),
        }
    }

    fn count(&self, slot: Slot) -> usize {
        self.open.values().filter(|s| **s == slot).count()
    }

    /// A new connection `id` (larger than every earlier one).
    pub fn arrive(&mut self, id: u64) -> Arrival {
        if self.open.len() >= self.caps.total {
            return Arrival::Full;
        }
        let evict = if self.count(Slot::Waiting) >= self.caps.waiting.max(1) {
            // Ids grow with time: the first waiting one has waited longest.
            self.open
                .iter()
                .find(|(_, s)| **s == Slot::Waiting)
                .map(|(id, _)| *id)
        } else {
            None
        };
        if let Some(e) = evict {
            self.open.insert(e, Slot::Evicted);
        }
        self.open.insert(id, Slot::Waiting);
        match evict {
            Some(evict) => Arrival::AdmittedEvicting { evict },
            None => Arrival::Admitted,
        }
    }

    /// A waiting connection's hello was accepted as `kind`, if its budget allows.
    pub fn join(&mut self, id: u64, kind: Joining) -> Result<(), JoinRefused> {
        if self.open.get(&id) != Some(&Slot::Waiting) {
            return Err(JoinRefused::NotWaiting);
        }
        let slot = match kind {
            Joining::Observer => {
                if self.count(Slot::Observer) >= self.caps.observers {
                    return Err(JoinRefused::Observers(self.caps.observers));
                }
                Slot::Observer
            }
            Joining::Controller => {
                if self.count(Slot::Controller) >= self.caps.controllers {
                    return Err(JoinRefused::Controllers(self.caps.controllers));
                }
                Slot::Controller
            }
        };
        self.open.insert(id, slot);
        Ok(())
    }

    /// What connection `id` is, if open.
    pub fn slot(&self, id: u64) -> Option<Slot> {
        self.open.get(&id).copied()
    }

    /// Connection `id` ended.
    pub fn leave(&mut self, id: u64) {
        self.open.remove(&id);
    }

    /// Open connections of each kind: (waiting, observers, controllers, evicted).
    #[cfg(test)]
    pub fn counts(&self) -> (usize, usize, usize, usize) {
        (
            self.count(Slot::Waiting),
            self.count(Slot::Observer),
            self.count(Slot::Controller),
            self.count(Slot::Evicted),
        )
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn caps() -> Caps {
        Caps {
            waiting: 3,
            observers: 2,
            controllers: 1,
            total: 8,
        }
    }

    #[test]
    fn a_crowd_of_waiting_connections_never_keeps_a_newcomer_out() {
        let mut a = Admission::new(caps());
        for id in 1..=3 {
            assert_eq!(a.arrive(id), Arrival::Admitted);
        }
        // 80 more slow connections: each is admitted and the oldest waiting one goes.
        for id in 4..=83 {
            assert_eq!(a.arrive(id), Arrival::AdmittedEvicting { evict: id - 3 });
            a.leave(id - 3);
        }
        assert_eq!(a.counts(), (3, 0, 0, 0));
        // The newest is one of the waiting: it can still say hello.
        assert_eq!(a.join(83, Joining::Observer), Ok(()));
        // An evicted one cannot.
        assert_eq!(a.join(1, Joining::Observer), Err(JoinRefused::NotWaiting));
    }

    #[test]
    fn observers_are_capped_and_never_take_a_controllers_place() {
        let mut a = Admission::new(caps());
        for id in 1..=3 {
            a.arrive(id);
        }
        assert_eq!(a.join(1, Joining::Observer), Ok(()));
        assert_eq!(a.join(2, Joining::Observer), Ok(()));
        assert_eq!(a.join(3, Joining::Observer), Err(JoinRefused::Observers(2)));
        assert_eq!(a.join(3, Joining::Controller), Ok(()));
        a.arrive(4);
        assert_eq!(
            a.join(4, Joining::Controller),
            Err(JoinRefused::Controllers(1))
        );
        a.leave(1);
        assert_eq!(a.join(4, Joining::Observer), Ok(()));
        assert_eq!(a.counts(), (0, 2, 1, 0));
    }

    #[test]
    fn joined_clients_do_not_count_as_waiting() {
        let mut a = Admission::new(caps());
        for id in 1..=3 {
            a.arrive(id);
            a.join(id, Joining::Observer).ok();
        }
        // Two observers joined, the third is still waiting (the observers were full).
        assert_eq!(a.counts(), (1, 2, 0, 0));
        assert_eq!(a.arrive(4), Arrival::Admitted);
        assert_eq!(a.arrive(5), Arrival::Admitted);
        assert_eq!(a.arrive(6), Arrival::AdmittedEvicting { evict: 3 });
    }

    #[test]
    fn beyond_the_total_newcomers_are_refused() {
        let mut a = Admission::new(caps());
        // Evicted connections still finishing count towards the total.
        for id in 1..=8 {
            assert_ne!(a.arrive(id), Arrival::Full);
        }
        assert_eq!(a.counts(), (3, 0, 0, 5));
        assert_eq!(a.arrive(9), Arrival::Full);
        a.leave(1);
        assert_eq!(a.arrive(10), Arrival::AdmittedEvicting { evict: 6 });
    }
}
