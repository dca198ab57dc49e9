#!/usr/bin/env bash
# Builds trajopt-service for testing and runs the whole suite with CTest.
# Installs the Debian packages it needs first (deploy/install-deps.sh).
#   build dir: build-test/ (Debug: libraries -O1, executables -O0, -g1; ASan + UBSan)
# Data-dependent tests use ../shared (or $TRAJOPT_SHARED_DIR) and skip without it.
set -euo pipefail
cd "$(dirname "$0")/.."

./deploy/install-deps.sh
jobs=$(nproc)
cmake -S . -B build-test -DCMAKE_BUILD_TYPE=Debug -DTRAJOPT_SANITIZE=address,undefined
cmake --build build-test -j"$jobs"
# UBSan findings fail the test that triggers them.
export UBSAN_OPTIONS=halt_on_error=1:print_stacktrace=1
ctest --test-dir build-test --output-on-failure -j"$jobs" --timeout 600
