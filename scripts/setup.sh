#!/usr/bin/env bash
# Installs what headcal's builds and tests need, only where it is missing:
# the wasm32 target, wasm-pack, wasm-bindgen-cli (the exact version in Cargo.lock),
# Chromium and ChromeDriver, and the official iCub models the URDF tests read (into a
# cache, never into the repository). Safe to run again; prints what it does.
set -euo pipefail
cd "$(dirname "$0")/.."

need_wasm=1; need_browser=1
for a in "$@"; do
  case "$a" in
    --no-browser) need_browser=0 ;;
    --no-wasm) need_wasm=0 ;;
  esac
done

if [ "$need_wasm" = 1 ]; then
  if ! rustup target list --installed | grep -qx wasm32-unknown-unknown; then
    echo "setup: adding the wasm32-unknown-unknown target"
    rustup target add wasm32-unknown-unknown
  fi
  if ! command -v wasm-pack >/dev/null 2>&1; then
    echo "setup: installing wasm-pack (a few minutes)"
    cargo install wasm-pack --locked
  fi
  # The CLI must match the wasm-bindgen crate in Cargo.lock exactly. Without --locked: a
  # locked dependency is missing from the registry mirror.
  want=$(awk '/^name = "wasm-bindgen"$/{getline; gsub(/"/,"",$3); print $3; exit}' Cargo.lock)
  have=$(wasm-bindgen --version 2>/dev/null | awk '{print $2}' || true)
  if [ -n "$want" ] && [ "$have" != "$want" ]; then
    echo "setup: installing wasm-bindgen-cli $want (have: ${have:-none}; several minutes)"
    cargo install wasm-bindgen-cli --version "$want" --force
  fi
fi

# binaryen 132 (wasm-opt) from the npm registry, for scripts/build-web.sh: it keeps the
# console's .wasm inside its budget. Never Debian's binaryen (108): its modules crash at
# load (TOOLCHAIN.md).
if [ "$need_wasm" = 1 ]; then
  binaryen="${XDG_CACHE_HOME:-$HOME/.cache}/headcal/binaryen-132"
  if [ ! -x "$binaryen/node_modules/.bin/wasm-opt" ]; then
    if command -v npm >/dev/null 2>&1; then
      echo "setup: installing binaryen@132 (wasm-opt) into $binaryen"
      mkdir -p "$binaryen"
      npm install --prefix "$binaryen" --no-save --no-audit --no-fund --silent binaryen@132 ||
        echo "setup: could not install binaryen@132: the console's .wasm will not be optimised (and may be over its budget)" >&2
    else
      echo "setup: npm is missing: binaryen@132 (wasm-opt) cannot be installed; the console's .wasm will not be optimised" >&2
    fi
  fi
fi

if [ "$need_browser" = 1 ]; then
  if ! command -v chromium >/dev/null 2>&1 || ! command -v chromedriver >/dev/null 2>&1; then
    echo "setup: installing chromium and chromium-driver"
    export DEBIAN_FRONTEND=noninteractive
    apt-get update -qq
    apt-get install -y -qq chromium chromium-driver >/dev/null
  fi
fi
# The official iCub models: icub-models 3.2.0 on PyPI (robotology/icub-models, CC-BY-SA-4.0),
# a wheel whose icub_models-3.2.0.data/data/share/iCub/robots/*/model.urdf are the URDFs
# that core/tests/icub_models.rs and bridge/tests/urdf.rs check headcal against. The tests
# look here, or in $HEADCAL_ICUB_MODELS.
models="${XDG_CACHE_HOME:-$HOME/.cache}/headcal/icub-models-3.2.0"
if [ ! -d "$models/icub_models-3.2.0.data/data/share/iCub/robots" ]; then
  echo "setup: fetching the official iCub models (pip download icub-models==3.2.0, 18 MB) into $models"
  tmp=$(mktemp -d)
  wheel="$tmp/icub_models-3.2.0-py3-none-any.whl"
  want_sha=0f2a0d99bd5f4d962bfceea66634cb401b9cd30d455d0fffcbb9e70a8d8792f4
  if python3 -m pip download --no-deps --quiet --disable-pip-version-check icub-models==3.2.0 -d "$tmp" \
    && [ -f "$wheel" ] && [ "$(sha256sum "$wheel" | cut -d' ' -f1)" = "$want_sha" ]; then
    mkdir -p "$tmp/unpacked" "$(dirname "$models")"
    python3 -m zipfile -e "$wheel" "$tmp/unpacked"
    rm -rf "$models" && mv "$tmp/unpacked" "$models"
  else
    echo "setup: could not fetch icub-models 3.2.0 (or its sha256 differs); the URDF tests will skip, or fail under HEADCAL_E2E_REQUIRED=1" >&2
  fi
  rm -rf "$tmp"
fi

# axe-core (the accessibility audit the end-to-end test runs in the page), from the npm
# registry into a cache (never committed). Without npm it is missing: the e2e says so, and
# fails under HEADCAL_E2E_REQUIRED=1.
if [ "$need_browser" = 1 ]; then
  axe=tests/cache/axe-core/axe.min.js
  if [ ! -f "$axe" ]; then
    if command -v npm >/dev/null 2>&1; then
      echo "setup: fetching axe-core@4 into tests/cache/ (npm pack)"
      mkdir -p tests/cache
      tgz=$(cd tests/cache && npm pack --silent axe-core@4 2>/dev/null | tail -1) || tgz=
      if [ -n "$tgz" ] && [ -f "tests/cache/$tgz" ]; then
        rm -rf tests/cache/axe-core && mkdir -p tests/cache/axe-core
        tar -xzf "tests/cache/$tgz" -C tests/cache/axe-core --strip-components=1
        rm -f "tests/cache/$tgz"
      fi
      [ -f "$axe" ] || echo "setup: could not fetch axe-core (npm pack axe-core@4 failed): the e2e's accessibility audit will be missing" >&2
    else
      echo "setup: npm is missing: the e2e's accessibility audit (axe-core) cannot be fetched" >&2
    fi
  fi
fi
echo "setup: ready"
