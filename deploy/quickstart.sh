#!/usr/bin/env bash
# Installs, builds and starts affordd on its embedded default: a SQLite file at
# ~/.local/share/affordd/models.db (or $AFFORDD_DB) seeded with procedural demo models.
# Shows the models; on a database without classifiers, labels the demo models from
# deploy/demo_labels.json and trains a first classifier version (about 20 s), then shows what the
# mug affords in each stable pose. Keeps serving until Ctrl-C.
set -euo pipefail
cd "$(dirname "$0")/.."
./deploy/install-deps.sh
./deploy/build.sh

LISTEN="${AFFORDD_LISTEN:-127.0.0.1:50051}"
LOG="$(mktemp -t affordd.XXXXXX.out)"
./build/server/affordd --listen "$LISTEN" "$@" >"$LOG" &
PID=$!
trap 'kill "$PID" 2>/dev/null; wait "$PID" 2>/dev/null; rm -f "$LOG"' EXIT INT TERM
for _ in $(seq 1 100); do
  grep -q "listening on" "$LOG" 2>/dev/null && break
  kill -0 "$PID" 2>/dev/null || { echo "affordd failed to start" >&2; exit 1; }
  sleep 0.1
done
ADDR="$(head -1 "$LOG" | awk '{print $NF}')"
echo
echo "affordd is serving on $ADDR"
echo
CTL=(./build/client/affordctl --server "$ADDR")
"${CTL[@]}" model list
echo
if [ -z "$("${CTL[@]}" classifiers list)" ]; then
  echo "No classifiers yet: labelling the demo models and training a first version."
  "${CTL[@]}" label import deploy/demo_labels.json
  "${CTL[@]}" train --wait
  echo
fi
"${CTL[@]}" classifiers list
echo
"${CTL[@]}" model show mug
echo
echo "Part affordances (paper 001) of the demo knife, and the mug's as a picture:"
"${CTL[@]}" model parts knife
PARTS_PNG="${TMPDIR:-/tmp}/mug_parts.png"
"${CTL[@]}" model parts mug --pose 1 --out "$PARTS_PNG"
cat <<TOUR

Try, in another terminal:
  ./build/client/affordctl --server $ADDR model add MESH.obj --name my_mesh --units cm --up +Y
  ./build/client/affordctl --server $ADDR model show my_mesh
  ./build/client/affordctl --server $ADDR --json model show mug
  ./build/client/affordctl --server $ADDR model render mug --pose 0 --out mug.png
  ./build/client/affordctl --server $ADDR label my_mesh containment upright
  ./build/client/affordctl --server $ADDR label my_mesh --interactive
  ./build/client/affordctl --server $ADDR train --wait
  ./build/client/affordctl --server $ADDR label import ../shared/data/labels/affordances.json
  ./build/bench/annotation_bench write /tmp/seq --frames 30     # a synthetic marker sequence
  ./build/client/affordctl --server $ADDR annotate sequence /tmp/seq \\
      --poses /tmp/seq/truth/first_poses.json --marker-length 0.05 --out /tmp/dataset \\
      --fx 525 --fy 525 --cx 319.5 --cy 239.5
  ./build/client/affordctl eval segmentation /tmp/dataset/labels /tmp/seq/truth/labels
Stop the server with Ctrl-C.
TOUR
wait "$PID"
