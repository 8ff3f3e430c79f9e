//! What the link tells the operator beyond its errors (why a reconnect fails, how moves
//! end, a fallback taken), each said once per change rather than once per retry or move.

use std::collections::HashMap;

/// Where notices go: `headcal serve` prints them on stderr.
pub type NoticeSink = Box<dyn FnMut(&str) + Send>;

/// Notices kept while no sink is set (the oldest are dropped beyond this).
const KEPT: usize = 64;

/// The link's notices: each topic's text is said again only when it changes.
#[derive(Default)]
pub struct Notices {
    sink: Option<NoticeSink>,
    pending: Vec<String>,
    last: HashMap<&'static str, String>,
}

impl Notices {
    /// Says `text` on `topic`, unless the last thing said on it was the same text.
    pub fn say(&mut self, topic: &'static str, text: String) {
        if self.last.get(topic) == Some(&text) {
            return;
        }
        self.last.insert(topic, text.clone());
        match self.sink.as_mut() {
            Some(sink) => sink(&text),
            None => {
                if self.pending.len() == KEPT {
                    self.pending.remove(0);
                }
                self.pending.push(text);
            }
        }
    }

    /// The next notice on `topic` is said even if it repeats the last one.
    pub fn forget(&mut self, topic: &'static str) {
        self.last.remove(topic);
    }

    /// Sends notices to `sink` from now on, starting with those said before.
    pub fn set_sink(&mut self, mut sink: NoticeSink) {
        for text in self.pending.drain(..) {
            sink(&text);
        }
        self.sink = Some(sink);
    }

    /// The notices said while no sink was set, oldest first.
    pub fn take(&mut self) -> Vec<String> {
        std::mem::take(&mut self.pending)
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use std::sync::{Arc, Mutex};

    #[test]
    fn once_per_change() {
        let mut n = Notices::default();
        n.say("reconnect", "a".into());
        n.say("reconnect", "a".into());
        n.say("move", "a".into());
        n.say("reconnect", "b".into());
        n.say("reconnect", "a".into());
        assert_eq!(n.take(), ["a", "a", "b", "a"]);
        n.forget("reconnect");
        n.say("reconnect", "a".into());
        let got = Arc::new(Mutex::new(Vec::new()));
        let g = Arc::clone(&got);
        n.set_sink(Box::new(move |t| g.lock().unwrap().push(t.to_string())));
        n.say("move", "c".into());
        assert_eq!(*got.lock().unwrap(), ["a", "c"]);
        assert!(n.take().is_empty());
    }
}
