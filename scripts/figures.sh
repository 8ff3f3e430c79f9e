#!/usr/bin/env bash
# Regenerates the figures docs/benchmarks.md shows (docs/figures/*.svg) with the release
# binary: the paper experiment's Figs. 2-5, error distributions, Table III and one run as the
# console draws it, and the basin maps of the four methods. SVG only (no PNG), so the
# committed files stay small; the captions name these exact commands.
set -euo pipefail
cd "$(dirname "$0")/.."
cargo build --release --locked -p headcal-bridge --bin headcal
out=docs/figures
mkdir -p "$out"
./target/release/headcal experiment paper --trials 1000 --seed 1 --figures "$out" --no-png >/dev/null
./target/release/headcal experiment basin --method systematic,broyden,broyden-safe,designed \
  --trials 50 --grid 9 --max 1.2 --seed 1 --figures "$out" --no-png >/dev/null
ls -l "$out"
