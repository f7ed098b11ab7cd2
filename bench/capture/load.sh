#!/usr/bin/env bash
# Load benchmark: 4 replay "phones" stream 640x480 frames at 10 Hz for 60 s to
# one capture server on loopback. Prints frames sent/stored/lost, MB/s and
# the server's peak RSS. Usage: bench/capture/load.sh [seconds]
# (F2E_BIN=path/to/fit2ear uses that binary instead of building one.)
set -euo pipefail
cd "$(dirname "$0")/../.."
SECONDS_RUN=${1:-60}
PY=${F2E_PYTHON:-bench/.venv/bin/python}
export CARGO_TARGET_DIR=${CARGO_TARGET_DIR:-target}
if [ -n "${F2E_BIN:-}" ]; then
  BIN=$F2E_BIN
else
  cargo build --release -p fit2ear >/dev/null
  BIN=$CARGO_TARGET_DIR/release/fit2ear
fi
WORK=$(mktemp -d)
trap 'kill $SERVER 2>/dev/null || true; rm -rf "$WORK"' EXIT
"$PY" bench/capture/make_source.py "$WORK/SRC_L_H"
TOKEN=0123456789abcdef0123456789abcdef
PORT=$((20000 + RANDOM % 20000))
"$BIN" capture serve --data "$WORK/data" --bind 127.0.0.1:$PORT --token $TOKEN > "$WORK/server.log" &
SERVER=$!
for _ in $(seq 100); do grep -q '^token:' "$WORK/server.log" 2>/dev/null && break; sleep 0.1; done
PIDS=()
for k in 1 2 3 4; do
  "$BIN" capture replay "$WORK/SRC_L_H" --server http://127.0.0.1:$PORT --token $TOKEN --wait-for-start --repeat > "$WORK/phone$k.json" &
  PIDS+=($!)
done
sleep 2
for k in 1 2 3 4; do
  curl -s -X POST -H "X-Fit2ear-Token: $TOKEN" -H 'Content-Type: application/json' \
    -d "{\"label\":\"LOAD$k\",\"side\":\"L\",\"capture\":\"H\"}" http://127.0.0.1:$PORT/api/start >/dev/null
done
START=$(date +%s.%N)
sleep "$SECONDS_RUN"
curl -s -X POST -H "X-Fit2ear-Token: $TOKEN" -H 'Content-Type: application/json' -d '{}' http://127.0.0.1:$PORT/api/stop >/dev/null
for p in "${PIDS[@]}"; do wait "$p"; done
END=$(date +%s.%N)
RSS_KB=$(grep VmHWM /proc/$SERVER/status | awk '{print $2}')
SENT=0; for k in 1 2 3 4; do SENT=$((SENT + $(grep '"frames_sent"' "$WORK/phone$k.json" | tr -dc 0-9))); done
STORED=$(find "$WORK/data" -name 'time_*.data' | wc -l)
BYTES=$(du -sb "$WORK/data" | awk '{print $1}')
echo "phones 4, duration $(echo "$END - $START" | bc) s"
echo "frames sent $SENT, stored $STORED, lost $((SENT - STORED))"
echo "throughput $(echo "scale=1; $BYTES / ($END - $START) / 1000000" | bc) MB/s ($BYTES bytes stored)"
echo "server peak RSS $((RSS_KB / 1024)) MB"
