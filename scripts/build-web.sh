#!/usr/bin/env bash
# Builds the browser console's wasm package into web/pkg/ (wasm-pack, --target web,
# release), which index.html at the repository root loads. Idempotent: does nothing when
# web/pkg is newer than every input. Needs what scripts/setup.sh installs.
#
# wasm-opt: Debian's binaryen corrupts wgpu modules (TOOLCHAIN.md), so wasm-pack's own
# step is off (web/Cargo.toml). If npm's binaryen@132 is present (HEADCAL_WASM_OPT=1 and
# npm available), it shrinks the module further; without it the module is still < 1.5 MB gz.
set -euo pipefail
cd "$(dirname "$0")/.."

out=web/pkg/headcal_web_bg.wasm
# `headcal serve` sends this to browsers that take gzip (with an ETag): 3.9 MB become ~1.35.
compress() { gzip -9 -n -k -f "$out"; }
if [ -f "$out" ] && [ "${1:-}" != "--force" ]; then
  newer=$(find web/src web/Cargo.toml core/src core/Cargo.toml plots/src plots/Cargo.toml hub/src hub/Cargo.toml Cargo.lock Cargo.toml -newer "$out" -type f 2>/dev/null | head -1)
  if [ -z "$newer" ]; then
    if [ ! -f "$out.gz" ] || [ "$out" -nt "$out.gz" ]; then compress; fi
    echo "build-web: web/pkg is up to date"
    exit 0
  fi
fi

command -v wasm-pack >/dev/null || { echo "build-web: wasm-pack missing: run scripts/setup.sh" >&2; exit 1; }
# Whole-program optimisation for the console alone (native release builds keep their
# speed): the .wasm is ~7% smaller gzipped for about the same build time on 2 cores.
CARGO_PROFILE_RELEASE_LTO=true CARGO_PROFILE_RELEASE_CODEGEN_UNITS=1 \
  wasm-pack build web --release --target web --out-dir pkg --no-pack
test -f "$out" || { echo "build-web: wasm-pack produced no $out" >&2; exit 1; }

if [ "${HEADCAL_WASM_OPT:-0}" = 1 ] && command -v npm >/dev/null; then
  if [ ! -x node_modules/.bin/wasm-opt ]; then npm install --no-save --silent binaryen@132; fi
  node_modules/.bin/wasm-opt -Oz --enable-bulk-memory --enable-nontrapping-float-to-int --enable-sign-ext --enable-mutable-globals "$out" -o "$out.opt"
  mv "$out.opt" "$out"
fi
compress
raw=$(stat -c %s "$out"); gz=$(stat -c %s "$out.gz")
echo "build-web: $out: $raw bytes raw, $gz bytes gzipped ($out.gz, served by headcal serve)"
