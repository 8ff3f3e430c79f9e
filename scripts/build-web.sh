#!/usr/bin/env bash
# Builds the browser console's wasm package into web/pkg/ (wasm-pack, --target web,
# release), which index.html at the repository root loads. Idempotent: does nothing when
# web/pkg is newer than every input. Needs what scripts/setup.sh installs.
#
# wasm-opt: Debian's binaryen corrupts wgpu modules (TOOLCHAIN.md), so wasm-pack's own
# step is off (web/Cargo.toml). scripts/setup.sh installs npm's binaryen@132 into a cache;
# when it is there, `wasm-opt -Oz` shrinks the module (4.48 MB -> 3.41 MB raw, 1.52 MB ->
# 1.32 MB gzipped on 3449a84; about 85 s on 2 cores). HEADCAL_WASM_OPT=0 skips it (a
# faster build for local work; the module may then be over its 1.5 MB gzipped budget).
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

wasm_opt="${XDG_CACHE_HOME:-$HOME/.cache}/headcal/binaryen-132/node_modules/.bin/wasm-opt"
if [ "${HEADCAL_WASM_OPT:-1}" != 0 ]; then
  if [ -x "$wasm_opt" ]; then
    "$wasm_opt" -Oz --enable-bulk-memory --enable-nontrapping-float-to-int --enable-sign-ext \
      --enable-mutable-globals "$out" -o "$out.opt"
    mv "$out.opt" "$out"
  else
    echo "build-web: $wasm_opt is missing (scripts/setup.sh installs it): the .wasm is not optimised" >&2
  fi
fi
compress
raw=$(stat -c %s "$out"); gz=$(stat -c %s "$out.gz")
echo "build-web: $out: $raw bytes raw, $gz bytes gzipped ($out.gz, served by headcal serve)"
