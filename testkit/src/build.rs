//! A workspace binary for a test outside its crate. `env!("CARGO_BIN_EXE_<name>")` exists
//! only in the tests of the crate that owns the binary, and a path such as
//! `target/debug/headcal` may hold a binary older than the sources: here cargo itself
//! builds the binary (a no-op when it is up to date) and says where it put it.

use serde_json::Value;
use std::collections::BTreeMap;
use std::path::{Path, PathBuf};
use std::process::{Command, Stdio};
use std::sync::{Mutex, OnceLock};

/// The workspace's root folder (where the top `Cargo.toml` is).
pub fn workspace_root() -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR"))
        .parent()
        .expect("testkit/ sits in the workspace root")
        .to_path_buf()
}

/// Builds the binary `bin` of the workspace package `package` with the profile the tests
/// run in (`cargo build -p <package> --bin <bin>`, through the cargo that runs the tests)
/// and returns the path cargo reports for it. Built once per test process; concurrent
/// callers wait for the one build. Panics, with cargo's output on stderr, if the build
/// fails.
pub fn workspace_bin(package: &str, bin: &str) -> PathBuf {
    static BUILT: OnceLock<Mutex<BTreeMap<(String, String), PathBuf>>> = OnceLock::new();
    let mut built = BUILT
        .get_or_init(Default::default)
        .lock()
        .unwrap_or_else(|p| p.into_inner());
    let key = (package.to_string(), bin.to_string());
    if let Some(path) = built.get(&key) {
        return path.clone();
    }
    let path = build(package, bin);
    built.insert(key, path.clone());
    path
}

fn build(package: &str, bin: &str) -> PathBuf {
    let cargo = std::env::var_os("CARGO").unwrap_or_else(|| "cargo".into());
    let root = workspace_root();
    let mut cmd = Command::new(cargo);
    cmd.args([
        "build",
        "--message-format=json-render-diagnostics",
        "-p",
        package,
    ])
    .args(["--bin", bin])
    .arg("--manifest-path")
    .arg(root.join("Cargo.toml"))
    .current_dir(&root)
    .stdout(Stdio::piped())
    .stderr(Stdio::inherit());
    if !cfg!(debug_assertions) {
        cmd.arg("--release");
    }
    let out = cmd
        .output()
        .unwrap_or_else(|e| panic!("cannot run cargo to build {bin}: {e}"));
    assert!(
        out.status.success(),
        "cargo build -p {package} --bin {bin} failed (its errors are above)"
    );
    executable(&String::from_utf8_lossy(&out.stdout), bin).unwrap_or_else(|| {
        panic!("cargo build -p {package} --bin {bin} reported no executable named {bin}")
    })
}

/// The executable of the binary target `bin` in cargo's `--message-format=json` output.
fn executable(messages: &str, bin: &str) -> Option<PathBuf> {
    messages
        .lines()
        .filter_map(|l| serde_json::from_str::<Value>(l).ok())
        .filter(|m| m["reason"] == "compiler-artifact" && m["target"]["name"] == bin)
        .find_map(|m| m["executable"].as_str().map(PathBuf::from))
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_executable_is_read_from_cargos_messages() {
        let messages = r#"{"reason":"compiler-artifact","target":{"name":"headcal-core","kind":["lib"]},"executable":null}
not JSON: a line cargo's build scripts may print
{"reason":"compiler-artifact","target":{"name":"headcal","kind":["bin"]},"executable":"/t/debug/headcal"}
{"reason":"build-finished","success":true}"#;
        assert_eq!(
            executable(messages, "headcal"),
            Some(PathBuf::from("/t/debug/headcal"))
        );
        assert_eq!(executable(messages, "yarp-peer"), None);
    }
}
