#!/usr/bin/env bash
# Paper 000's Fig. 7 / Table I end to end: a fresh affordd on loopback, the six table-top demo
# models registered with affordctl and labelled (deploy/demo_labels.json), the real meshes of
# ../shared/data registered and labelled as a training set; then recognition_eval scores
# synthetic frames twice: with the operator labels, and with the demo models' labels cleared so
# that their affordances come from classifiers trained on the real meshes ("learned").
# Usage: bench/recognition_eval.sh [SCENES] [DATA_DIR] [SEED]; run after ./deploy/build.sh.
# The README's figures use seed 7: the recognition parameters were chosen on seeds 1 and 3.
set -euo pipefail
cd "$(dirname "$0")/.."
SCENES="${1:-40}"
DATA="${2:-../shared/data}"
SEED="${3:-7}"
source bench/start_affordd.sh
start_affordd --no-demo-models
./build/bench/recognition_eval write-models "$WORK/demo"
"${CTL[@]}" model add "$WORK/demo" >/dev/null          # first: their views are made first
"${CTL[@]}" label import deploy/demo_labels.json >/dev/null
"${CTL[@]}" model add "$DATA/meshes/ycb/manifest.csv" >/dev/null
"${CTL[@]}" model add "$DATA/meshes/furniture/manifest.csv" >/dev/null
"${CTL[@]}" label import "$DATA/labels/affordances.json" >/dev/null
MODELS=(box can ball mug bowl bottle)
for m in "${MODELS[@]}"; do
  for _ in $(seq 1 600); do
    shown="$("${CTL[@]}" --json model show "$m")"  # not piped into grep -q: pipefail
    [[ "$shown" == *'"recognition_views": "ready"'* ]] && break
    sleep 0.5
  done
done
echo "| labels | objects | recognised | stable pose | affordances (all) | affordances (non-hidden) | rotation err deg (median) | translation err mm | ADD-S mm | round trip ms |"
echo "|---|---|---|---|---|---|---|---|---|---|"
./build/bench/recognition_eval run --server "$ADDR" --scenes "$SCENES" --seed "$SEED" --label "operator" \
  --json "$WORK/operator.json"
for m in "${MODELS[@]}"; do
  for a in rollable containment liquid-containment unstable stackable-onto sittable; do
    "${CTL[@]}" label "$m" "$a" --clear >/dev/null
  done
done
"${CTL[@]}" train --wait --descriptors nds3,geom,see --classifiers svm,rf >/dev/null
./build/bench/recognition_eval run --server "$ADDR" --scenes "$SCENES" --seed "$SEED" --label "learned" \
  --json "$WORK/learned.json"
cat "$WORK/operator.json" "$WORK/learned.json" > "${EVAL_JSON:-/dev/null}"
