#!/usr/bin/env bash
# Installs, builds and starts affordd on its embedded default: a SQLite file at
# ~/.local/share/affordd/models.db (or $AFFORDD_DB) seeded with procedural demo models.
# Shows the models; on a database without classifiers, labels the demo models from
# deploy/demo_labels.json and trains a first classifier version (a few seconds), then shows what the
# mug affords in each stable pose. Then the main job: a depth frame recognised — a real PoseCNN
# frame of ../shared/data with its YCB models registered, or else a table-top frame of the demo
# models that the project renders itself — with an overlay picture. Keeps serving until Ctrl-C.
set -euo pipefail
cd "$(dirname "$0")/.."
./deploy/install-deps.sh
./deploy/build.sh

LISTEN="${AFFORDD_LISTEN:-127.0.0.1:50051}"
CONSOLE="${AFFORDD_CONSOLE-127.0.0.1:8080}"  # the operator console; empty: none
LOG="$(mktemp -t affordd.XXXXXX.out)"
./build/server/affordd --listen "$LISTEN" ${CONSOLE:+--console "$CONSOLE"} "$@" >"$LOG" &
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
if [ -n "$CONSOLE" ]; then
  for _ in $(seq 1 50); do grep -q "console on" "$LOG" && break; sleep 0.1; done
  echo "the operator console: $(grep -m1 "console on" "$LOG" | awk '{print $NF}')"
fi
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
echo
echo "Recognition: waiting for the models' recognition views (rendered in the background)."
DATA="${AFFORD_DATA:-../shared/data}"
OVERLAY="${TMPDIR:-/tmp}/affordd_recognition.png"
wait_for_views() {
  for _ in $(seq 1 900); do
    pending="$("${CTL[@]}" --json model list | sed -n 's/.*"views_pending": \([0-9]*\).*/\1/p')"
    [ "${pending:-1}" = "0" ] && break
    printf '\rviews pending: %s models ' "${pending:-?}" >&2
    sleep 1
  done
  echo >&2
}
if [ -f "$DATA/meshes/ycb/manifest.csv" ] && [ -f "$DATA/scenes/posecnn/000002-depth.png" ]; then
  # The YCB objects of the real frame, registered once.
  "${CTL[@]}" model show ycb_bowl >/dev/null 2>&1 || "${CTL[@]}" model add "$DATA/meshes/ycb/manifest.csv"
  wait_for_views
  FRAME="$DATA/scenes/posecnn/000002-depth.png"
  # Asked for the YCB models, the objects of this frame: the demo models would be candidates
  # too, and a confident wrong name among them is what the project's open issues are about.
  YCB="ycb_mug,ycb_bowl,ycb_pitcher,ycb_bleach_cleanser,YcbMasterChefCan,YcbTomatoSoupCan,YcbMustardBottle"
  ./build/client/afford --server "$ADDR" recognize "$FRAME" --fx 1066.778 --fy 1067.487 \
    --cx 312.9869 --cy 241.3109 --depth-scale 10000 --rgb "$DATA/scenes/posecnn/000002-color.png" \
    --models "$YCB" --overlay "$OVERLAY" --explain
else
  wait_for_views
  SCENE="$(mktemp -d)"
  ./build/bench/recognition_eval run --server "$ADDR" --scenes 1 --seed 7 --out "$SCENE" >/dev/null
  FRAME="$SCENE/0000-depth.png"
  ./build/client/afford --server "$ADDR" recognize "$FRAME" --fx 525 --fy 525 --cx 319.5 \
    --cy 239.5 --depth-scale 1000 --overlay "$OVERLAY"
fi
echo "The recognised frame, drawn with what was found: $OVERLAY"
echo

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
Or open the operator console in a browser: models, labelling, retraining, recognition and
annotation ($(grep -m1 "console on" "$LOG" 2>/dev/null | awk '{print $NF}')).
Stop the server with Ctrl-C.
TOUR
wait "$PID"
