#!/usr/bin/env bash
# Registration end to end: the real affordd on loopback with a temporary database, the real
# affordctl uploading each benchmark mesh; prints the wall time per mesh and the server's own
# split (receive, analysis, computed evidence, store) from its log. Run after ./deploy/build.sh.
set -euo pipefail
cd "$(dirname "$0")/.."
source bench/start_affordd.sh
start_affordd --no-demo-models
./build/bench/registration_bench --repeats 1 --write "$WORK" >/dev/null
echo "| mesh | file MB | wall ms (affordctl) | server: receive ms | analysis ms | evidence ms | store ms |"
echo "|---|---|---|---|---|---|---|"
for f in $(ls "$WORK"/*.ply | sort -t_ -k2 -n); do
  name="$(basename "$f" .ply)"
  start=$(date +%s%N)
  ./build/client/affordctl --server "$ADDR" --quiet model add "$f" >/dev/null
  end=$(date +%s%N)
  line="$(grep "registered '$name'" "$WORK/log")"
  receive=$(sed -E 's/.*receive ([0-9.]+) ms.*/\1/' <<<"$line")
  analysis=$(sed -E 's/.*analysis ([0-9.]+) ms.*/\1/' <<<"$line")
  evidence=$(sed -E 's/.*evidence ([0-9.]+) ms.*/\1/' <<<"$line")
  store=$(sed -E 's/.*store ([0-9.]+) ms.*/\1/' <<<"$line")
  printf "| %s | %s | %d | %.0f | %.0f | %.0f | %.0f |\n" "$name" \
    "$(awk -v b="$(stat -c %s "$f")" 'BEGIN { printf "%.1f", b / 1e6 }')" \
    $(( (end - start) / 1000000 )) "$receive" "$analysis" "$evidence" "$store"
done
