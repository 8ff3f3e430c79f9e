//! The robot thread on real threads with scripted robot links: a frozen board, a blocked
//! poll or move, a full outbox; what reaches the link, and when.

use super::*;
use crate::link::LinkError;
use headcal_core::protocol::{ClientMessage, SessionLimits};
use headcal_core::{Joints, Observation, SimConfig};
use std::sync::atomic::{AtomicBool, Ordering};
use std::sync::mpsc;

/// A robot link whose calls block while `frozen` is set, as a board whose process was
/// stopped (SIGSTOP): a YARP reply that never comes.
struct FrozenLink {
    frozen: Arc<AtomicBool>,
    moving: bool,
}

impl FrozenLink {
    fn wait(&self) {
        let until = Instant::now() + Duration::from_secs(10);
        while self.frozen.load(Ordering::SeqCst) && Instant::now() < until {
            std::thread::sleep(Duration::from_millis(1));
        }
    }
}

impl HeadLink for FrozenLink {
    fn description(&self) -> headcal_core::protocol::RobotDescription {
        headcal_hub::sim::sim_description(
            "frozen",
            &SimConfig::default(),
            Joints::splat(0.5),
            100.0,
        )
    }
    fn poll(&mut self, _now: f64) -> Result<(), LinkError> {
        self.wait();
        Ok(())
    }
    fn take_imu(&mut self) -> Vec<(f64, Observation)> {
        Vec::new()
    }
    fn encoders(&self) -> Joints {
        Joints::ZERO
    }
    fn start_move(&mut self, _target: Joints, _speed: Joints) -> Result<(), LinkError> {
        self.wait();
        self.moving = true;
        Ok(())
    }
    fn is_moving(&self) -> bool {
        self.moving
    }
    fn stop(&mut self) -> Result<(), LinkError> {
        self.wait();
        self.moving = false;
        Ok(())
    }
}

/// A robot link that records its calls in order, whose polls or moves block for a
/// given time when asked (a YARP reconnect's connects, a move's RPC whose reply is
/// late).
#[derive(Clone, Default)]
struct Script {
    calls: Arc<std::sync::Mutex<Vec<(&'static str, Instant)>>>,
    /// The next poll blocks this long (milliseconds; 0: not).
    slow_poll_ms: Arc<std::sync::atomic::AtomicU64>,
    /// Every move's call blocks this long (milliseconds).
    slow_move_ms: Arc<std::sync::atomic::AtomicU64>,
}

struct ScriptedLink {
    script: Script,
    moving: bool,
}

impl Script {
    fn log(&self, call: &'static str) {
        self.calls.lock().unwrap().push((call, Instant::now()));
    }
    fn calls(&self) -> Vec<(&'static str, Instant)> {
        self.calls.lock().unwrap().clone()
    }
    fn names(&self) -> Vec<&'static str> {
        self.calls().into_iter().map(|(n, _)| n).collect()
    }
    fn when(&self, call: &str) -> Option<Instant> {
        self.calls()
            .into_iter()
            .find(|(n, _)| *n == call)
            .map(|(_, t)| t)
    }
}

impl HeadLink for ScriptedLink {
    fn description(&self) -> headcal_core::protocol::RobotDescription {
        headcal_hub::sim::sim_description(
            "scripted",
            &SimConfig::default(),
            Joints::splat(0.5),
            100.0,
        )
    }
    fn poll(&mut self, _now: f64) -> Result<(), LinkError> {
        let ms = self.script.slow_poll_ms.swap(0, Ordering::SeqCst);
        if ms > 0 {
            self.script.log("slow poll");
            std::thread::sleep(Duration::from_millis(ms));
            self.script.log("slow poll returned");
        }
        Ok(())
    }
    fn take_imu(&mut self) -> Vec<(f64, Observation)> {
        Vec::new()
    }
    fn encoders(&self) -> Joints {
        Joints::ZERO
    }
    fn start_move(&mut self, _target: Joints, _speed: Joints) -> Result<(), LinkError> {
        self.script.log("start_move");
        let ms = self.script.slow_move_ms.load(Ordering::SeqCst);
        std::thread::sleep(Duration::from_millis(ms));
        self.script.log("start_move returned");
        self.moving = true;
        Ok(())
    }
    fn is_moving(&self) -> bool {
        self.moving
    }
    fn stop(&mut self) -> Result<(), LinkError> {
        self.script.log("stop");
        self.moving = false;
        Ok(())
    }
}

fn options() -> HubOptions {
    HubOptions {
        data_dir: None,
        time_scale: 1.0,
        allow_faults: false,
        limits: SessionLimits::default(),
        imu_preset: None,
    }
}

/// The robot thread on `script`'s link: its inbox and its handle.
fn start(script: &Script) -> (mpsc::Sender<ToHub>, std::thread::JoinHandle<Parting>) {
    let link = ScriptedLink {
        script: script.clone(),
        moving: false,
    };
    let (tx, rx) = mpsc::channel();
    let robot = {
        let tx = tx.clone();
        std::thread::spawn(move || run(Box::new(link), None, options(), rx, tx))
    };
    (tx, robot)
}

/// A move sent while a poll is blocked (a reconnect's connects), then a STOP: the stop
/// reaches the link as soon as the poll returns, and the move queued before it is never
/// sent (it is answered as refused); the STOP is confirmed. (The link's thread used to
/// carry its jobs strictly in order: the cancelled move started the head, then the stop
/// came.)
#[test]
fn a_stop_overtakes_a_move_queued_behind_a_blocked_poll() {
    let script = Script::default();
    let (tx, robot) = start(&script);
    let (mut ctl, _c1) = client(&tx, 1, true);
    first(&mut ctl, |v| v["type"] == "hello");
    script.slow_poll_ms.store(300, Ordering::SeqCst);
    while script.when("slow poll").is_none() {
        std::thread::sleep(Duration::from_millis(1));
    }
    let message = |session, message| ToHub::Message { session, message };
    tx.send(message(
        1,
        ClientMessage::Move {
            id: 1,
            target: Joints::new(0.5, 0.0, 0.0),
        },
    ))
    .unwrap();
    tx.send(message(1, ClientMessage::Stop { id: 2 })).unwrap();
    let (refused, _) = first(&mut ctl, |v| v["id"] == 1);
    assert_eq!(refused["type"], "error", "{refused}");
    assert!(
        refused["message"].as_str().unwrap().contains("a stop came"),
        "{refused}"
    );
    // Answered unconfirmed at 50 ms (the poll still blocks), then confirmed when taken.
    let (late, _) = first(&mut ctl, |v| {
        v["type"] == "stopped" && v["stop_confirmed"] == true
    });
    let names = script.names();
    assert!(!names.contains(&"start_move"), "{names:?}: {late}");
    let returned = script.when("slow poll returned").unwrap();
    let stopped = script.when("stop").expect("the stop reached the link");
    assert!(
        stopped.duration_since(returned) < Duration::from_millis(50),
        "the stop came {:?} after the poll returned",
        stopped.duration_since(returned)
    );
    tx.send(ToHub::Shutdown).unwrap();
    robot.join().unwrap();
}

/// A STOP while a move's call is blocked on the link (a reply that is late): answered
/// within 100 ms, unconfirmed, then sent the moment the call returns (the link is one
/// connection: a call in progress cannot be overtaken), and its confirmation told.
#[test]
fn a_stop_while_a_moves_call_is_blocked_is_sent_when_the_call_returns() {
    let script = Script::default();
    script.slow_move_ms.store(400, Ordering::SeqCst);
    let (tx, robot) = start(&script);
    let (mut ctl, _c1) = client(&tx, 1, true);
    let (mut obs, _c2) = client(&tx, 2, false);
    first(&mut ctl, |v| v["type"] == "hello");
    first(&mut obs, |v| v["type"] == "hello");
    let message = |session, message| ToHub::Message { session, message };
    tx.send(message(
        1,
        ClientMessage::Move {
            id: 1,
            target: Joints::new(0.5, 0.0, 0.0),
        },
    ))
    .unwrap();
    while script.when("start_move").is_none() {
        std::thread::sleep(Duration::from_millis(1));
    }
    std::thread::sleep(Duration::from_millis(50));
    tx.send(message(2, ClientMessage::Stop { id: 7 })).unwrap();
    let (answer, took) = first(&mut obs, |v| v["type"] == "stopped" && v["id"] == 7);
    assert!(took < Duration::from_millis(100), "answered after {took:?}");
    assert_eq!(answer["stop_confirmed"], false, "{answer}");
    let (late, _) = first(&mut obs, |v| {
        v["type"] == "stopped" && v["stop_confirmed"] == true
    });
    let returned = script.when("start_move returned").unwrap();
    let stopped = script.when("stop").expect("the stop reached the link");
    let after = stopped.duration_since(returned);
    assert!(
        after < Duration::from_millis(50),
        "the stop came {after:?} after the move's call returned: {late}"
    );
    tx.send(ToHub::Shutdown).unwrap();
    robot.join().unwrap();
}

/// A STOP from a reading client while another's outbox is full reaches the link and is
/// answered; the client with the full outbox, which cannot take its copy, is cut. Then
/// that client's own STOP, on its way when it was cut, still reaches the link, and the
/// other client is told. (A message from a cut connection used to be dropped, its STOP
/// too.)
#[test]
fn a_stop_from_or_beside_a_full_outbox_reaches_the_link() {
    let script = Script::default();
    let (tx, robot) = start(&script);
    let (mut obs, _c2) = client(&tx, 2, false);
    first(&mut obs, |v| v["type"] == "hello");
    // Client 1 with an outbox of 4 places, filled by its own hello and pongs.
    let listener = std::net::TcpListener::bind("127.0.0.1:0").unwrap();
    let mut ours = TcpStream::connect(listener.local_addr().unwrap()).unwrap();
    let (theirs, _) = listener.accept().unwrap();
    let (out, mut full) = tokio::sync::mpsc::channel(4);
    tx.send(ToHub::Join {
        session: 1,
        client: "stuck".into(),
        want_control: true,
        out,
        socket: theirs,
    })
    .unwrap();
    let message = |session, message| ToHub::Message { session, message };
    for i in 0..3 {
        tx.send(message(1, ClientMessage::Ping { id: 10 + i }))
            .unwrap();
    }
    // The observer's STOP beside the full outbox.
    tx.send(message(2, ClientMessage::Stop { id: 5 })).unwrap();
    let (answer, _) = first(&mut obs, |v| v["type"] == "stopped" && v["id"] == 5);
    assert_eq!(answer["stop_confirmed"], true, "{answer}");
    assert_eq!(script.names().iter().filter(|n| **n == "stop").count(), 1);
    // The stuck client's own STOP, sent before it could know it was cut.
    tx.send(message(1, ClientMessage::Stop { id: 6 })).unwrap();
    let (told, _) = first(&mut obs, |v| {
        v["type"] == "stopped" && v["id"].is_null() && v["stop_confirmed"] == true
    });
    assert_eq!(
        script.names().iter().filter(|n| **n == "stop").count(),
        2,
        "{told}"
    );
    // Cut: its socket is shut by the robot thread.
    ours.set_read_timeout(Some(Duration::from_secs(5))).unwrap();
    let mut b = [0u8; 1];
    assert_eq!(std::io::Read::read(&mut ours, &mut b).unwrap_or(0), 0);
    // Its outbox holds what fitted, never the answer to its STOP.
    let mut held = Vec::new();
    while let Ok(Outgoing::Text(t)) = full.try_recv() {
        held.push(t.to_string());
    }
    assert_eq!(held.len(), 4, "{held:?}");
    assert!(!held.iter().any(|t| t.contains(r#""id":6"#)), "{held:?}");
    tx.send(ToHub::Shutdown).unwrap();
    robot.join().unwrap();
}

/// A client of the robot thread: its outbox and its end of a socket pair.
fn client(
    tx: &mpsc::Sender<ToHub>,
    session: u64,
    want_control: bool,
) -> (tokio::sync::mpsc::Receiver<Outgoing>, TcpStream) {
    let listener = std::net::TcpListener::bind("127.0.0.1:0").unwrap();
    let ours = TcpStream::connect(listener.local_addr().unwrap()).unwrap();
    let (theirs, _) = listener.accept().unwrap();
    let (out, rx) = tokio::sync::mpsc::channel(4096);
    tx.send(ToHub::Join {
        session,
        client: format!("c{session}"),
        want_control,
        out,
        socket: theirs,
    })
    .unwrap();
    (rx, ours)
}

/// The first message in `rx` whose JSON `pick` accepts, and how long it took.
fn first(
    rx: &mut tokio::sync::mpsc::Receiver<Outgoing>,
    pick: impl Fn(&serde_json::Value) -> bool,
) -> (serde_json::Value, Duration) {
    let t0 = Instant::now();
    loop {
        if t0.elapsed() > Duration::from_secs(8) {
            panic!("nothing matching within 8 s");
        }
        match rx.try_recv() {
            Ok(Outgoing::Text(t)) => {
                let v: serde_json::Value = serde_json::from_str(&t).unwrap();
                if pick(&v) {
                    return (v, t0.elapsed());
                }
            }
            Ok(_) => {}
            Err(_) => std::thread::sleep(Duration::from_millis(1)),
        }
    }
}

/// Issue 17: with the board frozen (every link call blocks), a STOP is still answered
/// within 100 ms (not confirmed), other clients' pings keep their timing, and the
/// watchdog stops a silent controller's move at its deadline. (The link's calls used to
/// run on the robot thread, which then waited for the board like everything else.)
#[test]
fn a_frozen_board_delays_nothing_but_itself() {
    let frozen = Arc::new(AtomicBool::new(false));
    let link = FrozenLink {
        frozen: frozen.clone(),
        moving: false,
    };
    let opts = HubOptions {
        data_dir: None,
        time_scale: 1.0,
        allow_faults: false,
        limits: SessionLimits::default(),
        imu_preset: None,
    };
    let (tx, rx) = mpsc::channel();
    let robot = {
        let tx = tx.clone();
        std::thread::spawn(move || run(Box::new(link), None, opts, rx, tx))
    };
    let (mut ctl, _c1) = client(&tx, 1, true);
    let (mut obs, _c2) = client(&tx, 2, false);
    first(&mut ctl, |v| v["type"] == "hello");
    first(&mut obs, |v| v["type"] == "hello");
    let message = |session, message| ToHub::Message { session, message };
    // A move on a working board, then the board freezes.
    tx.send(message(
        1,
        ClientMessage::Move {
            id: 1,
            target: Joints::new(0.5, 0.0, 0.0),
        },
    ))
    .unwrap();
    first(&mut ctl, |v| v["type"] == "ack" && v["id"] == 1);
    frozen.store(true, Ordering::SeqCst);
    let silent_from = Instant::now();
    std::thread::sleep(Duration::from_millis(50));
    // Another client's pings keep their timing.
    let mut pings: Vec<Duration> = (0..20u64)
        .map(|i| {
            tx.send(message(2, ClientMessage::Ping { id: 100 + i }))
                .unwrap();
            let (_, took) = first(&mut obs, |v| v["type"] == "pong" && v["id"] == 100 + i);
            std::thread::sleep(Duration::from_millis(10));
            took
        })
        .collect();
    pings.sort();
    assert!(pings[18] < Duration::from_millis(50), "pings {pings:?}");
    // The watchdog stops the silent controller's move at its deadline (1 s).
    let (status, _) = first(&mut obs, |v| {
        v["type"] == "status" && v["state"] == "watchdog"
    });
    let at = silent_from.elapsed();
    assert!(
        at < Duration::from_millis(1200),
        "watchdog after {at:?}: {status}"
    );
    // The observer's STOP: answered within 100 ms, and honestly.
    tx.send(message(2, ClientMessage::Stop { id: 7 })).unwrap();
    let (answer, took) = first(&mut obs, |v| v["type"] == "stopped" && v["id"] == 7);
    assert!(took < Duration::from_millis(100), "answered after {took:?}");
    assert_eq!(answer["stop_confirmed"], false, "{answer}");
    // A board that answers nothing for 5 s is a lost link.
    let (lost, _) = first(&mut obs, |v| {
        v["type"] == "status" && v["state"] == "link_lost"
    });
    let at = silent_from.elapsed();
    assert!(
        (LINK_STUCK..LINK_STUCK + Duration::from_millis(500)).contains(&at),
        "link_lost after {at:?}: {lost}"
    );
    // Thawed: it is stopped and watched, then back.
    frozen.store(false, Ordering::SeqCst);
    let (ok, _) = first(&mut obs, |v| {
        v["type"] == "status" && v["state"] == "link_ok"
    });
    assert!(ok["message"].as_str().unwrap().contains("stopped"), "{ok}");
    tx.send(ToHub::Shutdown).unwrap();
    robot.join().unwrap();
}
