#!/usr/bin/env bash
# Side-by-side benchmark: `fit2ear reconstruct` vs a stock Open3D 0.20 pipeline
# (FPFH + RANSAC + ICP odometry, loop edges within groups of 6, LM pose graph,
# VoxelBlockGrid TSDF) on the same simulated recordings, in one run.
# Prints wall time, peak memory, ATE and ear Chamfer for both and the ratios,
# and writes bench/RESULTS.md.  Usage: bench/reconstruct/run.sh [N_RECORDINGS] [FRAMES]
set -euo pipefail
here=$(cd "$(dirname "$0")" && pwd); root=$(cd "$here/../.." && pwd)
n=${1:-4}; frames=${2:-100}
work=${F2E_BENCH_DIR:-$root/target/bench-reconstruct}
source "$(bash "$root/bench/venv.sh")"
cargo build --release -q --manifest-path "$root/Cargo.toml" -p fit2ear
bin="$root/target/release/fit2ear"
mkdir -p "$work"
kinds=("robot --card" "robot" "hand --card" "hand")
rows=()
for ((i = 0; i < n; i++)); do
  kind=${kinds[$((i % 4))]}; seed=$((100 + i)); name="s${seed}_$(echo "$kind" | tr -d ' -')"
  rec="$work/$name/recording"
  [ -d "$rec" ] || "$bin" simulate --out "$rec" --capture $kind --seed "$seed" --frames "$frames" >/dev/null
  ours="$work/$name/ours"; theirs="$work/$name/open3d"
  /usr/bin/time -f "%e %M" -o "$work/$name/ours.time" "$bin" reconstruct "$rec" --out "$ours" --no-eval >/dev/null 2>"$work/$name/ours.log" || echo "ours failed on $name (see $work/$name/ours.log)"
  /usr/bin/time -f "%e %M" -o "$work/$name/o3d.time" python "$here/open3d_pipeline.py" "$rec" --out "$theirs" >"$work/$name/o3d.json" 2>"$work/$name/o3d.log" || echo "open3d failed on $name"
  [ -f "$theirs/mesh.ply" ] && cp "$theirs/mesh.ply" "$theirs/ear.ply"
  ours_eval=$("$bin" eval "$rec" "$ours" --json 2>/dev/null || echo '{}')
  o3d_eval=$("$bin" eval "$rec" "$theirs" --json 2>/dev/null || echo '{}')
  rows+=("$name|$(cat "$work/$name/ours.time" 2>/dev/null)|$(cat "$work/$name/o3d.time" 2>/dev/null)|$(echo "$ours_eval" | python -c 'import json,sys; d=json.load(sys.stdin); t=d.get("trajectory") or {}; s=d.get("surface") or {}; print((t.get("ate_m") or {}).get("rmse",""), s.get("chamfer_m",""))')|$(echo "$o3d_eval" | python -c 'import json,sys; d=json.load(sys.stdin); t=d.get("trajectory") or {}; s=d.get("surface") or {}; print((t.get("ate_m") or {}).get("rmse",""), s.get("chamfer_m",""))')")
done
python - "$root/bench/RESULTS.md" "$n" "$frames" "${rows[@]}" <<'PY'
import sys
out, n, frames, rows = sys.argv[1], sys.argv[2], sys.argv[3], sys.argv[4:]
def f(x, s=1.0):
    try: return float(x) * s
    except Exception: return float("nan")
lines = ["# Benchmark: fit2ear reconstruct vs Open3D 0.20 reference pipeline", "",
         f"Command: `bench/reconstruct/run.sh {n} {frames}` (2 cores; {frames}-frame 640x480 simulated recordings).", "",
         "Wall time and peak RSS are of the reconstruction alone on both sides (`fit2ear reconstruct --no-eval`, `open3d_pipeline.py`); "
         "ATE and Chamfer come from one `fit2ear eval` of each output afterwards.", "",
         "| recording | ours wall s | O3D wall s | speed-up | ours RSS MB | O3D RSS MB | ours ATE mm | O3D ATE mm | ours Chamfer mm | O3D Chamfer mm |",
         "| --- | ---: | ---: | ---: | ---: | ---: | ---: | ---: | ---: | ---: |"]
for r in rows:
    name, ot, tt, om, tm = (r.split("|") + ["", "", "", "", ""])[:5]
    ow, orss = (ot.split() + ["", ""])[:2]; tw, trss = (tt.split() + ["", ""])[:2]
    oate, och = (om.split() + ["", ""])[:2]; tate, tch = (tm.split() + ["", ""])[:2]
    lines.append(f"| {name} | {f(ow):.2f} | {f(tw):.2f} | {f(tw)/f(ow):.1f}x | {f(orss)/1024:.0f} | {f(trss)/1024:.0f} | "
                 f"{f(oate,1e3):.3f} | {f(tate,1e3):.3f} | {f(och,1e3):.3f} | {f(tch,1e3):.3f} |")
text = "\n".join(lines) + "\n"
open(out, "w").write(text); print(text)
PY
