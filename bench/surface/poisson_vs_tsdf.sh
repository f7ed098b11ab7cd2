#!/usr/bin/env bash
# TSDF (ours) vs screened Poisson (Open3D 0.20's PoissonRecon) on the same
# frames at the same true poses: does Poisson win on completeness (issue 6)?
# Usage: bench/surface/poisson_vs_tsdf.sh RECORDING [WORK_DIR] [POISSON_DEPTH] [TRIM]
# Prints eval-surface of the raw TSDF mesh, the ear model and the Poisson mesh
# (25 mm ball around the true ear centre, completeness on the part the
# cameras saw).
set -euo pipefail
here=$(cd "$(dirname "$0")" && pwd); root=$(cd "$here/../.." && pwd)
rec=$1; work=${2:-/tmp/poisson_vs_tsdf}; depth=${3:-10}; trim=${4:-0.01}
py=$(dirname "$(bash "$root/bench/venv.sh")")/python
cargo build --release -q --manifest-path "$root/Cargo.toml" -p fit2ear
bin="$root/target/release/fit2ear"
mkdir -p "$work"
gt="$rec/groundtruth"
"$bin" mesh "$rec" --trajectory "$gt/trajectory.tum" --out "$work/tsdf" | tail -1
centre=$("$py" -c "import json,sys; print(*json.load(open(sys.argv[1]))['ear_center_in_world'])" "$gt/truth.json")
"$py" "$here/poisson_mesh.py" "$rec" "$gt/trajectory.tum" --center $centre \
  --depth "$depth" --trim "$trim" --out "$work/poisson.ply"
for m in "$work/tsdf/mesh.ply" "$work/tsdf/ear.ply" "$work/poisson.ply"; do
  echo "== $m"
  "$bin" eval-surface "$m" "$gt/surface.ply" --recording "$rec" | sed -n 2,10p
done
