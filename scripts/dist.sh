#!/usr/bin/env bash
# Makes the release tarball dist/headcal-<version>-<host triple>.tar.gz and its .sha256:
# the `headcal` binary with the console built in (scripts/build-web.sh runs first, and
# bridge/build.rs embeds web/pkg), README, licences, example configurations, the yarpmanager
# application and the systemd unit (dist/), shell completions and man pages (made by the
# binary itself: `headcal completions`, `headcal man`).
#
#   scripts/dist.sh           the release build (what a robot's PC gets)
#   scripts/dist.sh --debug   the same tarball around the debug build, named ...-debug.tar.gz
#                             (scripts/test.sh: the tests build that binary anyway)
#
# Prints the tarball's path on its last line. tests/tests/dist_tarball.rs unpacks it in an
# empty folder and serves the console from it (HEADCAL_DIST_TARBALL=<path>).
set -euo pipefail
cd "$(dirname "$0")/.."

profile=release suffix=""
case "${1:-}" in
  "") ;;
  --debug) profile=debug suffix="-debug" ;;
  *) echo "usage: scripts/dist.sh [--debug]" >&2; exit 2 ;;
esac
if [ "${HEADCAL_EMBED_CONSOLE:-1}" = 0 ]; then
  echo "dist: HEADCAL_EMBED_CONSOLE=0 would build headcal without its console; unset it" >&2
  exit 1
fi

./scripts/build-web.sh
if [ "$profile" = release ]; then
  cargo build --release --locked -p headcal-bridge --bin headcal
else
  cargo build --locked -p headcal-bridge --bin headcal
fi
bin="${CARGO_TARGET_DIR:-target}/$profile/headcal"
test -x "$bin" || { echo "dist: $bin is missing after the build" >&2; exit 1; }

version=$("$bin" --version | awk '{print $2}')
triple=$(rustc -vV | sed -n 's/^host: //p')
name="headcal-$version-$triple"
stage="dist/$name$suffix"
rm -rf "$stage"
mkdir -p "$stage/examples" "$stage/completions" "$stage/man/man1"

install -m 755 "$bin" "$stage/headcal"
install -m 644 dist/README.md "$stage/README.md"
install -m 644 LICENSE-MIT LICENSE-APACHE "$stage/"
install -m 644 dist/headcal.xml dist/headcal.service "$stage/"
install -m 644 dist/examples/icub-eth.toml "$stage/examples/"
{
  echo "# The simulated head, as this headcal's built-in defaults have it:"
  echo "#   ./headcal serve --robot sim --config examples/sim.toml"
  echo "# (written by \`headcal serve --robot sim --print-config\`; change what you need)."
  echo
  "$bin" serve --robot sim --print-config
} > "$stage/examples/sim.toml"
"$bin" completions bash > "$stage/completions/headcal.bash"
"$bin" completions zsh > "$stage/completions/_headcal"
"$bin" completions fish > "$stage/completions/headcal.fish"
"$bin" man --dir "$stage/man/man1"

tarball="dist/$name$suffix.tar.gz"
# Reproducible-ish: sorted names, root-owned, the last commit's time on every file.
mtime="@$(git log -1 --format=%ct 2>/dev/null || date +%s)"
tar -C dist --sort=name --owner=0 --group=0 --numeric-owner --mtime="$mtime" \
  -cf - "$name$suffix" | gzip -9 -n > "$tarball"
(cd dist && sha256sum "$name$suffix.tar.gz" > "$name$suffix.tar.gz.sha256")
rm -rf "$stage"
echo "dist: $tarball: $(stat -c %s "$tarball") bytes; headcal $(stat -c %s "$bin") bytes ($profile)"
echo "dist: sha256 $(cut -d' ' -f1 "$tarball.sha256")"
echo "$tarball"
