#!/usr/bin/env bash
# Builds the fuzz targets with Debian's clang and libFuzzer, AddressSanitizer and
# UndefinedBehaviorSanitizer into ./build-fuzz, and runs each for SECONDS (default 60) from a
# copy of its seed corpus (tests/fuzz/corpus). New inputs that found new paths stay in
# build-fuzz/corpus/NAME; a crash leaves crash-* files there and fails the script.
# Usage: deploy/fuzz.sh [SECONDS] [TARGET...]   (targets: frame_decode mesh_import mesh_upload label_parse request)
set -euo pipefail
cd "$(dirname "$0")/.."
SECONDS_EACH="${1:-60}"
shift || true
TARGETS=("$@")
[ ${#TARGETS[@]} -eq 0 ] && TARGETS=(frame_decode mesh_import mesh_upload label_parse request)
CC=clang-14 CXX=clang++-14 cmake -S . -B build-fuzz -G Ninja -DCMAKE_BUILD_TYPE=RelWithDebInfo \
  -DAFFORD_FUZZ=ON -DAFFORD_SANITIZE=address,undefined -DAFFORD_BUILD_BENCH=OFF >/dev/null
cmake --build build-fuzz -j "$(nproc)" --target "${TARGETS[@]/#/fuzz_}"
export ASAN_OPTIONS="detect_leaks=0:allocator_may_return_null=1"
export UBSAN_OPTIONS="print_stacktrace=1:halt_on_error=1"
status=0
for t in "${TARGETS[@]}"; do
  mkdir -p "build-fuzz/corpus/$t"
  seeds="$t"
  [ "$t" = mesh_upload ] && seeds=mesh_import  # the same inputs, through the analysis child
  cp -n tests/fuzz/corpus/"$seeds"/* "build-fuzz/corpus/$t/"
  echo "fuzz: $t for $SECONDS_EACH s"
  (cd "build-fuzz/corpus" && "../tests/fuzz/fuzz_$t" -max_total_time="$SECONDS_EACH" \
     -rss_limit_mb=4096 -max_len=65536 -timeout=10 -print_final_stats=1 "$t" 2>&1 |
     grep -E "^#[0-9]+.*DONE|stat::number_of_executed_units|ERROR|SUMMARY|crash-|Test unit written" ) || true
  if ls build-fuzz/corpus/crash-* build-fuzz/corpus/timeout-* build-fuzz/corpus/oom-* >/dev/null 2>&1; then
    echo "fuzz: $t found a failing input (build-fuzz/corpus/)"
    status=1
  fi
done
exit $status
