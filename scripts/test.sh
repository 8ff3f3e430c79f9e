#!/usr/bin/env bash
# Every check CI runs, in the order a developer wants them: installs what is missing, then
# formatting, lints (native and wasm32), the native test suites (unit, property, statistical,
# bridge integration, end-to-end in headless Chromium), and the core's and the console's tests
# compiled to wasm and run in Node.js and in headless Chromium.
set -euo pipefail
cd "$(dirname "$0")/.."
export CARGO_TERM_COLOR="${CARGO_TERM_COLOR:-never}"

step() { printf '\n==> %s\n' "$*"; }

step "setup"
./scripts/setup.sh

step "cargo fmt --check"
cargo fmt --all -- --check

step "clippy, native"
cargo clippy --workspace --all-targets --locked -- -D warnings

step "clippy, wasm32"
cargo clippy -p headcal-core -p headcal-web --target wasm32-unknown-unknown --locked -- -D warnings

# The end-to-end tests serve the built console.
if [ -x scripts/build-web.sh ]; then
  step "build the console (wasm)"
  ./scripts/build-web.sh
fi

step "cargo test (native: core, bridge, integration and end-to-end)"
cargo test --workspace --locked

step "core tests in wasm: Node.js"
wasm-pack test --node core

step "core tests in wasm: headless Chromium"
WASM_BINDGEN_USE_BROWSER=1 wasm-pack test --headless --chrome core

for extra in scripts/test-web.sh scripts/test-bridge.sh scripts/test-yarp.sh; do
  if [ -x "$extra" ]; then
    step "$extra"
    "./$extra"
  fi
done

step "all checks passed"
