//! Where the console's files come from: built into this binary (bridge/build.rs embeds the
//! built `web/pkg`, `index.html` and `assets/` when they exist at compile time), a folder
//! given with `--web DIR` (development: the files as they are rebuilt), or nowhere (a
//! binary built before scripts/build-web.sh ran: [`HOW_TO_GET`] says what to do).

use std::path::PathBuf;
use std::sync::OnceLock;

/// What a build without the console, or a missing file, tells the user.
pub const HOW_TO_GET: &str = "this headcal was built without the console: build it with scripts/build-web.sh, then build headcal again (cargo build / cargo install --path bridge), or pass --web DIR (a folder with index.html and web/pkg/)";

/// One embedded file: its path under the console's root (`index.html`,
/// `web/pkg/headcal_web_bg.wasm`, …), its bytes, and its gzip form when the build had one.
pub struct Embedded {
    /// The path relative to the console's root, with `/`.
    pub path: &'static str,
    /// The file's bytes.
    pub bytes: &'static [u8],
    /// The precompressed `.gz` sibling's bytes, if it was there and fresh.
    pub gz: Option<&'static [u8]>,
    tags: [OnceLock<String>; 2],
}

impl Embedded {
    #[allow(
        dead_code,
        reason = "the generated table calls it, and is empty without a console"
    )]
    const fn new(path: &'static str, bytes: &'static [u8], gz: Option<&'static [u8]>) -> Self {
        Embedded {
            path,
            bytes,
            gz,
            tags: [OnceLock::new(), OnceLock::new()],
        }
    }

    /// The ETag of the plain (`gzip == false`) or compressed bytes, computed once.
    pub fn etag(&self, gzip: bool) -> &str {
        match (gzip, self.gz) {
            (true, Some(gz)) => self.tags[1].get_or_init(|| super::http::etag(gz)),
            _ => self.tags[0].get_or_init(|| super::http::etag(self.bytes)),
        }
    }
}

include!(concat!(env!("OUT_DIR"), "/console.rs"));

/// The embedded file at `rel` (a path under the console's root), if any.
pub fn embedded(rel: &str) -> Option<&'static Embedded> {
    FILES.iter().find(|f| f.path == rel)
}

/// The console's source for one `headcal serve`.
#[derive(Clone, Debug, PartialEq, Eq)]
pub enum Console {
    /// The files built into this binary.
    Embedded,
    /// The files under this folder (`--web DIR`): `index.html`, `web/pkg/`, `assets/`.
    Dir(PathBuf),
    /// None: this binary has no console and no `--web` was given.
    Missing,
}

impl Console {
    /// `--web DIR` when given, else the embedded files, else [`Console::Missing`].
    pub fn choose(web: Option<PathBuf>) -> Console {
        match web {
            Some(dir) => Console::Dir(dir),
            None if !FILES.is_empty() => Console::Embedded,
            None => Console::Missing,
        }
    }

    /// One line for the banner: where the console comes from.
    pub fn describe(&self) -> String {
        match self {
            Console::Embedded => {
                let bytes: usize = FILES.iter().map(|f| f.bytes.len()).sum();
                format!(
                    "embedded in this binary ({} files, {:.1} MB)",
                    FILES.len(),
                    bytes as f64 / 1e6
                )
            }
            Console::Dir(dir) => {
                let wasm = dir.join("web/pkg/headcal_web_bg.wasm");
                if wasm.is_file() {
                    format!("from {} (--web)", dir.display())
                } else {
                    format!(
                        "from {} (--web), but {} is missing: build it with scripts/build-web.sh",
                        dir.display(),
                        wasm.display()
                    )
                }
            }
            Console::Missing => format!("none: {HOW_TO_GET}"),
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn web_overrides_the_embedded_files() {
        let dir = PathBuf::from("/srv/headcal");
        assert_eq!(Console::choose(Some(dir.clone())), Console::Dir(dir));
        let default = Console::choose(None);
        assert_eq!(default == Console::Embedded, !FILES.is_empty());
        assert!(Console::Missing.describe().contains("scripts/build-web.sh"));
    }

    #[test]
    fn an_embedded_console_has_its_page_and_module() {
        if FILES.is_empty() {
            eprintln!("skipped: this build has no console embedded (web/pkg absent)");
            return;
        }
        for rel in [
            "index.html",
            "web/pkg/headcal_web.js",
            "web/pkg/headcal_web_bg.wasm",
        ] {
            assert!(embedded(rel).is_some(), "{rel} is not embedded");
        }
        let wasm = embedded("web/pkg/headcal_web_bg.wasm").unwrap();
        assert!(wasm.bytes.starts_with(b"\0asm"));
        assert_ne!(wasm.etag(false), "");
        assert!(
            FILES
                .iter()
                .all(|f| !f.path.starts_with('/') && !f.path.contains(".."))
        );
    }
}
