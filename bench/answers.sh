#!/usr/bin/env bash
# Every answer recognition gives on a fixed set of frames, to compare two builds bit for bit: a
# change meant to keep answers (a restructure, a speed-up) must leave this output unchanged.
# A fresh affordd from BUILD gets the six table-top demo models and the YCB and furniture meshes
# of DATA; synthetic frames of SEEDS (written by recognition_eval with their ground truth) and
# the real PoseCNN, PCL and mOSD frames are sent through `afford stream --json`. Prints one JSON
# object a frame, every number at full precision, timings removed.
# Usage: bench/answers.sh [BUILD] [SCENES] [SEEDS] [DATA] > answers.jsonl; then diff two files.
set -euo pipefail
cd "$(dirname "$0")/.."
BUILD="${1:-build}"
SCENES="${2:-20}"
SEEDS="${3:-1 3 7}"
DATA="${4:-../shared/data}"
WORK="$(mktemp -d)"
"$BUILD/server/affordd" --listen 127.0.0.1:0 --db "$WORK/models.db" --no-demo-models \
  >"$WORK/out" 2>"$WORK/log" &
PID=$!
trap 'kill "$PID" 2>/dev/null || true; rm -rf "$WORK"' EXIT
for _ in $(seq 1 100); do grep -q listening "$WORK/out" 2>/dev/null && break; sleep 0.1; done
ADDR="$(head -1 "$WORK/out" | awk '{print $NF}')"
CTL=("$BUILD/client/affordctl" --server "$ADDR" --quiet)
"$BUILD/bench/recognition_eval" write-models "$WORK/demo"
"${CTL[@]}" model add "$WORK/demo" >/dev/null
"${CTL[@]}" label import deploy/demo_labels.json >/dev/null
"${CTL[@]}" model add "$DATA/meshes/ycb/manifest.csv" >/dev/null
"${CTL[@]}" model add "$DATA/meshes/furniture/manifest.csv" >/dev/null
for _ in $(seq 1 1200); do
  listed="$("${CTL[@]}" --json model list || true)"  # busy rendering: may time out
  [[ "$listed" == *'"recognition_views"'* && "$listed" != *'"recognition_views": "pending"'* ]] && break
  sleep 0.5
done
strip() { python3 -c '
import json, sys
for line in sys.stdin:
    line = line.strip()
    if not line.startswith("{"): continue
    j = json.loads(line)
    j.pop("timings_ms", None); j.pop("round_trip_ms", None)
    j["frame"] = "/".join(j.get("frame", "").split("/")[-2:]).replace("seed", "s")
    print(json.dumps(j, sort_keys=True))'; }
for seed in $SEEDS; do
  mkdir -p "$WORK/seed$seed"
  "$BUILD/bench/recognition_eval" run --server "$ADDR" --scenes "$SCENES" --seed "$seed" \
    --out "$WORK/seed$seed" >/dev/null
  "$BUILD/client/afford" --server "$ADDR" --json stream "$WORK/seed$seed"/*-depth.png \
    --fx 525 --fy 525 --cx 319.5 --cy 239.5 --depth-scale 1000 | strip
done
P="$DATA/scenes/posecnn"
"$BUILD/client/afford" --server "$ADDR" --json stream "$P"/*-depth.png --fx 1066.778 \
  --fy 1067.487 --cx 312.9869 --cy 241.3109 --depth-scale 10000 | strip
"$BUILD/client/afford" --server "$ADDR" --json stream "$DATA/scenes/pcl/milk_cartoon_all_small_clorox.pcd" \
  "$DATA"/scenes/mosd/*.pcd --fx 525 --fy 525 --cx 320 --cy 240 | strip
