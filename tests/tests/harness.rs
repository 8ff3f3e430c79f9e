//! The end-to-end harness runs the `headcal` that the sources make now, never a leftover
//! binary: cargo builds it for the run and says where it is.

use headcal_tests::e2e::{headcal_binary, root};
use std::path::{Path, PathBuf};
use std::time::SystemTime;

fn mtime(path: &Path) -> SystemTime {
    std::fs::metadata(path)
        .and_then(|m| m.modified())
        .unwrap_or_else(|e| panic!("{}: {e}", path.display()))
}

/// The sources cargo's dep-info file beside `bin` (`headcal.d`) lists for it: every file
/// rustc read to build it, in every crate it links.
fn sources(bin: &Path) -> Vec<PathBuf> {
    let dep_info = bin.with_extension("d");
    let text = std::fs::read_to_string(&dep_info)
        .unwrap_or_else(|e| panic!("{}: {e}", dep_info.display()));
    let (_, deps) = text.split_once(": ").expect("`target: deps`");
    // Spaces inside a path are escaped as `\ `.
    deps.replace("\\ ", "\u{0}")
        .split_whitespace()
        .map(|p| PathBuf::from(p.replace('\u{0}', " ")))
        .collect()
}

#[test]
fn the_headcal_it_runs_is_built_from_the_current_sources() {
    let bin = headcal_binary();
    let built = mtime(&bin);
    let sources = sources(&bin);
    let root = root();
    // The dep-info covers the crates the binary is made of.
    for part in [
        "bridge/src/main.rs",
        "bridge/src/lib.rs",
        "yarp/src/link.rs",
        "hub/src/lib.rs",
        "core/src/lib.rs",
    ] {
        let want = root.join(part);
        assert!(
            sources.iter().any(|s| s.ends_with(part) || *s == want),
            "{part} is not among the sources of {}",
            bin.display()
        );
    }
    for source in &sources {
        assert!(
            built >= mtime(source),
            "{} is older than {}: the harness would run a stale binary",
            bin.display(),
            source.display()
        );
    }
    // It is this workspace's `headcal`.
    let out = std::process::Command::new(&bin)
        .arg("--version")
        .output()
        .unwrap();
    assert_eq!(
        String::from_utf8_lossy(&out.stdout).trim(),
        format!("headcal {}", env!("CARGO_PKG_VERSION"))
    );
    // Asked again, the same binary, without a second build.
    assert_eq!(headcal_binary(), bin);
}
