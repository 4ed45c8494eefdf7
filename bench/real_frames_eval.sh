#!/usr/bin/env bash
# Precision and recall of recognition on the real frames of ../shared/data (docs/confidence.md):
# a fresh affordd gets the 7 YCB and 50 catalogue meshes; the PoseCNN frames (each with its
# colour image), the PCL milk scene and the 12 mOSD frames (where no object is in the database;
# the clouds carry their colours) are sent through `afford`,
# with every answer (--min-confidence 0) and with the default; bench/score_real_frames.py scores
# them against bench/data/real_frames_truth.json. The wrong names go to stderr.
# Usage: bench/real_frames_eval.sh [DATA] [ANSWERS_DIR]  (ANSWERS_DIR keeps the answers)
set -euo pipefail
cd "$(dirname "$0")/.."
DATA="${1:-../shared/data}"
KEEP="${2:-}"
source bench/start_affordd.sh
start_affordd --no-demo-models
add_shared_models "$DATA"
AFFORD=(./build/client/afford --server "$ADDR" --json stream)
echo "| min_confidence | source | frames | named | right | precision | visible named right | recall |"
echo "|---|---|---|---|---|---|---|---|"
for setting in 0 default; do
  extra=()
  [[ "$setting" != default ]] && extra=(--min-confidence "$setting")
  {
    # The PoseCNN frames with their colour images, one call each; the PCD clouds carry theirs.
    for depth in "$DATA"/scenes/posecnn/*-depth.png; do
      ./build/client/afford --server "$ADDR" --json recognize "$depth" --rgb "${depth%-depth.png}-color.png" \
        --fx 1066.778 --fy 1067.487 --cx 312.9869 --cy 241.3109 --depth-scale 10000 "${extra[@]}" |
        python3 -c 'import json, sys; print(json.dumps(json.load(sys.stdin)))'
    done
    "${AFFORD[@]}" "$DATA/scenes/pcl/milk_cartoon_all_small_clorox.pcd" "$DATA"/scenes/mosd/*.pcd \
      --fx 525 --fy 525 --cx 320 --cy 240 "${extra[@]}"
  } >"$WORK/answers_$setting.jsonl"
  python3 bench/score_real_frames.py bench/data/real_frames_truth.json "$setting" \
    <"$WORK/answers_$setting.jsonl"
  if [[ -n "$KEEP" ]]; then mkdir -p "$KEEP" && cp "$WORK/answers_$setting.jsonl" "$KEEP/"; fi
done
