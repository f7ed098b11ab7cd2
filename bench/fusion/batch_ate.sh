#!/usr/bin/env bash
# Camera-trajectory ATE of `fit2ear trajectory` over the recordings of a
# `fit2ear simulate-dataset` folder, with any trajectory options, and the
# wall and CPU (user + system) time of each run: one line per recording
# (name, ATE mm, wall s, CPU s), then the median, mean and maximum ATE and the
# median wall and CPU times. On a shared machine the wall time follows the
# other processes' load; CPU / 2 is what the run would take on two free
# cores at perfect parallel efficiency, so the two bracket it.
#
#   bench/fusion/batch_ate.sh DATASET OUT [GLOB] [-- trajectory options...]
#
# GLOB picks recordings by name (default '*'; '*_?_R*' for the robot scans).
# Examples:
#   bench/fusion/batch_ate.sh DS /tmp/vi '*_?_R*' -- --sources vision,imu
#   bench/fusion/batch_ate.sh DS /tmp/crop '*' -- --config crop.toml
set -euo pipefail
here=$(cd "$(dirname "$0")" && pwd)
root=$(cd "$here/../.." && pwd)
bin=${F2E_BIN:-$root/target/release/fit2ear}
[ -x "$bin" ] || (cd "$root" && cargo build --release -q -p fit2ear)
ds=${1:?usage: batch_ate.sh DATASET OUT [GLOB] [-- options]}
out=${2:?usage: batch_ate.sh DATASET OUT [GLOB] [-- options]}
shift 2
glob='*'
if [ $# -gt 0 ] && [ "$1" != "--" ]; then glob=$1; shift; fi
[ $# -gt 0 ] && [ "$1" = "--" ] && shift
mkdir -p "$out"
table=$out/ate.txt
: > "$table"
for rec in "$ds"/$glob; do
  [ -d "$rec/groundtruth" ] || continue
  name=$(basename "$rec")
  # bash's `time`: wall, user and system seconds of the run.
  TIMEFORMAT='%R %U %S'
  if ! { time "$bin" trajectory "$rec" --out "$out/$name" "$@" > "$out/$name.log" 2>&1; } 2> "$out/$name.time"; then
    echo "$name FAIL" | tee -a "$table"
    continue
  fi
  read -r wall user sys < "$out/$name.time"
  ate=$("$bin" eval-trajectory "$out/$name/trajectory.tum" "$rec/groundtruth/trajectory.tum" |
    awk '/^ATE/ {print $3}')
  printf '%s %s %.2f %.2f\n' "$name" "$ate" "$wall" "$(echo "$user + $sys" | bc)" | tee -a "$table"
done
python3 - "$table" <<'EOF'
import statistics as st, sys
rows = [l.split() for l in open(sys.argv[1]) if len(l.split()) == 4]
ate = [float(r[1]) for r in rows]
wall = [float(r[2]) for r in rows]
cpu = [float(r[3]) for r in rows]
failed = sum(1 for l in open(sys.argv[1]) if l.split()[1:2] == ["FAIL"])
if ate:
    print(f"{len(ate)} recordings ({failed} failed): ATE median {st.median(ate):.3f} mm, "
          f"mean {st.mean(ate):.3f}, max {max(ate):.3f}; at most 0.1 mm: {sum(a <= 0.1 for a in ate)}; "
          f"wall median {st.median(wall):.2f} s (90th percentile {sorted(wall)[int(0.9 * (len(wall) - 1))]:.2f}), "
          f"CPU median {st.median(cpu):.2f} s")
EOF
