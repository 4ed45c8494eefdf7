#!/usr/bin/env bash
# End-to-end recognition speed through a fresh affordd on loopback (README "Speed"): the six
# table-top demo models plus scaled copies up to MODELS in the database, frames of 6 objects,
# 1, 2 and 4 concurrent clients. Usage: bench/recognition_speed.sh [MODELS] [FRAMES];
# run after ./deploy/build.sh. With 200 models the views take a while to render (progress shown).
set -euo pipefail
cd "$(dirname "$0")/.."
MODELS="${1:-20}"
FRAMES="${2:-30}"
source bench/start_affordd.sh
start_affordd --no-demo-models
./build/bench/recognition_eval write-models "$WORK/models" "$((MODELS - 6))"
"${CTL[@]}" model add "$WORK/models" >/dev/null
start=$(date +%s)
while true; do
  listed="$("${CTL[@]}" --json model list)"
  ready="$(grep -o '"recognition_views": "ready"' <<<"$listed" | wc -l || true)"
  printf '\rviews ready: %d / %d models (%d s)' "$ready" "$MODELS" "$(( $(date +%s) - start ))" >&2
  [[ "$ready" -ge "$MODELS" ]] && break
  sleep 2
done
echo >&2
echo "| models | clients | frames | round trip | p90 | decode | segment | recognise | affordances | server total | frames/s | objects/frame |"
echo "|---|---|---|---|---|---|---|---|---|---|---|---|"
for clients in 1 2 4; do
  ./build/bench/recognition_eval speed --server "$ADDR" --frames "$FRAMES" --clients "$clients"
done
