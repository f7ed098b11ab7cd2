"""Aggregates a `fit2ear batch` output folder: every result's summary.json
(ATE, Chamfer, completeness, plug checks, volume, canal, wall, the plug's
canal entrance and axis against the true canal, mould undercut, cavity error and
halves in more than one piece; with the recording's groundtruth/truth.json, the
calibration's hand-eye and time-offset errors). Usage: python3 bench/batch_stats.py OUT_DIR [-v]"""
import json, math, os, sys, statistics as st
root = sys.argv[1]
rows = []

def q_to_r(q):
    x, y, z, w = q
    return [[1 - 2 * (y * y + z * z), 2 * (x * y - z * w), 2 * (x * z + y * w)],
            [2 * (x * y + z * w), 1 - 2 * (x * x + z * z), 2 * (y * z - x * w)],
            [2 * (x * z - y * w), 2 * (y * z + x * w), 1 - 2 * (x * x + y * y)]]

def calibration_errors(result_dir, recording):
    """Hand-eye rotation (deg) and translation (m) errors and the IMU and
    joint-clock offset errors (s) against the simulator's truth.json, where both exist."""
    try:
        t = json.load(open(os.path.join(recording, "groundtruth", "truth.json")))
        c = json.load(open(os.path.join(result_dir, "calibration.json")))
    except (OSError, ValueError, TypeError):
        return {}
    out = {}
    if c.get("imu_time_offset_ns") is not None and t.get("imu_time_offset_ns") is not None:
        out["imu_dt"] = (c["imu_time_offset_ns"] - t["imu_time_offset_ns"]) * 1e-9
    if c.get("joints_clock_offset_ns") is not None and t.get("joints_clock_offset_ns") is not None:
        out["clock_dt"] = (c["joints_clock_offset_ns"] - t["joints_clock_offset_ns"]) * 1e-9
    def angle_deg(est, true):
        re, rt = q_to_r(est["rotation"]["q"]), [row[:3] for row in true[:3]]
        tr = sum(re[i][k] * rt[i][k] for i in range(3) for k in range(3))
        return math.degrees(math.acos(max(-1.0, min(1.0, (tr - 1) / 2))))
    x, f = c.get("flange_from_camera"), t.get("flange_from_camera")
    if x and f:
        out["he_deg"] = angle_deg(x, f)
        out["he_m"] = math.dist(x["translation"], [row[3] for row in f[:3]])
    y, g = c.get("imu_from_camera"), t.get("imu_from_camera")
    if y and g:
        out["cam_imu_deg"] = angle_deg(y, g)
        sigma = c.get("imu_from_camera_rotation_sigma_rad")
        if sigma:
            # The error about each camera axis over its one-sigma (the graph's
            # marginal): the largest ratio, and the largest sigma (deg).
            err = rotvec(matmul(transpose([row[:3] for row in g[:3]]), q_to_r(y["rotation"]["q"])))
            out["cam_imu_z"] = max(abs(e) / s for e, s in zip(err, sigma) if s > 0)
            out["cam_imu_sigma_deg"] = math.degrees(max(sigma))
    return out

def matmul(a, b):
    return [[sum(a[i][k] * b[k][j] for k in range(3)) for j in range(3)] for i in range(3)]

def transpose(a):
    return [list(r) for r in zip(*a)]

def rotvec(r):
    """Log of a rotation matrix (small angles fine)."""
    angle = math.acos(max(-1.0, min(1.0, (r[0][0] + r[1][1] + r[2][2] - 1) / 2)))
    v = [r[2][1] - r[1][2], r[0][2] - r[2][0], r[1][0] - r[0][1]]
    k = 0.5 if angle < 1e-9 else angle / (2 * math.sin(angle))
    return [k * x for x in v]

for r in sorted(os.listdir(root)):
    p = os.path.join(root, r, "summary.json")
    if not os.path.isfile(p): continue
    d = json.load(open(p))
    e = d.get("eval") or {}
    t = (e.get("trajectory") or {}).get("ate_m", {}).get("rmse")
    s = e.get("surface") or {}
    c05 = next((x["completeness"] for x in s.get("thresholds", []) if abs(x["threshold_m"]-5e-4)<1e-9), None)
    ep = d.get("earplug") or {}
    ch = ep.get("checks") or {}
    ok = ch.get("watertight") and ch.get("edge_manifold") and ch.get("consistently_oriented") and ch.get("self_intersections") == 0
    m = d.get("mould") or {}
    an = e.get("anatomy") or {}
    cal = calibration_errors(os.path.join(root, r), d.get("recording", ""))
    rows.append(dict(he_deg=cal.get("he_deg"), he_m=cal.get("he_m"), cam_imu_deg=cal.get("cam_imu_deg"), cam_imu_z=cal.get("cam_imu_z"), cam_imu_sigma=cal.get("cam_imu_sigma_deg"),
                     imu_dt=abs(cal["imu_dt"]) if "imu_dt" in cal else None,
                     clock_dt=abs(cal["clock_dt"]) if "clock_dt" in cal else None, entr=an.get("entrance_error_m"), entr_depth=an.get("entrance_depth_error_m"), axis=an.get("axis_error_deg"),
                     in_canal=(an.get("entrance_error_m", 1.0) <= 3e-3 and an.get("axis_error_deg", 90.0) <= 20.0) if an else None,
                     gross=(an.get("entrance_error_m", 0.0) > 6e-3 or an.get("axis_error_deg", 0.0) > 30.0) if an else None,rec=r, ate=t, chamfer=s.get("chamfer_m"), c05=c05, plug_ok=ok, vol=ep.get("volume_mm3"), canal=ep.get("canal_length_mm"),
                     wall=ep.get("min_wall_thickness_mm"), undercut=m.get("max_undercut_depth_mm"),
                     mould_pieces=((m.get("checks_a") or {}).get("components"), (m.get("checks_b") or {}).get("components")) if m else None, cav=m.get("cavity_volume_error"), total=d.get("total_seconds"), warn=len(d.get("warnings", []))))
def q(key, f=1.0):
    v = [r[key]*f for r in rows if r[key] is not None]
    if not v: return "-"
    v.sort()
    return f"min {v[0]:.3f} med {st.median(v):.3f} max {v[-1]:.3f} (n={len(v)})"
print(len(rows), "results;", sum(1 for r in rows if r["plug_ok"]), "plugs pass every check;",
      sum(1 for r in rows if r["in_canal"]), "in the canal (entrance <= 3 mm, axis <= 20 deg),",
      sum(1 for r in rows if r["gross"]), "far off (> 6 mm or > 30 deg),",
      sum(1 for r in rows if r["in_canal"] is None), "without an anatomy check")
moulds = [r for r in rows if r["mould_pieces"]]
if moulds:
    print(len(moulds), "moulds;", sum(1 for r in moulds if r["mould_pieces"] != (1, 1)), "with a half in more than one piece")
cal_rows = [r for r in rows if r["he_m"] is not None or r["imu_dt"] is not None]
if cal_rows:
    he = [r for r in cal_rows if r["he_m"] is not None]
    print(len(cal_rows), "with a calibration to check against the truth;",
          sum(1 for r in he if r["he_deg"] <= 0.2 and r["he_m"] <= 5e-4), "of", len(he), "hand-eyes within 0.2 deg and 0.5 mm;",
          sum(1 for r in cal_rows if r["cam_imu_deg"] is not None and r["cam_imu_deg"] <= 0.2), "of", sum(1 for r in cal_rows if r["cam_imu_deg"] is not None), "camera-IMU rotations within 0.2 deg;",
          sum(1 for r in cal_rows if r["imu_dt"] is not None and r["imu_dt"] <= 2e-3), "of", sum(1 for r in cal_rows if r["imu_dt"] is not None), "IMU offsets and",
          sum(1 for r in cal_rows if r["clock_dt"] is not None and r["clock_dt"] <= 2e-3), "of", sum(1 for r in cal_rows if r["clock_dt"] is not None), "arm clocks within 2 ms")
    z = [r for r in cal_rows if r["cam_imu_z"] is not None]
    if z:
        firm = [r for r in z if r["cam_imu_sigma"] <= 0.1]
        print("camera-IMU rotation against its sigma (the graph's marginal, per camera axis):",
              sum(1 for r in z if r["cam_imu_z"] <= 3), "of", len(z), "within 3 sigma;",
              len(firm), "with every sigma <= 0.1 deg, of which", sum(1 for r in firm if r["cam_imu_deg"] <= 0.2), "within 0.2 deg")
for k, f in [("he_deg", 1), ("he_m", 1e3), ("cam_imu_deg", 1), ("cam_imu_sigma", 1), ("cam_imu_z", 1), ("imu_dt", 1e3), ("clock_dt", 1e3), ("ate", 1e3), ("chamfer", 1e3), ("c05", 100), ("vol", 1), ("canal", 1), ("wall", 1), ("entr", 1e3), ("entr_depth", 1e3), ("axis", 1), ("undercut", 1), ("cav", 100), ("total", 1)]:
    print(f"{k:9s}", q(k, f))
for kind in ["_R", "_R_F", "_H", "_H_F"]:
    sel = [r for r in rows if r["rec"].endswith(kind) and (kind.endswith("_F") or not r["rec"].endswith("_F"))]
    if sel:
        a = [r["ate"]*1e3 for r in sel if r["ate"] is not None]; c = [r["chamfer"]*1e3 for r in sel if r["chamfer"] is not None]
        if not a or not c:
            continue
        print(f"{kind:5s} n={len(sel)} ATE mean {st.mean(a):.3f} max {max(a):.3f}  Chamfer mean {st.mean(c):.3f} max {max(c):.3f}")
if "-v" in sys.argv:
    for r in rows: print(r)
