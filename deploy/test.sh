#!/usr/bin/env bash
# Builds trajopt-service for testing and runs the whole suite with CTest, then
# the engine tests whose threads share read-only worlds again under
# ThreadSanitizer, then every fuzzer for a short run. Installs the Debian
# packages it needs first (deploy/install-deps.sh).
#   build-test/: Debug (libraries -O1, executables -O0, -g1), ASan + UBSan
#                (less TRAJOPT_NO_SANITIZE's checks; generated code uninstrumented)
#   build-release/: Release with the tests, compiled only (users build
#                   Release; the tests need not run twice)
#   build-tsan/: the same with TSan, collision_test and planner_test only
#   build-fuzz/: clang's libFuzzer targets (deploy/fuzz.sh), run 15 s each
#                from the seeds, the corpus kept in build-fuzz/short-run/
# Compiler warnings are errors in the first three (TRAJOPT_WERROR).
# Data-dependent tests use ../shared (or $TRAJOPT_SHARED_DIR) and skip without it.
set -euo pipefail
cd "$(dirname "$0")/.."

./deploy/install-deps.sh
jobs=$(nproc)
cmake -S . -B build-test -DCMAKE_BUILD_TYPE=Debug -DTRAJOPT_SANITIZE=address,undefined \
  -DTRAJOPT_WERROR=ON
cmake --build build-test -j"$jobs"

# The other three builds run at the lowest priority while the suite runs:
# its servers, sockets and child processes leave cores idle that these fill,
# and a test needing a core gets it first.
builds() {
  # What users build: Release, with the tests on, must compile.
  cmake -S . -B build-release -DCMAKE_BUILD_TYPE=Release -DTRAJOPT_BUILD_BENCH=OFF \
    -DTRAJOPT_WERROR=ON
  cmake --build build-release -j"$jobs"
  cmake -S . -B build-tsan -DCMAKE_BUILD_TYPE=Debug -DTRAJOPT_SANITIZE=thread \
    -DTRAJOPT_BUILD_BENCH=OFF -DTRAJOPT_WERROR=ON
  cmake --build build-tsan -j"$jobs" --target collision_test planner_test
  ./deploy/fuzz.sh --build-only
}
export -f builds
export jobs
setsid nice -n 19 bash -c 'set -euo pipefail; builds' >build-test/builds.log 2>&1 &
builds_pid=$!
trap 'kill -- -"$builds_pid" 2>/dev/null || true' EXIT

# UBSan findings fail the test that triggers them.
export UBSAN_OPTIONS=halt_on_error=1:print_stacktrace=1
ctest --test-dir build-test --output-on-failure -j"$jobs" --timeout 600

if ! wait "$builds_pid"; then
  tail -60 build-test/builds.log
  echo "test.sh: a build failed (build-test/builds.log)" >&2
  exit 1
fi
trap - EXIT

# Concurrent validations on one ValidatorScene, parallel inits on one
# PreparedScene: a data race there passes the suite above unseen. TSan needs
# the address space without ASLR on kernels with more mmap randomization
# than it expects; setarch -R runs each binary so.
export TSAN_OPTIONS=halt_on_error=1:second_deadlock_stack=1
for test in collision_test planner_test; do
  setarch "$(uname -m)" -R "build-tsan/bin/$test"
done

# A short fuzzing run: a regression that the seeds or a few seconds of
# mutation reach fails here, not only in a long run of deploy/fuzz.sh.
TRAJOPT_FUZZ_DIR=build-fuzz/short-run ./deploy/fuzz.sh 15
