"""Summarises the `mould_report.json` files under OUT/*/mould/ (as
`bench/mould/remould.sh` writes them): halves in more than one piece,
watertight pairs, cavity-vs-plug volume error, undercut depth and area.
Usage: python3 bench/mould/mould_stats.py OUT"""
import glob, json, statistics as st, sys

rows = []
for f in sorted(glob.glob(sys.argv[1] + "/*/mould/mould_report.json")):
    m = json.load(open(f))
    a, b = m["checks_a"], m["checks_b"]
    rows.append(dict(rec=f.split("/")[-3], pieces=(a["components"], b["components"]),
                     solid=a["watertight"] and b["watertight"] and a["edge_manifold"] and b["edge_manifold"],
                     cav=m["cavity_volume_error"] * 100, depth=m["max_undercut_depth_mm"], area=m["undercut_area_mm2"]))
if not rows:
    sys.exit("no mould_report.json under " + sys.argv[1])
print(len(rows), "moulds;", sum(1 for r in rows if r["pieces"] != (1, 1)), "with a half in more than one piece;",
      sum(1 for r in rows if r["solid"]), "with both halves watertight and manifold")
for k, name in [("cav", "cavity error %"), ("depth", "undercut mm"), ("area", "undercut mm2")]:
    v = sorted(r[k] for r in rows)
    print(f"{name:15s} min {v[0]:.3f} med {st.median(v):.3f} max {v[-1]:.3f}")
print("cavity error over 1 %:", [(r["rec"], round(r["cav"], 2)) for r in rows if r["cav"] > 1])
worst = max(rows, key=lambda r: r["depth"])
print(f"deepest undercut {worst['depth']:.2f} mm on {worst['rec']}; within 0.2 mm: {sum(1 for r in rows if r['depth'] <= 0.2)}")
