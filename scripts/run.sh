#!/usr/bin/env bash
# The main job: the console on the simulated robot. Installs what is missing, builds the
# console (wasm) and the bridge, and serves both on http://127.0.0.1:8030 (the URL with the
# control token is printed). Extra arguments go to `headcal serve`.
set -euo pipefail
cd "$(dirname "$0")/.."
started=$SECONDS
./scripts/setup.sh --no-browser
./scripts/build-web.sh
cargo build --release --locked -p headcal-bridge
printf 'run: set up and built in %dm%02ds; starting headcal serve\n' $(((SECONDS - started) / 60)) $(((SECONDS - started) % 60))
exec ./target/release/headcal serve --robot sim "$@"
