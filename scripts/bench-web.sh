#!/usr/bin/env bash
# The console's numbers for docs/benchmarks.md ("## Console"): the .wasm size raw and
# gzipped, time to first frame and frame times in headless Chromium (from the end-to-end
# test, tests/artifacts/console-e2e.json), and the core's step time in wasm against native
# on the same workload (20 designed-pose calibrations on the simulated head), and the frame
# probe (tests/tests/console_frames.rs: frame interval by canvas size, MSAA, view off).
set -euo pipefail
cd "$(dirname "$0")/.."
./scripts/build-web.sh
wasm=web/pkg/headcal_web_bg.wasm
echo "wasm-size: {\"raw\":$(stat -c %s $wasm),\"gzip_9\":$(gzip -9 -c $wasm | wc -c)}"
cargo run --quiet --release -p headcal-web --example bench_core -- 20
# The harness builds the headcal it runs (the same command); built here, that build is not
# inside the timed test run.
cargo build --quiet -p headcal-bridge --bin headcal
# Full output in tests/artifacts/, the figures on stdout.
mkdir -p tests/artifacts
HEADCAL_E2E_REQUIRED=1 cargo test --quiet -p headcal-tests --test console_e2e -- --nocapture > tests/artifacts/bench-e2e.log 2>&1 \
  || { tail -40 tests/artifacts/bench-e2e.log; exit 1; }
grep '^console-bench:' tests/artifacts/bench-e2e.log
HEADCAL_E2E_REQUIRED=1 cargo test --quiet -p headcal-tests --test console_frames -- --ignored --nocapture > tests/artifacts/bench-frames.log 2>&1 \
  || { tail -40 tests/artifacts/bench-frames.log; exit 1; }
grep '^frame-probe:' tests/artifacts/bench-frames.log
