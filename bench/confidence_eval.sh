#!/usr/bin/env bash
# Calibration of recognition's confidence and unknown objects (docs/confidence.md): a fresh
# affordd gets the table-top meshes of ../shared/data (both worlds of bench/confidence_eval.cc),
# then synthetic frames of each world, with some objects registered and the others standing
# there as distractors, go through the server. Prints the table of docs/confidence.md and
# writes the reliability diagram.
# Usage: bench/confidence_eval.sh [SCENES] [SEEDS] [OUT.png] [SAMPLES.jsonl]
set -euo pipefail
cd "$(dirname "$0")/.."
SCENES="${1:-30}"
SEEDS="${2:-11 12}"
PNG="${3:-docs/confidence_reliability.png}"
SAMPLES="${4:-/dev/null}"
source bench/start_affordd.sh
start_affordd --no-demo-models
./build/bench/confidence_eval manifest ../shared/data "$WORK/meshes.csv"
"${CTL[@]}" model add "$WORK/meshes.csv" --wait >/dev/null
for world in a b; do
  for seed in $SEEDS; do
    ./build/bench/confidence_eval run --server "$ADDR" --data ../shared/data --world "$world" \
      --scenes "$SCENES" --seed "$seed" >>"$WORK/samples.jsonl"
  done
done
if [[ "$SAMPLES" != /dev/null ]]; then cp "$WORK/samples.jsonl" "$SAMPLES"; fi
./build/bench/confidence_eval report "$WORK/samples.jsonl" --png "$PNG"
