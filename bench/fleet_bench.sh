#!/usr/bin/env bash
# Frames per second of one affordd against a writer with two read replicas behind the real
# nginx (deploy/nginx/affordd-fleet.conf), on this machine: ROBOTS clients streaming the real
# PoseCNN frames of DATA for SECONDS each, the 7 YCB models registered, nothing written
# meanwhile. Prints the two load_gen tables.
# Usage: bench/fleet_bench.sh [ROBOTS] [SECONDS] [DATA]
set -euo pipefail
cd "$(dirname "$0")/.."
ROBOTS="${1:-4}"
SECONDS_EACH="${2:-60}"
DATA="${3:-../shared/data}"
FRAMES=(--frames "$DATA/scenes/posecnn" --fx 1066.778 --fy 1067.487 --cx 312.9869
        --cy 241.3109 --depth-scale 10000 --robots "$ROBOTS" --seconds "$SECONDS_EACH"
        --add-every-s 1000000 --retrain-every-s 1000000)
WORK="$(mktemp -d)"
chmod 755 "$WORK"
PIDS=()
trap 'kill "${PIDS[@]}" 2>/dev/null || true; wait 2>/dev/null || true; rm -rf "$WORK"' EXIT

# start NAME FLAGS...: an affordd on a free loopback port; sets ADDR and LAST_PID.
start() {
  local name="$1"
  shift
  ./build/server/affordd --listen 127.0.0.1:0 --db "$WORK/$name.db" "$@" \
    >"$WORK/$name.out" 2>"$WORK/$name.log" &
  LAST_PID=$!
  PIDS+=("$LAST_PID")
  for _ in $(seq 1 100); do grep -q listening "$WORK/$name.out" 2>/dev/null && break; sleep 0.1; done
  ADDR="$(head -1 "$WORK/$name.out" | awk '{print $NF}')"
}

start writer --no-demo-models
WRITER="$ADDR"
WRITER_PID="$LAST_PID"
./build/client/affordctl --server "$WRITER" --quiet model add "$DATA/meshes/ycb/manifest.csv" \
  --wait >/dev/null
./build/client/affordctl --server "$WRITER" --quiet label import "$DATA/labels/affordances.json" \
  >/dev/null || true

echo "## One server ($(nproc) cores)"
./build/bench/load_gen --server "$WRITER" --server-pid "$WRITER_PID" "${FRAMES[@]}"

start replica1 --replica-of "$WRITER"
R1="$ADDR"
start replica2 --replica-of "$WRITER"
R2="$ADDR"
for replica in "$R1" "$R2"; do
  for _ in $(seq 1 300); do
    [ "$(./build/client/affordctl --server "$replica" --json model list 2>/dev/null |
         grep -c '"ready"')" = "7" ] && break
    sleep 0.2
  done
done
PORT="$(python3 -c 'import socket; s=socket.socket(); s.bind(("127.0.0.1",0)); print(s.getsockname()[1])')"
python3 deploy/nginx/render.py --listen "127.0.0.1:$PORT" --writer "$WRITER" --replica "$R1" \
  --replica "$R2" --prefix "$WORK" >"$WORK/nginx.conf"
nginx -c "$WORK/nginx.conf" -p "$WORK" &
PIDS+=("$!")
sleep 1
echo
echo "## A writer and two replicas behind nginx, on the same $(nproc) cores"
./build/bench/load_gen --server "127.0.0.1:$PORT" --server-pid "$WRITER_PID" "${FRAMES[@]}"
