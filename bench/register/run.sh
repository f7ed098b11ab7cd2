#!/usr/bin/env bash
# Speed and accuracy of f2e_register against Open3D 0.20 on the same clouds.
# Usage: bench/register/run.sh [OUT_DIR] [extra export args, e.g. --seed 1 --gap 3 --capture hand --repeat 3]
# (--repeat N: each stage timed as the fastest of N runs, on both sides.)
# F2E_BENCH_ROUNDS=R (default 2): R rounds per side, alternating ours and
# Open3D's, each side keeping its fastest per pair and stage, so that a slow
# spell of a shared machine does not fall on one side only. The last table
# printed is the result.
set -euo pipefail
ROOT="$(cd "$(dirname "$0")/../.." && pwd)"
OUT="${1:-/tmp/f2e_register_bench}"
shift || true
PY="${F2E_PYTHON:-$ROOT/bench/.venv/bin/python}"
ROUNDS="${F2E_BENCH_ROUNDS:-2}"
REPEAT=1
args=("$@")
for ((i = 0; i < ${#args[@]}; i++)); do
  if [ "${args[$i]}" = "--repeat" ]; then REPEAT="${args[$((i + 1))]}"; fi
done
cd "$ROOT"
rm -f "$OUT/open3d.json"
cargo run --release -q -p f2e_register --example register_eval -- export "$OUT" "$@"
"$PY" bench/register/open3d_bench.py "$OUT" > "$OUT/table.md"
for ((r = 2; r <= ROUNDS; r++)); do
  cargo run --release -q -p f2e_register --example register_eval -- time "$OUT" --repeat "$REPEAT"
  "$PY" bench/register/open3d_bench.py "$OUT" > "$OUT/table.md"
done
cat "$OUT/table.md"
