//! A STOP is never lost, and never claimed when it was not carried out: the real bridge
//! with its simulated robot, through the socket.

use headcal_testkit::serve::{Bridge, SECS};
use serde_json::json;

const BIN: &str = env!("CARGO_BIN_EXE_headcal");

/// With the robot link lost, a `stop` cannot be known to arrive: its answer says so
/// (`stop_confirmed: false`), to the sender and to every other console. (It used to say
/// `stopped`, "stop requested", as if the head had been stopped.)
#[test]
fn a_stop_with_the_robot_link_lost_is_answered_not_confirmed() {
    let bridge = Bridge::start(BIN, &["--allow-faults"]);
    let mut ctl = bridge.controller();
    let mut observer = bridge.observer();
    let r = ctl.request(json!({"type":"inject","fault":{"kind":"link_drop"}}));
    assert_eq!(r["type"], "ack", "{r}");
    ctl.expect(SECS(5), "link_lost", |m| {
        m["type"] == "status" && m["state"] == "link_lost"
    });
    for (name, ws) in [("observer", &mut observer), ("controller", &mut ctl)] {
        let answer = ws.request(json!({"type":"stop"}));
        assert_eq!(answer["type"], "stopped", "{name}: {answer}");
        assert_eq!(answer["stop_confirmed"], false, "{name}: {answer}");
        let reason = answer["reason"].as_str().unwrap_or_default();
        assert!(
            reason.contains("NOT confirmed: the robot link is lost"),
            "{name}: {reason}"
        );
    }
    let told = observer.expect(SECS(5), "the controller's stop, told", |m| {
        m["type"] == "stopped" && m["id"].is_null()
    });
    assert_eq!(told["stop_confirmed"], false, "{told}");
}

/// On a working link the answer says the robot took the stop.
#[test]
fn a_stop_on_a_working_link_is_answered_confirmed() {
    let bridge = Bridge::start(BIN, &[]);
    let mut ctl = bridge.controller();
    let answer = ctl.request(json!({"type":"stop"}));
    assert_eq!(answer["type"], "stopped", "{answer}");
    assert_eq!(answer["stop_confirmed"], true, "{answer}");
}
