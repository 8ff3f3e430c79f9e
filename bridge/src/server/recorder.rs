//! Session recordings: one JSONL file per controlling session, one object per line with the
//! bridge clock `t` and a `kind` (see `docs/protocol.md`, "Recordings"). Written as things
//! happen and flushed per line, so a crash loses at most the line being written.

use serde_json::{Value, json};
use std::fs::File;
use std::io::{BufWriter, Write};
use std::path::{Path, PathBuf};

/// An open recording.
pub struct Recorder {
    path: PathBuf,
    out: BufWriter<File>,
    failed: bool,
}

impl Recorder {
    /// Creates `dir/session-<unix seconds>-<session>.jsonl`.
    pub fn create(dir: &Path, session: &str) -> std::io::Result<Recorder> {
        let secs = std::time::SystemTime::now()
            .duration_since(std::time::UNIX_EPOCH)
            .map_or(0, |d| d.as_secs());
        let path = dir.join(format!("session-{secs}-{session}.jsonl"));
        let file = File::options().create(true).append(true).open(&path)?;
        Ok(Recorder {
            path,
            out: BufWriter::new(file),
            failed: false,
        })
    }

    pub fn path(&self) -> &Path {
        &self.path
    }

    /// Appends `{"t": t, "kind": kind, ...fields}`. A write error stops the recording (the
    /// robot goes on; the bridge says so once on stderr).
    pub fn write(&mut self, t: f64, kind: &str, fields: Value) {
        if self.failed {
            return;
        }
        let mut line = json!({ "t": t, "kind": kind });
        if let (Some(obj), Value::Object(extra)) = (line.as_object_mut(), fields) {
            obj.extend(extra);
        }
        let ok = serde_json::to_writer(&mut self.out, &line).is_ok()
            && self.out.write_all(b"\n").is_ok()
            && self.out.flush().is_ok();
        if !ok {
            self.failed = true;
            eprintln!(
                "headcal: recording to {} failed; recording stopped",
                self.path.display()
            );
        }
    }
}
