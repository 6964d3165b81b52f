#!/usr/bin/env bash
# Side-by-side benchmark of tdectl against DAQP, qpOASES, proxsuite and Pinocchio (README.md).
#
#   tools/sidebyside/run.sh [--json] [--quick] [--only qp|dynamics] [--reps R] ...
#
# Installs into target/sidebyside-venv (PyPI: pin, cmeel-urdfdom-headers, cmeel-qpoases,
# proxsuite, cmeel-eigen, cmeel-boost; the daqp sdist for its C sources), builds the two C++
# programs and tdectl (release), then runs tools/sidebyside/sidebyside.py with the other
# arguments. Build logs go to stderr, the tables (or JSON) to stdout; each run also leaves
# report.md and report.json in target/sidebyside/run-<UTC time>/.
set -euo pipefail
ROOT=$(cd "$(dirname "$0")/../.." && pwd)
cd "$ROOT"
HERE=tools/sidebyside
VENV=target/sidebyside-venv
WORK=target/sidebyside
BIN=$WORK/bin
mkdir -p "$WORK/work" "$BIN"
say() { echo "[run.sh $(date -u +%H:%M:%S)] $*" >&2; }

PKGS=(pin==4.1.0 cmeel-urdfdom-headers==3.0.0 cmeel-qpoases==3.2.2 proxsuite==0.8.0 cmeel-eigen==3.4.1 cmeel-boost==1.90.0)
DAQP_VERSION=0.11.0
STAMP="$VENV/.sidebyside-packages"
if [ ! -x "$VENV/bin/python" ]; then
  say "creating $VENV"
  python3 -m venv "$VENV"
fi
if [ "$(cat "$STAMP" 2>/dev/null)" != "${PKGS[*]}" ]; then
  say "installing ${PKGS[*]}"
  "$VENV/bin/pip" install -q "${PKGS[@]}" >&2
  echo "${PKGS[*]}" > "$STAMP"
fi
PREFIX=$(ls -d "$VENV"/lib/python3*/site-packages/cmeel.prefix | head -1)
PREFIX=$(cd "$PREFIX" && pwd)

# DAQP: the C sources of its PyPI sdist, compiled with the flags of its own setup.py (less
# -DPROFILING, its internal timers).
DAQP_DIR="$WORK/work/daqp-$DAQP_VERSION"
if [ ! -d "$DAQP_DIR/csrc" ]; then
  say "fetching the daqp $DAQP_VERSION sdist"
  "$VENV/bin/pip" download -q --no-deps --no-binary daqp "daqp==$DAQP_VERSION" -d "$WORK/work" >&2
  tar xzf "$WORK/work/daqp-$DAQP_VERSION.tar.gz" -C "$WORK/work"
fi
DAQP_OBJ="$WORK/work/daqp-obj"
if [ ! -f "$DAQP_OBJ/.done" ]; then
  say "compiling DAQP"
  mkdir -p "$DAQP_OBJ"
  for f in "$DAQP_DIR"/csrc/src/*.c; do
    cc -O3 -fassociative-math -fno-signed-zeros -fno-trapping-math -fPIC -I"$DAQP_DIR/csrc/include" \
      -c "$f" -o "$DAQP_OBJ/$(basename "$f" .c).o"
  done
  touch "$DAQP_OBJ/.done"
fi

# C++ programs: -O3, no -march=native (tdectl is built for the default target too).
CXXFLAGS=(-std=c++17 -O3 -DNDEBUG -I"$PREFIX/include" -I"$PREFIX/include/eigen3")
LDFLAGS=(-L"$PREFIX/lib" -Wl,-rpath,"$PREFIX/lib")
if [ ! -x "$BIN/qp_bench" ] || [ "$HERE/qp_bench.cpp" -nt "$BIN/qp_bench" ]; then
  say "compiling qp_bench (DAQP + qpOASES + proxsuite; about 2 min)"
  c++ "${CXXFLAGS[@]}" -I"$DAQP_DIR/csrc/include" "$HERE/qp_bench.cpp" "$DAQP_OBJ"/*.o \
    -o "$BIN/qp_bench" "${LDFLAGS[@]}" -lqpOASES
fi
# Pinocchio twice: with the flags its own CMake config exports (-DPINOCCHIO_ENABLE_TEMPLATE_
# INSTANTIATION: the double-precision algorithms are called in the wheel's prebuilt
# libpinocchio_default) and header-only (the same algorithms instantiated in this file at -O3).
PIN_FLAGS=(-I"$PREFIX/include/urdfdom_headers" -I"$PREFIX/include/urdfdom"
  -DBOOST_MPL_LIMIT_LIST_SIZE=30 -DBOOST_MPL_LIMIT_VECTOR_SIZE=30 -DBOOST_MPL_CFG_NO_PREPROCESSED_HEADERS
  -DBOOST_FUSION_INVOKE_MAX_ARITY=12 -DPINOCCHIO_WITH_URDFDOM)
PIN_LIBS=(-lpinocchio_parsers -lpinocchio_default -lurdfdom_model -lconsole_bridge -ltinyxml2)
for variant in pin_dynamics pin_dynamics_header_only; do
  if [ ! -x "$BIN/$variant" ] || [ "$HERE/pin_dynamics.cpp" -nt "$BIN/$variant" ]; then
    say "compiling $variant (Pinocchio; about 1 min)"
    extra=()
    [ "$variant" = pin_dynamics ] && extra=(-DPINOCCHIO_ENABLE_TEMPLATE_INSTANTIATION)
    c++ "${CXXFLAGS[@]}" "${PIN_FLAGS[@]}" "${extra[@]}" "$HERE/pin_dynamics.cpp" -o "$BIN/$variant" \
      "${LDFLAGS[@]}" "${PIN_LIBS[@]}"
  fi
done

say "building tdectl and the time_dynamics example (release)"
cargo build --release -p tdectl >&2
cargo build --release -p tdectl-model --example time_dynamics >&2

OUT="$WORK/run-$(date -u +%Y%m%dT%H%M%S)"
say "running; scratch and report in $OUT"
"$VENV/bin/python" "$HERE/sidebyside.py" \
  --tdectl target/release/tdectl --qp-bench "$BIN/qp_bench" --pin-dynamics "$BIN/pin_dynamics" \
  --pin-dynamics-header-only "$BIN/pin_dynamics_header_only" \
  --time-dynamics target/release/examples/time_dynamics --out "$OUT" "$@"
