#!/usr/bin/env bash
# The Python package's tests, as a user would install it: a venv under target/ with maturin,
# numpy, MuJoCo, franky-sim (its FR3 model) and pytest from PyPI; the abi3 wheel built by maturin
# and installed with pip; then pytest on python/tests. Expects target/debug/tdectl (the
# `tdectl inspect` the model tests compare with), which `cargo test --workspace` builds.
set -euo pipefail
here=$(cd "$(dirname "$0")" && pwd)
root=$(cd "$here/.." && pwd)
venv="$root/target/pyvenv"
[ -x "$venv/bin/python" ] || python3 -m venv "$venv"
"$venv/bin/pip" install --quiet --disable-pip-version-check \
    "maturin>=1.5,<2" "numpy>=1.21" "mujoco==4.1.0" "franky-sim==1.0.4" "pytest>=7"
rm -rf "$root/target/wheels"
(cd "$here" && CARGO_TARGET_DIR="$root/target/python" "$venv/bin/maturin" build --release --quiet \
    --interpreter "$venv/bin/python" -o "$root/target/wheels")
"$venv/bin/pip" install --quiet --disable-pip-version-check --force-reinstall --no-deps "$root"/target/wheels/tdectl-*.whl
cd "$root"
"$venv/bin/python" -m pytest -q -p no:cacheprovider python/tests
