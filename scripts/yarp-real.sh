#!/usr/bin/env bash
# headcal against a real YARP: builds YARP 3.5 from PyPI's `yarp-middleware` 3.5.0 sdist
# with cmake (only what the run needs: yarpserver, yarpdev, yarp and the devices
# controlBoard_nws_yarp, controlboardwrapper2, fakeMotionControl,
# multipleanalogsensorsserver, fakeIMU), then runs `headcal serve --robot yarp` against
#   yarpserver + yarpdev fakeMotionControl as /icub/head + yarpdev fakeIMU as
#   /icub/head/inertials
# and a calibration through it (`headcal calibrate --connect`).
#
# Not part of scripts/test.sh: the build takes minutes (it prints how long). The build is
# kept under $HEADCAL_YARP_DIR (default target/yarp-real) and reused by later runs.
#
# What it shows: headcal connects to a real YARP 3.5 (binary carrier, name server, the
# 3.x vocab RPC, state:o, the multiple-analog-sensors IMU), each move ends although
# fakeMotionControl never reports one done (3.5 answers `[get] [don] j` with `[fail]`; the
# encoders end the moves: `move_done`), and the run ends without a link error. fakeIMU's
# accelerometer does not follow the head, so the calibration cannot converge to offsets:
# its verdict is printed, not checked.
#
# Measured on the 2-core machine this was written on, shared with other builds: configure
# and build 2117 s with JOBS=2 (nice 19); the run 5 s (8 s with the script's checks).
#
# Needs: python3 with venv and pip (cmake, ninja, ycm_cmake_modules come from PyPI), a C++
# compiler, and Eigen3's headers (Debian: `apt-get install libeigen3-dev`).
set -euo pipefail
cd "$(dirname "$0")/.."
ROOT=$(pwd)
DIR=${HEADCAL_YARP_DIR:-$ROOT/target/yarp-real}
JOBS=${JOBS:-2}
mkdir -p "$DIR"
say() { echo "yarp-real: $*"; }

if [ ! -d /usr/include/eigen3 ] && [ ! -d /usr/local/include/eigen3 ]; then
  say "Eigen3 headers not found (YARP_math needs them, fakeMotionControl needs YARP_math):"
  say "  apt-get install libeigen3-dev"
  exit 2
fi

# 1. The tools, from PyPI: the sdist's own build requirements (its pyproject.toml), with
#    cmake below 4 (CMake 4 refuses YCM's bundled CMakeRC, `cmake_minimum_required` < 3.5).
if [ ! -x "$DIR/venv/bin/cmake" ]; then
  say "creating a Python venv with cmake, ninja, ycm_cmake_modules"
  python3 -m venv "$DIR/venv"
  "$DIR/venv/bin/pip" install -q "cmake>=3.18.2,<4" ninja ycm_cmake_modules \
    cmake-build-extension setuptools setuptools_scm wheel
fi
export PATH="$DIR/venv/bin:$PATH"
YCM=$("$DIR/venv/bin/python" -c "import ycm_cmake_modules, os; print(os.path.dirname(ycm_cmake_modules.__file__))")

# 2. The sources.
SRC="$DIR/yarp_middleware-3.5.0"
if [ ! -f "$SRC/CMakeLists.txt" ]; then
  say "downloading yarp-middleware 3.5.0 (sdist) from PyPI"
  (cd "$DIR" && pip download -q yarp-middleware==3.5.0 --no-binary :all: --no-deps \
    --no-build-isolation -d .)
  tar -xzf "$DIR/yarp_middleware-3.5.0.tar.gz" -C "$DIR"
fi

# 3. The build: every plugin off but the five needed.
BUILD="$DIR/build"
if [ ! -x "$BUILD/bin/yarpdev" ]; then
  names=$(grep -rh -A1 "yarp_prepare_plugin(" "$SRC/src" \
    | grep -oE "yarp_prepare_plugin\(\s*[A-Za-z0-9_]+|^\s+[A-Za-z0-9_]+\s*$" \
    | sed -E 's/yarp_prepare_plugin\(//; s/\s//g' | grep -v '^$' | sort -u)
  opts=()
  for n in $names; do
    opts+=("-DENABLE_yarpmod_$n=OFF" "-DENABLE_yarpcar_$n=OFF" "-DENABLE_yarppm_$n=OFF")
  done
  for n in fakeMotionControl controlBoard_nws_yarp controlboardwrapper2 \
           multipleanalogsensorsserver fakeIMU; do
    opts+=("-DENABLE_yarpmod_$n=ON")
  done
  t0=$(date +%s)
  say "configuring ($BUILD)"
  # YARP 3.5 predates GCC 12's leaner headers (`std::exchange` without <utility>,
  # `std::ostream_iterator` without <iterator>): the standard headers it relies on are
  # included up front.
  cmake -G Ninja -S "$SRC" -B "$BUILD" -Wno-dev --no-warn-unused-cli \
    -DCMAKE_BUILD_TYPE=Release \
    -DCMAKE_CXX_FLAGS="$(printf -- "-include %s " utility limits cstdint memory iterator algorithm functional string vector sstream cstring stdexcept) -w" \
    -DCMAKE_PREFIX_PATH="$YCM" -DSKIP_ACE=ON \
    -DYARP_COMPILE_GUIS=OFF -DYARP_COMPILE_BINDINGS=OFF -DYARP_COMPILE_TESTS=OFF \
    -DYARP_COMPILE_EXAMPLES=OFF -DYARP_COMPILE_UNMAINTAINED=OFF \
    -DYARP_COMPILE_DEVICE_PLUGINS=ON -DYARP_COMPILE_CARRIER_PLUGINS=OFF \
    -DYARP_COMPILE_libYARP_math=ON "${opts[@]}" > "$DIR/configure.log"
  for p in fakeMotionControl fakeIMU multipleanalogsensorsserver controlboardwrapper2; do
    grep -q "\[x\]   Plugin: yarpmod_$p " "$DIR/configure.log" \
      || { say "cmake did not enable $p; see $DIR/configure.log"; exit 1; }
  done
  say "building with $JOBS jobs (log: $DIR/build.log)"
  ninja -C "$BUILD" -j "$JOBS" > "$DIR/build.log"
  say "YARP 3.5 built in $(( $(date +%s) - t0 )) s (configure and build, $JOBS jobs)"
fi

# 4. The run, in a YARP configuration of its own (no effect on the user's).
cargo build -q --bin headcal
t_run=$(date +%s)
HEADCAL="$ROOT/target/debug/headcal"
export YARP_CONFIG_HOME="$DIR/conf"
export YARP_DATA_DIRS="$BUILD/share/yarp"
export PATH="$BUILD/bin:$PATH"
mkdir -p "$YARP_CONFIG_HOME"
PORT=${YARP_PORT:-10555}
RUN="$DIR/run"
rm -rf "$RUN" && mkdir -p "$RUN"
pids=()
cleanup() { for p in "${pids[@]}"; do kill "$p" 2>/dev/null || true; done; }
trap cleanup EXIT

# yarpserver writes where it listens into $YARP_CONFIG_HOME/yarp.conf (it replaces a
# loopback address with the machine's own); everyone else reads it from there.
yarpserver --ip 127.0.0.1 --socket "$PORT" --write > "$RUN/yarpserver.log" 2>&1 & pids+=($!)
for _ in $(seq 50); do yarp where > /dev/null 2>&1 && break; sleep 0.2; done
ns=$(yarp where 2>/dev/null | sed -n 's/.*available at ip \([^ ]*\) port \([0-9]*\).*/\1:\2/p')
[ -n "$ns" ] || { say "yarpserver did not start; see $RUN/yarpserver.log"; exit 1; }
say "yarpserver at $ns"
yarpdev --device controlboardwrapper2 --subdevice fakeMotionControl --name /icub/head \
  --GENERAL::Joints 6 > "$RUN/board.log" 2>&1 & pids+=($!)
yarpdev --device multipleanalogsensorsserver --subdevice fakeIMU \
  --name /icub/head/inertials --period 10 > "$RUN/imu.log" 2>&1 & pids+=($!)
for port in /icub/head/rpc:i /icub/head/state:o /icub/head/inertials/measures:o; do
  for _ in $(seq 100); do yarp exists "$port" > /dev/null 2>&1 && break; sleep 0.2; done
  yarp exists "$port" || { say "$port did not appear; see $RUN/*.log"; exit 1; }
done
say "the robot is up: $(yarp name list 2>/dev/null | grep -c registration) ports registered"

cat > "$RUN/robot.toml" <<EOF
[link]
name_server = "$ns"
move_timeout_s = 10.0
EOF
"$HEADCAL" serve --robot yarp --config "$RUN/robot.toml" --listen 127.0.0.1:0 --no-record \
  > "$RUN/serve.out" 2> "$RUN/serve.err" & pids+=($!)
for _ in $(seq 100); do grep -q "control token" "$RUN/serve.out" && break; sleep 0.1; done
grep -q "control token" "$RUN/serve.out" || { cat "$RUN/serve.err"; exit 1; }
addr=$(sed -n 's/^headcal: listening on //p' "$RUN/serve.out")
token=$(sed -n 's/^headcal: control token //p' "$RUN/serve.out")
say "headcal serve is up on $addr"
set +e
"$HEADCAL" calibrate --connect "ws://$addr/ws" --token "$token" --method broyden-safe \
  --samples 5 --json > "$RUN/report.json" 2> "$RUN/calibrate.err"
rc=$?
set -e
say "headcal serve said:"; sed 's/^/  /' "$RUN/serve.err"
say "headcal calibrate said (exit $rc):"; tail -n 8 "$RUN/calibrate.err" | sed 's/^/  /'
if grep -qi "link lost\|did not finish\|did not answer\|refused" "$RUN/calibrate.err" "$RUN/serve.err"; then
  say "FAIL: a link error against real YARP"; exit 1
fi
grep -q "moves end by the encoders" "$RUN/serve.err" \
  || { say "FAIL: no move ended by the encoders"; exit 1; }
say "OK in $(( $(date +%s) - t_run )) s: every move ended against fakeMotionControl, no link" \
  "error (the verdict is fakeIMU's)"
