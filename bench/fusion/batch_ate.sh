#!/usr/bin/env bash
# Camera-trajectory ATE of `fit2ear trajectory` over the recordings of a
# `fit2ear simulate-dataset` folder, with any trajectory options, and the
# wall time of each run: one line per recording, then the median, mean and
# maximum ATE (mm) and the median wall time (s).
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
  start=$(date +%s.%N)
  if ! "$bin" trajectory "$rec" --out "$out/$name" "$@" > "$out/$name.log" 2>&1; then
    echo "$name FAIL" | tee -a "$table"
    continue
  fi
  end=$(date +%s.%N)
  ate=$("$bin" eval-trajectory "$out/$name/trajectory.tum" "$rec/groundtruth/trajectory.tum" |
    awk '/^ATE/ {print $3}')
  printf '%s %s %.2f\n' "$name" "$ate" "$(echo "$end - $start" | bc)" | tee -a "$table"
done
python3 - "$table" <<'EOF'
import statistics as st, sys
rows = [l.split() for l in open(sys.argv[1]) if len(l.split()) == 3]
ate = [float(r[1]) for r in rows]
wall = [float(r[2]) for r in rows]
failed = sum(1 for l in open(sys.argv[1]) if l.split()[1:2] == ["FAIL"])
if ate:
    print(f"{len(ate)} recordings ({failed} failed): ATE median {st.median(ate):.3f} mm, "
          f"mean {st.mean(ate):.3f}, max {max(ate):.3f}; at most 0.1 mm: {sum(a <= 0.1 for a in ate)}; "
          f"wall median {st.median(wall):.2f} s")
EOF
