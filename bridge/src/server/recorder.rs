//! Session recordings: one JSONL file per controlling session, one [`RecordLine`] per line
//! (see `docs/protocol.md`, "Recordings"). The hub decides what is recorded; this writes it,
//! flushed per line, so a crash loses at most the line being written.

use headcal_hub::record::RecordLine;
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

    /// Appends one line. A write error stops the recording (the robot goes on; the bridge
    /// says so once on stderr).
    pub fn write(&mut self, line: &RecordLine) {
        if self.failed {
            return;
        }
        let ok = serde_json::to_writer(&mut self.out, line).is_ok()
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
