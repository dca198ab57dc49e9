#!/usr/bin/env bash
# Builds the libFuzzer targets of tests/fuzz in build-fuzz/ (clang-14, ASan +
# UBSan) and runs each for a time budget, then prints the executions of each
# and in total and every input that broke something.
#   deploy/fuzz.sh [SECONDS_PER_FUZZER [FUZZER...]]   default 600 s, all six
#   deploy/fuzz.sh --build-only [FUZZER...]           build, run nothing
# Environment:
#   TRAJOPT_FUZZ_DIR   where corpora and findings are kept (default
#                      /tmp/trajopt-fuzz): corpus/<fuzzer>/ grows from run to
#                      run and is merged (minimized) after each;
#                      runs/<date>/ holds each run's logs and findings
#   TRAJOPT_FUZZ_JOBS  fuzzers run at once (default: the number of cores)
#   TRAJOPT_FUZZ_RUNS  stop each fuzzer after this many executions instead
#                      (still within the time budget)
# Exit status 1 when any fuzzer found something: a crash, a sanitizer
# report, a broken invariant (tests/fuzz/fuzz_support.h), a leak, an input
# that ran out of memory or time; but not when assimp alone is at fault (see
# the summary below), which is reported. 2 when the build fails.
# Seeds are the files in tests/fuzz/corpus/, models/demo_arm, and those of
# ../shared (or $TRAJOPT_SHARED_DIR) when it is there; none are copied into
# the tree.
set -euo pipefail
cd "$(dirname "$0")/.."
repo=$(pwd)

build_only=
if [ "${1:-}" = --build-only ]; then
  build_only=1
  shift
fi
seconds=600
if [ -z "$build_only" ]; then
  seconds=${1:-600}
  shift || true
fi
fuzzers=("$@")
[ ${#fuzzers[@]} -gt 0 ] || fuzzers=(urdf_srdf_fuzzer mesh_fuzzer moveit_yaml_fuzzer
  trajopt_json_fuzzer cell_yaml_fuzzer wire_fuzzer)
jobs=${TRAJOPT_FUZZ_JOBS:-$(nproc)}
dir=${TRAJOPT_FUZZ_DIR:-/tmp/trajopt-fuzz}
shared=${TRAJOPT_SHARED_DIR:-$repo/../shared}
run="$dir/runs/$(date +%Y%m%d-%H%M%S)"
mkdir -p "$run"

# Only the engine libraries, the server's conversion sources and the fuzzers
# are compiled: no server binary, no tests.
cmake -S . -B build-fuzz -DCMAKE_BUILD_TYPE=Debug -DCMAKE_CXX_COMPILER=clang++-14 \
  -DTRAJOPT_FUZZ=ON -DTRAJOPT_BUILD_TESTS=OFF -DTRAJOPT_BUILD_BENCH=OFF >"$run/cmake.log"
cmake --build build-fuzz -j"$(nproc)" --target "${fuzzers[@]}" >"$run/build.log" ||
  { tail -50 "$run/build.log"; exit 2; }
[ -z "$build_only" ] || exit 0

# Per fuzzer: the longest input (robot files and meshes are large, problem
# files small) and the time one input may take (a RegisterRobot waits up to
# 20 s for its sandboxed mesh parser).
max_len() {
  case $1 in
    urdf_srdf_fuzzer | mesh_fuzzer | wire_fuzzer) echo 65536 ;;
    moveit_yaml_fuzzer) echo 16384 ;;
    *) echo 8192 ;;
  esac
}
timeout_s() { [ "$1" = wire_fuzzer ] && echo 30 || echo 10; }

# The wire fuzzer's first byte picks the message (tests/fuzz/wire_fuzzer.cc).
wire_kind() {
  case $1 in
    trajopt.v1.PlanRequest) echo 0 ;;
    trajopt.v1.CreateSceneRequest) echo 1 ;;
    trajopt.v1.RegisterRobotRequest) echo 2 ;;
    trajopt.v1.Cell) echo 3 ;;
    trajopt.v1.PlanInCellRequest) echo 4 ;;
    *) return 1 ;;
  esac
}

# A text file as a protobuf text-format string literal.
quoted() { printf '"'; sed -e 's/\\/\\\\/g' -e 's/"/\\"/g' "$1" | awk '{printf "%s\\n", $0}'; printf '"'; }

# The first $2 of the files named on stdin that are at most $1 bytes.
small() {
  local f n=0
  while [ "$n" -lt "$2" ] && read -r f; do
    if [ "$(stat -c %s "$f")" -le "$1" ]; then echo "$f"; n=$((n + 1)); fi
  done
}

seed() {
  local fuzzer=$1 out="$run/seeds/$1" f
  mkdir -p "$out"
  case $fuzzer in
    wire_fuzzer)
      for f in tests/fuzz/corpus/wire/*.txtpb; do
        local message
        message=$(sed -n 's/^# proto-message: //p' "$f")
        { printf '%s' "$(wire_kind "$message")"
          protoc --encode="$message" -I proto trajopt/v1/trajopt.proto <"$f"; } >"$out/$(basename "$f")"
      done
      { printf 'urdf: '; quoted models/demo_arm/demo_arm.urdf
        printf '\nsrdf: '; quoted models/demo_arm/demo_arm.srdf; } >"$run/demo_arm.txtpb"
      { printf 2; protoc --encode=trajopt.v1.RegisterRobotRequest -I proto trajopt/v1/trajopt.proto \
          <"$run/demo_arm.txtpb"; } >"$out/register_demo_arm"
      return ;;
    *) cp tests/fuzz/corpus/"${fuzzer%_fuzzer}"/* "$out/" ;;
  esac
  case $fuzzer in
    urdf_srdf_fuzzer)
      { printf 0; cat models/demo_arm/demo_arm.urdf; printf '\n@@srdf\n'
        cat models/demo_arm/demo_arm.srdf; } >"$out/demo_arm"
      if [ -d "$shared/robots/panda" ]; then
        { printf 0; cat "$shared/robots/panda/panda_spherized.urdf"; printf '\n@@srdf\n'
          cat "$shared/robots/panda/panda.srdf"; } >"$out/panda_spherized"
      fi ;;
    mesh_fuzzer)
      [ -d "$shared/robots" ] &&
        find "$shared/robots" -type f \( -iname '*.stl' -o -iname '*.dae' -o -iname '*.obj' \) |
        sort | small 65000 40 | while read -r f; do
          local ext=${f##*.}
          { echo "${ext,,}"; cat "$f"; } >"$out/$(basename "$f")"
        done ;;
    moveit_yaml_fuzzer)
      { printf 0; cat models/demo_arm/scene.yaml; } >"$out/demo_scene.yaml"
      { printf 1; cat models/demo_arm/request.yaml; } >"$out/demo_request.yaml"
      if [ -d "$shared/benchmarks" ]; then
        find "$shared/benchmarks" -name 'scene*.yaml' | sort | small 16000 20 | while read -r f; do
          { printf 0; cat "$f"; } >"$out/$(basename "$(dirname "$f")")_$(basename "$f")"
        done
        find "$shared/benchmarks" -name 'request*.yaml' | sort | small 16000 20 | while read -r f; do
          { printf 1; cat "$f"; } >"$out/$(basename "$(dirname "$f")")_$(basename "$f")"
        done
      fi ;;
    trajopt_json_fuzzer)
      [ -d "$shared/trajopt_json" ] && for f in "$shared"/trajopt_json/*.json; do
        { printf 7; cat "$f"; } >"$out/$(basename "$f")"
      done ;;
    cell_yaml_fuzzer)
      [ -d "$shared/benchmarks" ] &&
        find "$shared/benchmarks" -name 'cell.yaml' | sort | small 8000 20 | while read -r f; do
          cp "$f" "$out/$(basename "$(dirname "$f")").yaml"
        done ;;
  esac
  return 0
}

export ASAN_OPTIONS=${ASAN_OPTIONS:-detect_leaks=1}
export LSAN_OPTIONS=${LSAN_OPTIONS:-suppressions=$repo/tests/fuzz/lsan.supp:print_suppressions=0}
export UBSAN_OPTIONS=${UBSAN_OPTIONS:-print_stacktrace=1}

# One fuzzer for the time budget. A finding ends a libFuzzer run; the fuzzer
# then starts again on the time left (up to 10 findings), so that one
# finding does not end the search for others. (libFuzzer's -fork mode would
# do the same at half the executions per second.)
fuzz() {
  local fuzzer=$1 corpus="$dir/corpus/$1" findings="$run/findings/$1/"
  local deadline=$((SECONDS + seconds)) attempt=0 left before
  mkdir -p "$corpus" "$findings"
  while left=$((deadline - SECONDS)) && [ "$left" -gt 0 ] && [ "$attempt" -lt 10 ]; do
    attempt=$((attempt + 1))
    local -a flags=(-max_total_time="$left" -max_len="$(max_len "$fuzzer")"
      -timeout="$(timeout_s "$fuzzer")" -rss_limit_mb=2560 -artifact_prefix="$findings"
      -print_final_stats=1)
    [ -n "${TRAJOPT_FUZZ_RUNS:-}" ] && flags+=(-runs="$TRAJOPT_FUZZ_RUNS")
    [ -f "tests/fuzz/${fuzzer%_fuzzer}.dict" ] && flags+=(-dict="tests/fuzz/${fuzzer%_fuzzer}.dict")
    before=$(find "$findings" -type f | wc -l)
    "build-fuzz/bin/$fuzzer" "${flags[@]}" "$corpus" "$run/seeds/$fuzzer" \
      >"$run/logs/$fuzzer.$attempt.log" 2>&1 && break
    # An exit that left no input behind is the fuzzer's own failure.
    if [ "$(find "$findings" -type f | wc -l)" -eq "$before" ]; then
      echo "$fuzzer: libFuzzer failed (see $run/logs/$fuzzer.$attempt.log)" >"$run/logs/$fuzzer.failed"
      break
    fi
  done
  # The corpus minimized to the inputs that add coverage, for the next run.
  local merged="$dir/corpus/$fuzzer.merged"
  rm -rf "$merged" && mkdir -p "$merged"
  if "build-fuzz/bin/$fuzzer" -merge=1 -max_len="$(max_len "$fuzzer")" \
      -timeout="$(timeout_s "$fuzzer")" -rss_limit_mb=2560 -artifact_prefix="$run/merge-" \
      "$merged" "$corpus" \
      >"$run/logs/$fuzzer.merge.log" 2>&1; then
    rm -rf "$corpus" && mv "$merged" "$corpus"
  else
    rm -rf "$merged"
  fi
}

mkdir -p "$run/logs"
for fuzzer in "${fuzzers[@]}"; do seed "$fuzzer"; done
echo "fuzz: ${#fuzzers[@]} fuzzers, ${seconds} s each, $jobs at a time; logs and findings in $run"
running=0
for fuzzer in "${fuzzers[@]}"; do
  fuzz "$fuzzer" &
  running=$((running + 1))
  if [ "$running" -ge "$jobs" ]; then wait -n; running=$((running - 1)); fi
done
wait

# The first frame of a finding's stack outside the sanitizer runtimes,
# libFuzzer and glibc (abort, raise and the like): where it happened.
# One awk reading the log itself: a pipeline cut short by head -1 ended its
# writers with SIGPIPE, which pipefail and set -e turned into the script's
# exit (status 141) before any summary when a stack was long.
culprit() {
  awk '/^ +#[0-9]+ 0x/ && !/__(sanitizer|asan|lsan|ubsan|interceptor)|fuzzer::|in operator (new|delete)/ &&
       !/libc\.so|(nptl|stdlib|signal|sysdeps|csu)\// { print; exit }' "$1"
}

# Executions: the last "#N" progress or DONE line of each libFuzzer run.
# Findings: every input a run stopped at. assimp is not bounded, and the
# service parses meshes in a sandbox child whose memory and CPU limits and
# exit contain whatever it does (server/mesh_sandbox.h); so a finding whose
# stack starts in libassimp, and an out-of-memory input of mesh_fuzzer
# (which runs nothing else unbounded), are reported as assimp's and do not
# fail the run. Everything else does.
total=0
status=0
printf '%-20s %11s %7s %7s %7s  %s\n' fuzzer executions exec/s cov corpus findings
for fuzzer in "${fuzzers[@]}"; do
  execs=0 rate= cov= count=0 report=
  for log in "$run/logs/$fuzzer".[0-9]*.log; do
    [ -f "$log" ] || continue
    last=$(grep -E '^#[0-9]+' "$log" | tail -1 || true)
    execs=$((execs + $(sed -nE 's/^#([0-9]+).*/\1/p' <<<"$last" | grep . || echo 0)))
    rate=$(sed -nE 's/.*exec\/s: ([0-9]+).*/\1/p' <<<"$last")
    cov=$(sed -nE 's/.* cov: ([0-9]+).*/\1/p' <<<"$last")
    input=$(sed -nE '/Test unit written to /{s/.*Test unit written to (.*)$/\1/p;q}' "$log")
    [ -n "$input" ] || continue
    count=$((count + 1))
    what=$(grep -m1 -E 'ERROR: (AddressSanitizer|LeakSanitizer|libFuzzer)|runtime error:|FUZZ INVARIANT' \
      "$log" | sed -E 's/^==[0-9]+== ?//' | cut -c1-160)
    where=$(culprit "$log" | sed -E 's/^ +#[0-9]+ 0x[0-9a-f]+ +//' | cut -c1-160)
    if grep -q 'libassimp\.so' <<<"$where" ||
        { [ "$fuzzer" = mesh_fuzzer ] && [[ $input == */oom-* ]]; }; then
      owner="assimp's, contained by the mesh sandbox"
    else
      owner="FAILS"
      status=1
    fi
    report+="    $input"$'\n'"      $what"$'\n'"      at $where"$'\n'"      -> $owner"$'\n'
  done
  total=$((total + execs))
  corpus=$(find "$dir/corpus/$fuzzer" -type f | wc -l)
  printf '%-20s %11s %7s %7s %7s  %s\n' "$fuzzer" "$execs" "${rate:-?}" "${cov:-?}" "$corpus" \
    "$count"
  printf '%s' "$report"
  if [ -f "$run/logs/$fuzzer.failed" ]; then
    status=1
    cat "$run/logs/$fuzzer.failed"
  fi
done
echo "fuzz: $total executions in total"
if [ "$status" -ne 0 ]; then echo "fuzz: FOUND SOMETHING: see $run" >&2; fi
exit "$status"
