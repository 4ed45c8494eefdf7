#!/usr/bin/env bash
# The whole test suite: installs what is missing, builds, runs every CTest test (unit,
# integration against a real affordd on loopback, and the real-data suite, which reads
# ../shared/data, or $AFFORD_SHARED_DATA, and fails naming the path when it is absent).
set -euo pipefail
cd "$(dirname "$0")/.."
./deploy/install-deps.sh
./deploy/build.sh
ctest --test-dir build --output-on-failure -j 2 --timeout 900
