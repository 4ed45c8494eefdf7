# Sourced by the benchmark scripts: start_affordd [AFFORDD FLAGS...] starts a fresh affordd on
# a free loopback port with a database in $WORK (which the caller made and cleans up) and sets
# PID and ADDR. The caller's EXIT trap should kill "$PID".
start_affordd() {
  ./build/server/affordd --listen 127.0.0.1:0 --db "$WORK/models.db" "$@" \
    >"$WORK/out" 2>"$WORK/log" &
  PID=$!
  for _ in $(seq 1 100); do grep -q listening "$WORK/out" 2>/dev/null && break; sleep 0.1; done
  ADDR="$(head -1 "$WORK/out" | awk '{print $NF}')"
}
