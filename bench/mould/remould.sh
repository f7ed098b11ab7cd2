#!/usr/bin/env bash
# Re-makes the earplug and its mould of every result of a `fit2ear batch`
# folder from the result's ear model (`ear.ply`), with the current binary,
# then summarises the moulds: pieces per half, cavity error, undercut.
# (The pipeline builds the plug from ear.ply the same way: same volume.)
# Usage: bench/mould/remould.sh BATCH_OUT NEW_OUT
set -euo pipefail
ROOT="$(cd "$(dirname "$0")/../.." && pwd)"
IN="$1"; OUT="$2"
cargo build --release -q -p fit2ear --manifest-path "$ROOT/Cargo.toml"
BIN="$ROOT/target/release/fit2ear"
mkdir -p "$OUT"
for d in "$IN"/*/; do
  r=$(basename "$d")
  [ -f "$d/ear.ply" ] || continue
  [ -f "$OUT/$r/mould/mould_report.json" ] && continue
  { "$BIN" earplug "$d/ear.ply" --out "$OUT/$r/plug" && "$BIN" mould "$OUT/$r/plug/earplug.stl" --out "$OUT/$r/mould"; } > "$OUT/$r.log" 2>&1 || echo "$r failed (see $OUT/$r.log)"
done
python3 "$ROOT/bench/mould/mould_stats.py" "$OUT"
