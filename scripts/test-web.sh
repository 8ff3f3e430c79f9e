#!/usr/bin/env bash
# The console's tests: the web crate's tests in headless Chromium (DOM, state transitions,
# render pixels on WebGL2 and WebGPU; flags in web/webdriver.json), then the end-to-end
# test (tests/tests/console_e2e/: headless Chromium driving the console served by
# `headcal serve --robot sim`). Run from anywhere; needs scripts/setup.sh's tools.
set -euo pipefail
cd "$(dirname "$0")/.."

echo "==> headcal-web tests in headless Chromium"
WASM_BINDGEN_TEST_TIMEOUT="${WASM_BINDGEN_TEST_TIMEOUT:-60}" wasm-pack test --headless --chrome web

echo "==> the console's wasm package"
./scripts/build-web.sh

echo "==> end-to-end: console + headcal serve in headless Chromium"
# (the harness builds the headcal it runs: tests/src/e2e/mod.rs, headcal_binary)
HEADCAL_E2E_REQUIRED=1 cargo test -p headcal-tests --test console_e2e -- --nocapture
HEADCAL_E2E_REQUIRED=1 cargo test -p headcal-tests --test console_https_e2e -- --nocapture
echo "test-web: screenshots and timings in tests/artifacts/"
