#!/usr/bin/env bash
# Robustness sweep: the whole pipeline (`fit2ear reconstruct`) on simulated
# recordings whose sensors differ from the simulator's defaults in the ways
# real phones do: an irregular frame stream (jitter, dropped frames), 30 Hz
# capture, smaller depth maps, a noisier or drifting depth scale, another
# focal length, a farther or shorter sweep, a distorting lens (barrel, 3 % at
# the corners, its tables in meta.json as iOS gives them: `lens` reads the
# frames rectified, as `reconstruct` does by default; `lensraw` the same
# recordings as captured, `read.rectify = false`), iOS's depth filtering
# (`filtered`: holes grown shut, smoothed, blended over time;
# `filterspace` without the temporal part, `filtertime` with it alone), an
# IMU whose axes misread by 0.3-1 % (`imuscale`) or that loses 10 % of its
# samples (`imudrop`), a head that moves during the scan (`headrest`: 0.1
# degree and 0.2 mm RMS, as on a chin rest; `headfree`: 0.5 degree and 1 mm,
# as in a free-hand self-scan; both guesses), hair above and behind the ear
# (`hair`: half its pixels lost, the rest 6 mm off the scalp with 2 mm of
# scatter; a guess). One row per variant and capture:
# ATE (mm), ear Chamfer (mm), completeness at 0.5 mm, IMU-offset error (ms),
# plug checks and volume, the plug's canal entrance and axis against the
# true canal's, seconds. Recordings are cached in bench/robustness/.data.
#
#   bench/robustness/sweep.sh [SEED] [VARIANTS...]
#
# Variants: default jitter drop jitterdrop hz30 res320 noise2x drift fx520 far arc160 lens lensraw filtered filterspace filtertime imuscale imudrop headrest headfree hair
set -euo pipefail
here=$(cd "$(dirname "$0")" && pwd)
root=$(cd "$here/../.." && pwd)
bin=${F2E_BIN:-$root/target/release/fit2ear}
[ -x "$bin" ] || (cd "$root" && cargo build --release -q)
seed=${1:-31}
shift || true
variants=${*:-"default jitter drop jitterdrop hz30 res320 noise2x drift fx520 far arc160 lens lensraw"}
data=$here/.data
mkdir -p "$data"
work=$(mktemp -d)
trap 'rm -rf "$work"' EXIT

sim_toml() {
  # Every variant has an IMU time offset, as real phones do (capture latency).
  printf '[imu]\ntime_offset_ns = 35000000\n'
  case $1 in
    default) ;;
    jitter) printf '[camera]\nframe_time_jitter_s = 0.006\n' ;;
    drop) printf '[camera]\nframe_drop_probability = 0.15\n' ;;
    jitterdrop) printf '[camera]\nframe_time_jitter_s = 0.006\nframe_drop_probability = 0.15\n' ;;
    hz30) printf '[camera]\nframe_rate_hz = 30.0\n' ;;
    res320) printf '[camera]\nwidth = 320\nheight = 240\n' ;;
    noise2x) printf '[noise]\nsigma_z_per_m2 = 0.014\n' ;;
    drift) printf '[noise]\nscale_drift_per_sequence = 0.003\n' ;;
    fx520) printf '[camera]\nfx_at_640_px = 520.0\nprincipal_offset_at_640_px = [4.0, -3.0]\n' ;;
    far) printf '[trajectory]\ndistance_m = 0.28\n' ;;
    arc160) printf '[trajectory]\narc_deg = 160.0\n' ;;
    lens | lensraw) printf '[camera]\nlens_distortion_at_corner = -0.03\n' ;;
    filtered) printf '[noise.filter]\nenabled = true\n' ;;
    filterspace) printf '[noise.filter]\nenabled = true\ntemporal_weight = 0.0\nhold_frames = 0\n' ;;
    filtertime) printf '[noise.filter]\nenabled = true\nsmoothing_radius_px = 0.0\nfill_rings_px = 0.0\n' ;;
    # IMU variants add keys to the [imu] table above.
    imuscale) printf 'gyro_scale_error = [0.005, -0.004, 0.003]\naccel_scale_error = [0.01, -0.008, 0.006]\n' ;;
    imudrop) printf 'sample_drop_probability = 0.1\n' ;;
    headrest) printf '[head]\nrotation_rms_deg = 0.1\ntranslation_rms_m = 0.0002\n' ;;
    headfree) printf '[head]\nrotation_rms_deg = 0.5\ntranslation_rms_m = 0.001\n' ;;
    hair) printf '[noise.hair]\nenabled = true\n' ;;
    *) echo "unknown variant $1" >&2; exit 2 ;;
  esac
}

echo "| variant | capture | frames | ATE mm | Chamfer mm | compl. 0.5 mm | IMU offset err ms | plug ok | plug mm3 | entrance mm | axis deg | s |"
echo "| --- | --- | --- | --- | --- | --- | --- | --- | --- | --- | --- | --- |"
for v in $variants; do
  for capture in robot hand; do
    # lensraw reads lens's recordings another way.
    simv=$v
    [ "$v" = lensraw ] && simv=lens
    rec=$data/${simv}_${capture}_s${seed}
    frames=100
    [ "$v" = hz30 ] && frames=300
    if [ ! -f "$rec/meta.json" ]; then
      rm -rf "$rec"
      sim_toml "$simv" > "$work/sim.toml"
      "$bin" simulate --out "$rec" --capture "$capture" --card --seed "$seed" \
        --subject "rob$seed" --frames "$frames" --config "$work/sim.toml" > /dev/null 2>&1
    fi
    out=$work/out
    rm -rf "$out"
    t0=$(date +%s.%N)
    : > "$work/reconstruct.toml"
    [ "$v" = lensraw ] && printf '[read]\nrectify = false\n' > "$work/reconstruct.toml"
    "$bin" reconstruct "$rec" --out "$out" --config "$work/reconstruct.toml" > "$work/log" 2>&1 || true
    t1=$(date +%s.%N)
    python3 - "$out/summary.json" "$rec" "$v" "$capture" "$(echo "$t1 - $t0" | bc)" <<'PY'
import json, os, sys
path, rec, v, cap, secs = sys.argv[1:]
n = sum(1 for f in os.listdir(rec) if f.startswith("depth_"))
try:
    d = json.load(open(path))
except (OSError, ValueError):
    print(f"| {v} | {cap} | {n} | failed | | | | | | | | {float(secs):.1f} |"); sys.exit()
e = d.get("eval") or {}
ate = (e.get("trajectory") or {}).get("ate_m", {}).get("rmse")
s = e.get("surface") or {}
c05 = next((x["completeness"] for x in s.get("thresholds", []) if abs(x["threshold_m"] - 5e-4) < 1e-9), None)
ep = d.get("earplug") or {}
ch = ep.get("checks") or {}
ok = bool(ch.get("watertight") and ch.get("edge_manifold") and ch.get("consistently_oriented") and ch.get("self_intersections") == 0)
dt = "-"
try:
    t = json.load(open(os.path.join(rec, "groundtruth", "truth.json")))
    c = json.load(open(os.path.join(os.path.dirname(path), "calibration.json")))
    if c.get("imu_time_offset_ns") is not None:
        dt = f"{abs(c['imu_time_offset_ns'] - t['imu_time_offset_ns']) * 1e-6:.1f}"
except (OSError, ValueError, KeyError):
    pass
an = e.get("anatomy") or {}
f = lambda x, k=1e3, p=3: "-" if x is None else f"{x * k:.{p}f}"
print(f"| {v} | {cap} | {n} | {f(ate)} | {f(s.get('chamfer_m'))} | {f(c05, 100, 1)} | {dt} | {'yes' if ok else 'NO'} | {f(ep.get('volume_mm3'), 1, 0)} "
      f"| {f(an.get('entrance_error_m'), 1e3, 2)} | {f(an.get('axis_error_deg'), 1, 1)} | {float(secs):.1f} |")
PY
  done
done
