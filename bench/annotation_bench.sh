#!/usr/bin/env bash
# Paper 001's annotation of a 300-frame sequence end to end: a fresh affordd on loopback (demo
# models with their part labels), a synthetic marker sequence written to disk, then
# `affordctl annotate sequence` (first-frame poses refined by ICP from a rough start is done in
# the integration tests; here the true first-frame poses are given, so the figures measure the
# camera motion and rendering), and `affordctl eval segmentation` against the truth.
# Usage: bench/annotation_bench.sh [FRAMES]; run after ./deploy/build.sh.
set -euo pipefail
cd "$(dirname "$0")/.."
FRAMES="${1:-300}"
source bench/start_affordd.sh
start_affordd --view-threads 0
CAMERA=(--fx 525 --fy 525 --cx 319.5 --cy 239.5)
start=$(date +%s.%N)
./build/bench/annotation_bench write "$WORK/sequence" --frames "$FRAMES"
echo "writing $FRAMES frames: $(echo "$(date +%s.%N) - $start" | bc) s"
# The paper's way (markers from the image alone, per-component average), then this service's.
for run in "paper --image-only-markers" "paper" "mean" "joint" "joint --refine-every-frame"; do
  read -r motion extra <<<"$run"
  out="$WORK/out_${motion}${extra//-/_}"
  start=$(date +%s.%N)
  # shellcheck disable=SC2086  # $extra is one optional flag
  ./build/client/affordctl --server "$ADDR" --quiet annotate sequence "$WORK/sequence" \
    --poses "$WORK/sequence/truth/first_poses.json" --marker-length 0.05 --motion "$motion" \
    $extra --out "$out" "${CAMERA[@]}"
  seconds="$(echo "$(date +%s.%N) - $start" | bc)"
  eval_json="$(./build/client/affordctl --json eval segmentation "$out/labels" \
    "$WORK/sequence/truth/labels")"
  echo "motion=$motion $extra: $FRAMES frames annotated in $seconds s; $eval_json" | tr -s ' \n' ' '
  echo
done
ps -o rss= -p "$PID" | awk '{printf "affordd resident memory after annotation: %.0f MiB\n", $1/1024}'
