#!/usr/bin/env bash
# Recall per setting (docs/recognition.md, "Recall per setting"): a fresh affordd gets the 7 YCB
# and 50 catalogue meshes of DATA, then bench/recall_eval renders table-top, floor, stacked,
# occluded and border frames with a Kinect's and a RealSense's noise and scores the answers.
# Usage: bench/recall_eval.sh [DATA] [FRAMES]   (about 10 minutes on 2 cores, most of it views)
set -euo pipefail
cd "$(dirname "$0")/.."
DATA="${1:-../shared/data}"
FRAMES="${2:-20}"
source bench/start_affordd.sh
start_affordd --no-demo-models
add_shared_models "$DATA"
./build/bench/recall_eval run --server "$ADDR" --data "$DATA" --frames "$FRAMES"
