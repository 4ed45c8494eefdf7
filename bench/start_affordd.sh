# Sourced by the benchmark scripts: start_affordd [AFFORDD FLAGS...] makes a scratch folder
# WORK (removed on exit), starts a fresh affordd on a free loopback port with a database there
# (stopped on exit) and sets PID, ADDR and CTL (affordctl talking to it, quietly). $AFFORDD, when
# set, is the server binary (to compare two builds); ./build/server/affordd otherwise.
start_affordd() {
  WORK="$(mktemp -d)"
  trap 'kill "$PID" 2>/dev/null || true; rm -rf "$WORK"' EXIT
  "${AFFORDD:-./build/server/affordd}" --listen 127.0.0.1:0 --db "$WORK/models.db" "$@" \
    >"$WORK/out" 2>"$WORK/log" &
  PID=$!
  for _ in $(seq 1 100); do grep -q listening "$WORK/out" 2>/dev/null && break; sleep 0.1; done
  ADDR="$(head -1 "$WORK/out" | awk '{print $NF}')"
  CTL=(./build/client/affordctl --server "$ADDR" --quiet)
}

# add_shared_models DATA: the 7 YCB and 50 catalogue meshes of DATA/meshes registered in the
# server start_affordd started, returning once their recognition views are made.
add_shared_models() {
  "${CTL[@]}" model add "$1/meshes/ycb/manifest.csv" --wait >/dev/null
  "${CTL[@]}" model add "$1/meshes/furniture/manifest.csv" --wait --wait-s 1800 >/dev/null
}
