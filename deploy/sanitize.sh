#!/usr/bin/env bash
# Builds the project and its tests with sanitizers into ./build-SANITIZER and runs the test
# suite there. SANITIZER: asan (address and undefined behaviour, the default) or tsan (threads;
# gRPC, protobuf and OpenMP from Debian are not instrumented, so its reports inside them are
# not the project's, see docs/security.md). Under tsan a report does not fail the process that
# printed it: every process logs its reports to build-tsan/tsan-reports, and
# deploy/tsan_reports.py sorts them by whose code they are in and fails when any is the
# project's. The tests' waits are multiplied by the build's time scale (tests/CMakeLists.txt).
# Usage: deploy/sanitize.sh [asan|tsan] [CTEST ARGS...]
set -euo pipefail
cd "$(dirname "$0")/.."
KIND="${1:-asan}"
shift || true
case "$KIND" in
  asan) FLAGS="address,undefined" ;;
  tsan) FLAGS="thread" ;;
  *) echo "usage: deploy/sanitize.sh [asan|tsan] [CTEST ARGS...]" >&2; exit 2 ;;
esac
# Leaks are reported by LeakSanitizer at exit; gRPC's and OpenCV's static caches are not leaks.
export ASAN_OPTIONS="detect_leaks=0:abort_on_error=1"
export UBSAN_OPTIONS="print_stacktrace=1:halt_on_error=1"
# Set before the build too: listing a test binary's tests runs it.
REPORTS="$PWD/build-$KIND/tsan-reports"
export TSAN_OPTIONS="halt_on_error=0:report_signal_unsafe=0:exitcode=0:log_path=$REPORTS/tsan:\
suppressions=$PWD/deploy/tsan.supp"
cmake -S . -B "build-$KIND" -G Ninja -DCMAKE_BUILD_TYPE=RelWithDebInfo \
  -DAFFORD_SANITIZE="$FLAGS" >/dev/null  # benchmarks too: the console's test uses one
if [ "$KIND" = tsan ]; then rm -rf "$REPORTS" && mkdir -p "$REPORTS"; fi
cmake --build "build-$KIND" -j "$(nproc)"
status=0
ctest --test-dir "build-$KIND" --output-on-failure -j 2 --timeout 1800 "$@" || status=$?
if [ "$KIND" = tsan ]; then
  python3 deploy/tsan_reports.py "$REPORTS" "$PWD" || status=1
fi
exit "$status"
