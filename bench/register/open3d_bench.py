#!/usr/bin/env python3
"""Open3D 0.20 on the clouds `register_eval export` wrote, with the same
parameters, side by side with our timings from ours.json.

    bench/.venv/bin/python bench/register/open3d_bench.py DIR

Per pair: FPFH of both clouds, RANSAC on feature matching (mutual filter,
edge-length + distance checkers, same iterations/confidence), point-to-plane
ICP from the RANSAC result. Prints one markdown table. Each side's stages
build their own indices (Open3D's FPFH, RANSAC and ICP each build a k-d
tree; ours build a grid, or a k-d tree where the cloud does not suit one).
Our ICP result carries the 6x6 information matrix a pose-graph edge needs;
Open3D's `registration_icp` does not, so the table also times Open3D's ICP
followed by `get_information_matrix_from_point_clouds` (what its multiway
registration does per edge) as "ICP + information matrix". Generalized
ICP from the same RANSAC result: Open3D's `registration_generalized_icp`
builds its covariances from the normals (eigenvalues (ε, 1, 1), ε = 1e-3)
inside the timed call, as ours does in the pipeline's default
(`gicp_covariance = "normals"`); ours with covariances fitted to 20
neighbours (Segal's) is timed too, with no Open3D counterpart.
"""
import json
import pathlib
import sys
import time

import numpy as np
import open3d as o3d

reg = o3d.pipelines.registration


def load(d, k):
    a = np.loadtxt(d / f"cloud_{k}.xyzn")
    pcd = o3d.geometry.PointCloud(o3d.utility.Vector3dVector(a[:, :3]))
    pcd.normals = o3d.utility.Vector3dVector(a[:, 3:])
    return pcd


def err(T, truth):
    E = np.linalg.inv(truth) @ T
    c = np.clip((np.trace(E[:3, :3]) - 1) / 2, -1, 1)
    return np.degrees(np.arccos(c)), np.linalg.norm(E[:3, 3]) * 1e3


def stats(rows, key):
    v = np.array([r[key] for r in rows])
    return np.median(v), np.percentile(v, 99)


def main():
    d = pathlib.Path(sys.argv[1])
    ours = json.loads((d / "ours.json").read_text())
    p = ours["params"]
    o3d.utility.random.seed(0)
    cache = {}
    o3d_rows = []
    for pair in ours["pairs"]:
        s, t = pair["source"], pair["target"]
        src = cache.setdefault(s, load(d, s))
        tgt = cache.setdefault(t, load(d, t))
        truth = np.array(pair["truth"])
        # Same timing as ours: with params["repeat"] = N, each stage's time is
        # the fastest of N runs; accuracy is that of the first run.
        times = [float("inf")] * 5
        first = None
        eps = p.get("gicp_epsilon", 1e-3)
        criteria = reg.ICPConvergenceCriteria(relative_fitness=p.get("icp_relative_fitness", 1e-6),
                                              relative_rmse=p.get("icp_relative_rmse", 1e-6),
                                              max_iteration=p["icp_max_iterations"])
        for _ in range(p.get("repeat", 1)):
            t0 = time.perf_counter()
            param = o3d.geometry.KDTreeSearchParamHybrid(radius=p["fpfh_radius_m"], max_nn=p["fpfh_max_nn"])
            fs = reg.compute_fpfh_feature(src, param)
            ft = reg.compute_fpfh_feature(tgt, param)
            t1 = time.perf_counter()
            dist = p["ransac_max_correspondence_distance_m"]
            checkers = [reg.CorrespondenceCheckerBasedOnEdgeLength(p["edge_length_ratio"]),
                        reg.CorrespondenceCheckerBasedOnDistance(p["distance_check_m"])]
            g = reg.registration_ransac_based_on_feature_matching(
                src, tgt, fs, ft, p["mutual_filter"], dist,
                reg.TransformationEstimationPointToPoint(False), p["ransac_n"], checkers,
                reg.RANSACConvergenceCriteria(p["ransac_max_iterations"], p["ransac_confidence"]))
            t2 = time.perf_counter()
            icp = reg.registration_icp(
                src, tgt, p["icp_max_correspondence_distance_m"], g.transformation,
                reg.TransformationEstimationPointToPlane(),
                reg.ICPConvergenceCriteria(relative_fitness=p.get("icp_relative_fitness", 1e-6),
                                           relative_rmse=p.get("icp_relative_rmse", 1e-6),
                                           max_iteration=p["icp_max_iterations"]))
            t3 = time.perf_counter()
            reg.get_information_matrix_from_point_clouds(
                src, tgt, p["icp_max_correspondence_distance_m"], icp.transformation)
            t4 = time.perf_counter()
            # Generalized ICP: with no covariances given, Open3D builds them
            # from the normals, inside this call.
            gicp = reg.registration_generalized_icp(
                src, tgt, p["icp_max_correspondence_distance_m"], g.transformation,
                reg.TransformationEstimationForGeneralizedICP(eps), criteria)
            t5 = time.perf_counter()
            times = [min(a, b) for a, b in zip(times, [t1 - t0, t2 - t1, t3 - t2, t4 - t2, t5 - t4])]
            first = first or (g, icp, gicp)
        g, icp, gicp = first
        gd, gm = err(g.transformation, truth)
        rd, rm = err(icp.transformation, truth)
        grd, grm = err(gicp.transformation, truth)
        o3d_rows.append({"fpfh_s": times[0], "ransac_s": times[1], "icp_s": times[2], "icp_info_s": times[3],
                         "gicp_normals_s": times[4],
                         "global_rot_deg": gd, "global_trans_mm": gm, "rot_deg": rd, "trans_mm": rm,
                         "gicp_normals_rot_deg": grd, "gicp_normals_trans_mm": grm})
    # Rounds: run.sh alternates ours (`register_eval time`) and this script;
    # each side keeps, per pair and stage, its fastest time over the rounds.
    saved = d / "open3d.json"
    rounds = 1
    if saved.exists():
        before = json.loads(saved.read_text())
        rounds = before["rounds"] + 1
        for row, old in zip(o3d_rows, before["rows"]):
            for key in ("fpfh_s", "ransac_s", "icp_s", "icp_info_s", "gicp_normals_s"):
                if key not in old:
                    continue
                row[key] = min(row[key], old[key])
    saved.write_text(json.dumps({"rounds": rounds, "rows": o3d_rows}))
    ours_rows = [q["ours"] for q in ours["pairs"]]
    n = len(ours_rows)

    def success(rows, prefix=""):
        return sum(1 for r in rows
                   if r[prefix + "rot_deg"] < 1.0 and r[prefix + "trans_mm"] < 2.0) / max(n, 1)

    print(f"{n} pairs, {len(cache)} clouds, ~{np.mean([len(c.points) for c in cache.values()]):.0f} points each, "
          f"our threads: {p['threads']}, open3d {o3d.__version__}, fastest of {p.get('repeat', 1)} run(s) per stage "
          f"in each of {rounds} round(s) per side, alternating")
    print("| stage | ours ms/pair | Open3D ms/pair | speed-up |")
    print("| --- | --- | --- | --- |")
    for key, name in [("fpfh_s", "FPFH (2 clouds)"), ("ransac_s", "matching + RANSAC"), ("icp_s", "ICP point-to-plane"),
                      ("gicp_normals_s", "GICP (covariances from normals, built inside)"),
                      ("gicp_s", "GICP (covariances of 20 neighbours, ours only)")]:
        if key not in ours_rows[0]:
            continue
        a = np.mean([r[key] for r in ours_rows]) * 1e3
        if key not in o3d_rows[0]:
            print(f"| {name} | {a:.1f} | | |")
            continue
        b = np.mean([r[key] for r in o3d_rows]) * 1e3
        print(f"| {name} | {a:.1f} | {b:.1f} | {b / a:.2f}x |")
    # Ours: the ICP time already includes the information matrix.
    a = np.mean([r["icp_s"] for r in ours_rows]) * 1e3
    b = np.mean([r["icp_info_s"] for r in o3d_rows]) * 1e3
    print(f"| ICP + information matrix (an edge) | {a:.1f} | {b:.1f} | {b / a:.2f}x |")
    a = np.mean([r["fpfh_s"] + r["ransac_s"] for r in ours_rows]) * 1e3
    b = np.mean([r["fpfh_s"] + r["ransac_s"] for r in o3d_rows]) * 1e3
    print(f"| FPFH + RANSAC | {a:.1f} | {b:.1f} | {b / a:.2f}x |")
    a = np.mean([r["fpfh_s"] + r["ransac_s"] + r["icp_s"] for r in ours_rows]) * 1e3
    b = np.mean([r["fpfh_s"] + r["ransac_s"] + r["icp_s"] for r in o3d_rows]) * 1e3
    print(f"| all three | {a:.1f} | {b:.1f} | {b / a:.2f}x |")
    print()
    print("| | success (<1 deg, <2 mm) | global median deg / mm | final median deg / mm | final p99 deg / mm |")
    print("| --- | --- | --- | --- | --- |")
    for name, rows in [("ours", ours_rows), ("Open3D", o3d_rows)]:
        gd, _ = stats(rows, "global_rot_deg")
        gm, _ = stats(rows, "global_trans_mm")
        md, pd = stats(rows, "rot_deg")
        mm, pm = stats(rows, "trans_mm")
        print(f"| {name} | {100 * success(rows):.1f} % | {gd:.3f} / {gm:.3f} | {md:.4f} / {mm:.4f} | {pd:.4f} / {pm:.4f} |")
    for prefix, what in [("gicp_normals_", "GICP, normals"), ("gicp_", "GICP, 20 neighbours")]:
        if prefix + "rot_deg" not in ours_rows[0]:
            continue
        for name, rows in [("ours", ours_rows), ("Open3D", o3d_rows)]:
            if prefix + "rot_deg" not in rows[0]:
                continue
            md, pd = stats(rows, prefix + "rot_deg")
            mm, pm = stats(rows, prefix + "trans_mm")
            print(f"| {name}, {what} | {100 * success(rows, prefix):.1f} % | | {md:.4f} / {mm:.4f} | {pd:.4f} / {pm:.4f} |")


if __name__ == "__main__":
    main()
