//! [`LiveSession`] held against the bridge's own rules on virtual time: each test wires the
//! page's session to the hub's connection machine ([`headcal_hub::Session`]) and the hub
//! over a simulated head ([`SimRobot`]), as `headcal serve` does, with a socket that can be
//! cut and a bridge that can be unreachable. Nothing sleeps; time is an argument.

use super::{LinkOutput, LiveSession, SocketEvent};
use crate::app::{App, Connection, Mode, StopAnswer};
use crate::robot::RobotRequest;
use headcal_core::protocol::{ClientMessage, Role, ServerMessage, SessionLimits};
use headcal_core::{HeadTiming, JointLimits, Joints, SimConfig, TimedHead};
use headcal_hub::session::{Admission, Frame, SessionOutput};
use headcal_hub::sim::{SimRobot, sim_description};
use headcal_hub::{HubConfig, Session, SessionConfig, SessionId};
use std::collections::VecDeque;

const TOKEN: &str = "test-token-123";
const URL: &str = "ws://127.0.0.1:8030/ws";

/// The page (app and live session), the bridge (one connection's rules and the hub over a
/// simulated head) and the socket between them, on one virtual clock.
struct Pair {
    now: f64,
    app: App,
    link: LiveSession,
    robot: SimRobot,
    /// The bridge's rules for the open connection, and its session id.
    conn: Option<(Session, SessionId)>,
    next_session: SessionId,
    /// The bridge can be reached (a new socket opens).
    reachable: bool,
    /// Events for the page, as the browser's socket queues them.
    to_page: VecDeque<SocketEvent>,
    /// Every frame the page sent, in order, with the connection it went on.
    wire: Vec<(SessionId, ClientMessage)>,
    /// The bridge pings every this many seconds and the browser answers by itself (its
    /// network stack, whatever the page's timers do); `None`: no pings.
    pongs_every: Option<f64>,
}

impl Pair {
    fn new(watch: bool) -> Pair {
        let sim = SimConfig {
            limits: JointLimits::paper(),
            ..SimConfig::random(7, 10f64.to_radians())
        };
        let description = sim_description("simulated iCub head", &sim, Joints::splat(0.5), 100.0);
        let head = TimedHead::new(sim, HeadTiming::default());
        let mut config = HubConfig::new();
        config.limits = SessionLimits::default();
        let robot = SimRobot::new(config, description, head);
        let now = robot.now();
        Pair {
            now,
            app: App::new(Mode::Live),
            link: LiveSession::new(URL.into(), Some(TOKEN.into()), watch),
            robot,
            conn: None,
            next_session: 1,
            reachable: true,
            to_page: VecDeque::new(),
            wire: Vec::new(),
            pongs_every: Some(headcal_hub::lease_ping_s(&SessionLimits::default())),
        }
    }

    /// A controlling page, connected.
    fn connected() -> Pair {
        let mut p = Pair::new(false);
        p.link.connect(p.now, &mut p.app);
        p.settle();
        assert!(
            matches!(
                p.app.connection(),
                Connection::Connected {
                    controller: true,
                    ..
                }
            ),
            "{:?}",
            p.app.connection()
        );
        p
    }

    /// Carries out what the page's session asks, then what the bridge answers, until quiet.
    fn settle(&mut self) {
        for _ in 0..100 {
            let mut busy = false;
            while let Some(o) = self.link.poll_output() {
                busy = true;
                self.page_output(o);
            }
            busy |= self.bridge_outputs();
            while let Some(e) = self.to_page.pop_front() {
                busy = true;
                self.link.handle_event(self.now, e, &mut self.app);
            }
            // The app's requests go out the way the shell's `route` sends them.
            while let Some(r) = self.app.poll_request() {
                busy = true;
                self.link.send(self.now, &r, &mut self.app);
            }
            if !busy {
                return;
            }
        }
        panic!("the pair never went quiet");
    }

    fn page_output(&mut self, o: LinkOutput) {
        match o {
            LinkOutput::Open(url) => {
                assert_eq!(url, URL);
                self.cut_quietly();
                if self.reachable {
                    let config = SessionConfig {
                        token: TOKEN.into(),
                        limits: SessionLimits::default(),
                        hello_s: 5.0,
                        observer_idle_s: 60.0,
                    };
                    let id = self.next_session;
                    self.next_session += 1;
                    self.conn = Some((Session::new(config, self.now), id));
                    self.to_page.push_back(SocketEvent::Open);
                } else {
                    self.to_page.push_back(SocketEvent::Closed {
                        code: 1006,
                        reason: String::new(),
                    });
                }
            }
            LinkOutput::Send(m) => {
                let Some((rules, id)) = self.conn.as_mut() else {
                    panic!("a frame sent with no socket: {m:?}");
                };
                self.wire.push((*id, m.clone()));
                let text = serde_json::to_string(&m).unwrap();
                rules.handle_frame(self.now, Frame::Text(&text));
                // The edge carries out what each frame asks before it reads the next.
                self.bridge_outputs();
            }
            LinkOutput::Close => self.cut_quietly(),
        }
    }

    /// The connection ends from the page's side: the bridge's hub hears of it.
    fn cut_quietly(&mut self) {
        if let Some((rules, id)) = self.conn.take() {
            if rules.joined() {
                self.robot.leave(self.now, id);
            }
        }
    }

    /// The socket drops under the page (a network cut): both sides see it.
    fn cut(&mut self) {
        self.cut_quietly();
        self.to_page.push_back(SocketEvent::Closed {
            code: 1006,
            reason: String::new(),
        });
    }

    /// The bridge's rules and hub: their outputs carried out. Whether anything happened.
    fn bridge_outputs(&mut self) -> bool {
        let mut busy = false;
        let Some((rules, id)) = self.conn.as_mut() else {
            while self.robot.poll_outgoing().is_some() {}
            return false;
        };
        let id = *id;
        while let Some(out) = rules.poll_output() {
            busy = true;
            match out {
                SessionOutput::Reply(m) => self.to_page.push_back(message(&m)),
                SessionOutput::Heard => {
                    self.robot.advance(self.now);
                    self.robot.hub_mut().heard(self.now, id);
                }
                SessionOutput::Alive => {
                    self.robot.advance(self.now);
                    self.robot.hub_mut().alive(self.now, id);
                }
                SessionOutput::Hub(m) => self.robot.handle(self.now, id, m),
                SessionOutput::Join {
                    client,
                    want_control,
                } => {
                    self.robot.join(self.now, id, &client, want_control);
                    rules.admitted(self.now, Admission::Admitted);
                }
                SessionOutput::Close { .. } => {
                    self.conn = None;
                    self.robot.leave(self.now, id);
                    self.to_page.push_back(SocketEvent::Closed {
                        code: 1008,
                        reason: "closed by the bridge".into(),
                    });
                    return true;
                }
            }
        }
        while let Some(t) = self.robot.poll_outgoing() {
            if t.to.contains(&id) {
                busy = true;
                self.to_page.push_back(message(&t.message));
            }
        }
        busy
    }

    /// Virtual time passes to `t`: the robot runs, the page's tick comes at `t`.
    fn tick_at(&mut self, t: f64) {
        if let Some(every) = self.pongs_every {
            // The browser's pongs between the page's ticks: the page's code runs not.
            let mut next = (self.now / every).floor() * every + every;
            while next < t {
                self.robot.advance(next);
                self.now = next;
                if let Some((rules, _)) = self.conn.as_mut() {
                    rules.handle_frame(next, Frame::Control);
                }
                self.bridge_outputs();
                next += every;
            }
        }
        self.robot.advance(t);
        self.now = t;
        if let Some((rules, _)) = self.conn.as_mut() {
            rules.handle_timeout(t);
        }
        self.settle();
        self.app.tick(t);
        self.link.handle_timeout(t, &mut self.app);
        self.settle();
    }

    /// The frames the page sent on connection `id`, in order.
    fn sent_on(&self, id: SessionId) -> Vec<&ClientMessage> {
        self.wire
            .iter()
            .filter(|(s, _)| *s == id)
            .map(|(_, m)| m)
            .collect()
    }

    fn log_has(&self, text: &str) -> bool {
        self.app.log.iter().any(|l| l.text.contains(text))
    }
}

fn message(m: &ServerMessage) -> SocketEvent {
    SocketEvent::Message(serde_json::to_string(m).unwrap())
}

fn is_stop(m: &ClientMessage) -> bool {
    matches!(m, ClientMessage::Stop { .. })
}

/// A STOP goes out ahead of every frame still queued, and a move queued before it never
/// goes out at all (it would run after the stop).
#[test]
fn a_stop_is_never_queued_behind_other_frames() {
    let mut p = Pair::connected();
    let target = Joints::new(0.1, 0.0, 0.0);
    // Requests the shell has not carried out yet: a move, a sample, then STOP.
    p.link
        .send(p.now, &RobotRequest::Move { target }, &mut p.app);
    p.link
        .send(p.now, &RobotRequest::Sample { count: 5 }, &mut p.app);
    p.app.stop_now(p.now);
    let r = p.app.poll_request().unwrap();
    assert_eq!(r, RobotRequest::Stop, "the app's outbox puts STOP first");
    p.link.send(p.now, &r, &mut p.app);
    let first = p.link.poll_output().unwrap();
    assert!(
        matches!(&first, LinkOutput::Send(m) if is_stop(m)),
        "{first:?}"
    );
    let rest: Vec<LinkOutput> = std::iter::from_fn(|| p.link.poll_output()).collect();
    assert!(
        rest.iter().all(|o| !matches!(
            o,
            LinkOutput::Send(ClientMessage::Move { .. } | ClientMessage::Sample { .. })
        )),
        "nothing that moves follows a STOP: {rest:?}"
    );
    assert!(p.log_has("not sent (a STOP went first): move"));
    // The app's own outbox: STOP jumps a queued apply_zero too.
    let mut app = App::new(Mode::Live);
    app.set_connection(Connection::Connected {
        session: "s1".into(),
        controller: true,
    });
    app.stop_now(0.0);
    assert_eq!(app.poll_request(), Some(RobotRequest::Stop));
}

/// A STOP pressed while the link is down is said loudly, kept, and sent first thing on
/// the next connection; the bridge's answer to it (its own id) confirms it.
#[test]
fn a_stop_pressed_while_the_link_is_down_goes_out_first_when_it_is_back() {
    let mut p = Pair::connected();
    let first = p.conn.as_ref().unwrap().1;
    p.reachable = false;
    p.cut();
    p.settle();
    assert!(matches!(
        p.app.connection(),
        Connection::Reconnecting { .. }
    ));
    p.app.stop_now(p.now);
    p.settle();
    let note = p.app.stop_note(false);
    assert!(note.loud && note.text.contains("STOP NOT SENT"), "{note:?}");
    assert!(p.link.stop_pending());
    // Retries while the bridge is unreachable keep it.
    let t0 = p.now;
    p.tick_at(t0 + 0.6);
    assert!(p.link.stop_pending() && p.conn.is_none());
    p.reachable = true;
    let mut t = p.now;
    while p.conn.is_none() {
        t += 0.25;
        assert!(t < t0 + 30.0, "never reconnected");
        p.tick_at(t);
    }
    let second = p.conn.as_ref().unwrap().1;
    assert_ne!(first, second);
    let sent = p.sent_on(second);
    assert!(matches!(sent[0], ClientMessage::Hello { .. }), "{sent:?}");
    // The hello and its streams' subscribe go out together; the STOP is the first request
    // once the hello is answered.
    assert!(
        matches!(sent[1], ClientMessage::Subscribe { .. }),
        "{sent:?}"
    );
    assert!(
        is_stop(sent[2]),
        "the STOP first after the hello's answer: {sent:?}"
    );
    assert!(!p.link.stop_pending());
    p.tick_at(t + 0.1);
    assert_eq!(p.app.stop_answer, Some(StopAnswer::Stopped));
    assert!(!p.app.stop_note(false).loud);
}

/// A STOP sent on a socket that closed before its answer may never have reached the
/// bridge: it is sent again on the next connection, and confirmed by that answer only.
#[test]
fn a_stop_is_never_dropped_across_a_reconnect() {
    let mut p = Pair::connected();
    p.app.stop_now(p.now);
    let r = p.app.poll_request().unwrap();
    p.link.send(p.now, &r, &mut p.app);
    let LinkOutput::Send(stop) = p.link.poll_output().unwrap() else {
        panic!("no frame")
    };
    assert!(is_stop(&stop));
    // The socket drops with the STOP still in the browser's buffer: it never arrived.
    p.cut();
    p.settle();
    assert!(p.link.stop_pending(), "an unanswered STOP is kept");
    assert_eq!(p.app.stop_answer, None, "nothing confirmed it");
    let t0 = p.now;
    let mut t = t0;
    while p.conn.is_none() {
        t += 0.25;
        assert!(t < t0 + 30.0, "never reconnected");
        p.tick_at(t);
    }
    let id = p.conn.as_ref().unwrap().1;
    let sent = p.sent_on(id);
    assert!(is_stop(sent[2]), "{sent:?}");
    assert_ne!(sent[2].id(), stop.id(), "a fresh id for the new request");
    // The robot confirms the stop within the hub's STOP_CONFIRM_S.
    p.tick_at(t + 0.1);
    assert_eq!(p.app.stop_answer, Some(StopAnswer::Stopped));
}

/// Only the bridge's `stopped` answering one of this page's STOP ids confirms it: another
/// console's stop, the watchdog's, or an answer that says the robot did not take it does
/// not.
#[test]
fn a_stop_is_never_falsely_confirmed() {
    let mut p = Pair::connected();
    p.app.stop_now(p.now);
    let r = p.app.poll_request().unwrap();
    p.link.send(p.now, &r, &mut p.app);
    let LinkOutput::Send(ClientMessage::Stop { id }) = p.link.poll_output().unwrap() else {
        panic!("no stop")
    };
    let stopped = |id: Option<u64>, confirmed: bool| ServerMessage::Stopped {
        id,
        encoders: Joints::ZERO,
        reason: "stop requested".into(),
        stop_confirmed: confirmed,
    };
    let feed = |p: &mut Pair, m: ServerMessage| {
        p.link.handle_event(p.now, message(&m), &mut p.app);
    };
    // Someone else's stop (broadcast without an id), and an id that is not a STOP of ours.
    feed(&mut p, stopped(None, true));
    feed(&mut p, stopped(Some(id + 1000), true));
    assert_eq!(p.app.stop_answer, None);
    assert!(p.app.stop_note(false).text.is_empty());
    // Ours, not confirmed by the robot: loud.
    feed(&mut p, stopped(Some(id), false));
    assert!(matches!(
        p.app.stop_answer,
        Some(StopAnswer::Unconfirmed(_))
    ));
    let note = p.app.stop_note(false);
    assert!(note.loud && note.text.contains("NOT CONFIRMED"), "{note:?}");
}

/// A STOP the browser refused to send is this page's loudest news, beside the button.
#[test]
fn a_stop_not_sent_is_said_loudly() {
    let mut p = Pair::connected();
    p.app.stop_now(p.now);
    let r = p.app.poll_request().unwrap();
    p.link.send(p.now, &r, &mut p.app);
    let LinkOutput::Send(stop) = p.link.poll_output().unwrap() else {
        panic!("no frame")
    };
    p.link
        .send_failed(p.now, &stop, "InvalidStateError", &mut p.app);
    let note = p.app.stop_note(false);
    assert!(note.loud, "{note:?}");
    assert!(note.text.contains("STOP NOT SENT"), "{note:?}");
    assert!(note.text.contains("InvalidStateError"), "{note:?}");
    assert!(
        p.link.stop_pending(),
        "and it goes again on the next connection"
    );
}

/// Issue 20, point 4: after a lost link the page reconnects watching only; control comes
/// back only with the technician's click on Request control.
#[test]
fn control_is_not_retaken_after_a_reconnect_without_a_click() {
    let mut p = Pair::connected();
    assert!(p.robot.hub().controller().is_some());
    p.cut();
    p.settle();
    let t0 = p.now;
    let mut t = t0;
    while !p.app.connection().is_connected() {
        t += 0.25;
        assert!(t < t0 + 30.0, "never reconnected");
        p.tick_at(t);
    }
    let id = p.conn.as_ref().unwrap().1;
    let hello = p.sent_on(id)[0].clone();
    assert!(
        matches!(
            hello,
            ClientMessage::Hello {
                role: Role::Observe,
                token: None,
                ..
            }
        ),
        "{hello:?}"
    );
    // Time passes: nothing asks for control by itself.
    for k in 1..=20 {
        p.tick_at(t + k as f64);
    }
    assert_eq!(p.robot.hub().controller(), None);
    assert!(matches!(
        p.app.connection(),
        Connection::Connected {
            controller: false,
            ..
        }
    ));
    assert!(
        p.wire
            .iter()
            .all(|(s, m)| *s != id || !matches!(m, ClientMessage::RequestControl { .. }))
    );
    // The click.
    p.link.request_control(p.now, TOKEN, &mut p.app).unwrap();
    p.settle();
    assert_eq!(p.robot.hub().controller(), Some(id));
    assert!(matches!(
        p.app.connection(),
        Connection::Connected {
            controller: true,
            ..
        }
    ));
}

/// Issue 17: a console in a tab hidden for minutes, whose timers the browser holds back to
/// one a minute (no worker to keep the ticks, as under a strict content security policy).
/// The bridge's pings, which the browser answers by itself, keep its lease: it is still in
/// control when it wakes, and nothing moved meanwhile.
#[test]
fn a_hidden_tab_ticking_once_a_minute_keeps_control_through_the_bridges_pings() {
    let mut p = Pair::connected();
    let t0 = p.now;
    for k in 1..=3 {
        p.tick_at(t0 + 60.0 * k as f64);
    }
    assert!(p.robot.hub().controller().is_some(), "the lease held");
    assert!(matches!(
        p.app.connection(),
        Connection::Connected {
            controller: true,
            ..
        }
    ));
    assert!(!p.log_has("control lost"), "{:?}", p.app.log);
    assert!(
        !p.robot.head().is_moving(),
        "nothing moved while the tab was hidden"
    );
}

/// Without the bridge's pings the same tab loses its lease: it is told why in plain words
/// when it wakes, observes, and neither moves the head nor asks for control by itself.
#[test]
fn a_hidden_tab_that_lost_its_lease_says_so_and_moves_nothing() {
    let mut p = Pair::connected();
    p.pongs_every = None;
    let id = p.conn.as_ref().unwrap().1;
    let t0 = p.now;
    let before = p.wire.len();
    p.tick_at(t0 + 60.0);
    assert_eq!(p.robot.hub().controller(), None);
    assert!(matches!(
        p.app.connection(),
        Connection::Connected {
            controller: false,
            ..
        }
    ));
    let said = p
        .app
        .log
        .iter()
        .find(|l| l.text.starts_with("control lost"))
        .map(|l| l.text.clone())
        .expect("the page says control was lost");
    assert!(said.contains("60 s"), "{said}");
    assert!(said.contains("Request control"), "{said}");
    assert!(
        !p.log_has("another client controls"),
        "no other client took it: {:?}",
        p.app.log
    );
    for k in 1..=5 {
        p.tick_at(t0 + 60.0 + k as f64);
    }
    let after: Vec<_> = p.wire[before..]
        .iter()
        .filter(|(s, _)| *s == id)
        .map(|(_, m)| m)
        .collect();
    assert!(
        after
            .iter()
            .all(|m| matches!(m, ClientMessage::Ping { .. })),
        "only pings after the lease ended: {after:?}"
    );
    assert_eq!(p.robot.hub().controller(), None);
}
