#!/usr/bin/env bash
# Load and soak: a fresh affordd with the 7 YCB models of DATA, then N robots streaming the real
# PoseCNN frames while an admin uploads a model every 20 s (three names in turn, replaced: the
# catalogue keeps its size) and retrains every 60 s, for T seconds.
# Prints the load_gen table; the server's memory samples go to MEMORY_CSV.
# Usage: bench/load_soak.sh [ROBOTS] [SECONDS] [DATA] [MEMORY_CSV] [AFFORDD FLAGS...]
set -euo pipefail
cd "$(dirname "$0")/.."
ROBOTS="${1:-4}"
SECONDS_TOTAL="${2:-600}"
DATA="${3:-../shared/data}"
CSV="${4:-/dev/null}"
shift $(( $# < 4 ? $# : 4 ))
source bench/start_affordd.sh
start_affordd --no-demo-models "$@"
"${CTL[@]}" model add "$DATA/meshes/ycb/manifest.csv" --wait >/dev/null
"${CTL[@]}" label import "$DATA/labels/affordances.json" >/dev/null || true
echo "affordd $(grep -o 'frames in work.*' "$WORK/log" || true)" >&2
./build/bench/load_gen --server "$ADDR" --server-pid "$PID" --frames "$DATA/scenes/posecnn" \
  --fx 1066.778 --fy 1067.487 --cx 312.9869 --cy 241.3109 --depth-scale 10000 \
  --robots "$ROBOTS" --seconds "$SECONDS_TOTAL" --memory-csv "$CSV"
grep -c "refused" "$WORK/log" >&2 || true
