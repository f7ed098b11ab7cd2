#!/usr/bin/env bash
# Speed and accuracy of f2e_register against Open3D 0.20 on the same clouds.
# Usage: bench/register/run.sh [OUT_DIR] [extra export args, e.g. --seed 1 --gap 3 --capture hand --repeat 3]
# (--repeat N: each stage timed as the fastest of N runs, on both sides)
set -euo pipefail
ROOT="$(cd "$(dirname "$0")/../.." && pwd)"
OUT="${1:-/tmp/f2e_register_bench}"
shift || true
PY="${F2E_PYTHON:-$ROOT/bench/.venv/bin/python}"
cd "$ROOT"
cargo run --release -q -p f2e_register --example register_eval -- export "$OUT" "$@"
"$PY" bench/register/open3d_bench.py "$OUT"
