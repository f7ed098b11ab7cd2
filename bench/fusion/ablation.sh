#!/usr/bin/env bash
# Ablation of the pose graph's sources on simulated recordings: for each capture
# kind (robot/hand x card/no card) and seed, `fit2ear trajectory` with vision
# only, vision+IMU, vision+robot and all sources, ATE against groundtruth/.
#
#   bench/fusion/ablation.sh [SEEDS] [EXTRA_TOML]
#
# SEEDS defaults to "1 2"; EXTRA_TOML is appended to every run's config (e.g. to
# compare an option). Simulated recordings are cached in bench/fusion/.data.
# Each recording gets a seed-dependent IMU time offset (20-50 ms) so that the
# time-offset calibration is exercised. Prints a Markdown table.
set -euo pipefail
here=$(cd "$(dirname "$0")" && pwd)
root=$(cd "$here/../.." && pwd)
bin=${F2E_BIN:-$root/target/release/fit2ear}
[ -x "$bin" ] || (cd "$root" && cargo build --release -q)
seeds=${1:-"1 2"}
extra=${2:-}
data=$here/.data
work=$(mktemp -d)
trap 'rm -rf "$work"' EXIT
mkdir -p "$data"
ate() { "$bin" eval-trajectory "$1" "$2" 2>/dev/null | awk '/^ATE/ {print $3}'; }
echo "| recording | vision | vision+imu | vision+robot | all | IMU offset err ms | arm clock err ms | s (all) |"
echo "| --- | --- | --- | --- | --- | --- | --- | --- |"
for seed in $seeds; do
  for kind in robot hand; do
    for card in card nocard; do
      name=${kind}_${card}_s${seed}
      rec=$data/$name
      if [ ! -f "$rec/meta.json" ]; then
        rm -rf "$rec"
        off=$(( (20 + (seed * 7 + ${#kind} * 3 + ${#card}) % 31) * 1000000 ))
        printf '[imu]\ntime_offset_ns = %d\n' "$off" > "$work/sim.toml"
        side=$([ $((seed % 2)) = 0 ] && echo R || echo L)
        "$bin" simulate --out "$rec" --capture "$kind" $([ "$card" = card ] && echo --card) \
          --seed "$seed" --side "$side" --config "$work/sim.toml" > /dev/null 2>&1
      fi
      row="| $name"
      for src in vision vision,imu vision,robot all; do
        if [ "$kind" = hand ] && [[ "$src" == *robot* ]]; then row="$row | -"; continue; fi
        printf '%b\n' "$extra" > "$work/cfg.toml"
        out=$work/out_$src
        rm -rf "$out"
        t0=$(date +%s.%N)
        if [ "$src" = all ]; then
          "$bin" trajectory "$rec" --out "$out" --config "$work/cfg.toml" > /dev/null 2>&1 || true
        else
          "$bin" trajectory "$rec" --out "$out" --config "$work/cfg.toml" --sources "$src" > /dev/null 2>&1 || true
        fi
        t1=$(date +%s.%N)
        if [ -f "$out/trajectory.tum" ]; then
          row="$row | $(ate "$out/trajectory.tum" "$rec/groundtruth/trajectory.tum")"
        else
          row="$row | failed"
        fi
        if [ "$src" = all ]; then
          errs=$(python3 - "$out/calibration.json" "$rec/groundtruth/truth.json" <<'PY'
import json, sys
try:
    c = json.load(open(sys.argv[1])); t = json.load(open(sys.argv[2]))
except Exception:
    print("- | -"); sys.exit()
def err(a, b):
    return "-" if a is None or b is None else "%.1f" % ((a - b) / 1e6)
print(err(c.get("imu_time_offset_ns"), t.get("imu_time_offset_ns")), "|",
      err(c.get("joints_clock_offset_ns"), t.get("joints_clock_offset_ns") if c.get("joints_clock_offset_ns") is not None else None))
PY
)
          row="$row | $errs | $(printf %.1f "$(echo "$t1 - $t0" | bc)")"
        fi
      done
      echo "$row |"
    done
  done
done
