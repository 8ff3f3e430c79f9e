#!/usr/bin/env bash
# Every check CI runs, in the order a developer wants them: installs what is missing, then
# formatting, lints (native and wasm32), the native test suites (unit, property, statistical,
# bridge integration, end-to-end in headless Chromium), and the core's and the console's tests
# compiled to wasm and run in Node.js and in headless Chromium. Prints the time at each step.
set -euo pipefail
cd "$(dirname "$0")/.."
export CARGO_TERM_COLOR="${CARGO_TERM_COLOR:-never}"

started=$SECONDS
step() { printf '\n==> [%dm%02ds] %s\n' $(((SECONDS - started) / 60)) $(((SECONDS - started) % 60)) "$*"; }

step "setup"
./scripts/setup.sh

step "cargo fmt --check"
cargo fmt --all -- --check

step "clippy, native"
cargo clippy --workspace --all-targets --locked -- -D warnings

step "clippy, wasm32"
cargo clippy -p headcal-core -p headcal-hub -p headcal-plots -p headcal-web --target wasm32-unknown-unknown --locked -- -D warnings

# The end-to-end test (tests/tests/console_e2e/) serves the console built into headcal
# (bridge/build.rs embeds web/pkg), so it is built first: clippy above built headcal's
# library without it or with an older one, and cargo reruns the build script when web/pkg
# changes. The test then runs inside the one workspace test build (running it with `-p` would
# resolve other features and rebuild half the dependencies).
step "build the console (wasm)"
./scripts/build-web.sh
# The console's budget: its .wasm under 1.5 MB gzipped (docs/benchmarks.md).
gz=$(gzip -9 -c web/pkg/headcal_web_bg.wasm | wc -c)
if [ "$gz" -ge 1500000 ]; then
  echo "test: the console's .wasm is $gz bytes gzipped, over its 1,500,000-byte budget" >&2
  exit 1
fi
echo "test: the console's .wasm is $gz bytes gzipped (budget 1,500,000)"

# The release tarball's test (tests/tests/dist_tarball.rs) unpacks one and serves the
# console from it; the debug build packs the same files around the binary the tests build
# anyway (`scripts/dist.sh` alone makes the release one).
step "the tarball (scripts/dist.sh --debug)"
# (Not `tee /dev/stderr`: when stderr is a file, tee reopens it with O_TRUNC and erases the
# log written so far.)
dist_out=$(./scripts/dist.sh --debug)
printf '%s\n' "$dist_out" >&2
tarball=$(printf '%s\n' "$dist_out" | tail -1)

step "cargo test (native: core, bridge, integration, end-to-end in headless Chromium, the tarball)"
HEADCAL_E2E_REQUIRED=1 HEADCAL_DIST_TARBALL="$tarball" cargo test --workspace --locked --no-fail-fast

# The runner's per-test timeout (20 s by default) is for a hung test, not a slow machine:
# the wasm suites hold no long statistics (those run natively), but a loaded 2-core machine
# can take several times as long as an idle one.
export WASM_BINDGEN_TEST_TIMEOUT="${WASM_BINDGEN_TEST_TIMEOUT:-120}"

step "core tests in wasm: Node.js"
wasm-pack test --node core

step "core tests in wasm: headless Chromium"
WASM_BINDGEN_USE_BROWSER=1 wasm-pack test --headless --chrome core

step "console tests in wasm: headless Chromium (DOM, state, render on WebGL2 and WebGPU)"
wasm-pack test --headless --chrome web

step "all checks passed"
printf 'test: every check passed in %dm%02ds\n' $(((SECONDS - started) / 60)) $(((SECONDS - started) % 60))
