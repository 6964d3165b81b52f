#!/usr/bin/env bash
# Every test: the Rust workspace's, then the Python package's (python/run_tests.sh: a venv under
# target/, packages from PyPI, the wheel built and installed, pytest). What .ci/run runs.
set -euo pipefail
cd "$(dirname "$0")"
cargo test --workspace
python/run_tests.sh
