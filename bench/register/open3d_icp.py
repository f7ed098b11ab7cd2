#!/usr/bin/env python3
"""Open3D 0.20's point-to-plane ICP alone on the pairs `register_eval export`
wrote, from our RANSAC results (`global_target_from_source` in ours.json),
with the bench parameters: the Open3D side of `register_eval icp DIR`.

    bench/.venv/bin/python bench/register/open3d_icp.py DIR [--repeat 5]

Per pair the fastest of N `registration_icp` calls (which builds its own
target kd-tree), the iterations it ran (the smallest `max_iteration` that
gives the same transformation) and the accuracy.
"""
import json
import pathlib
import sys
import time

import numpy as np
import open3d as o3d

# The cloud loader and the error measure are open3d_bench.py's (same folder).
from open3d_bench import err, load, reg


def main():
    d = pathlib.Path(sys.argv[1])
    repeat = int(sys.argv[sys.argv.index("--repeat") + 1]) if "--repeat" in sys.argv else 5
    ours = json.loads((d / "ours.json").read_text())
    p = ours["params"]
    cache = {}
    total, iters, ok, rot, tra = 0.0, 0, 0, [], []
    for pair in ours["pairs"]:
        s, t = pair["source"], pair["target"]
        src = cache.setdefault(s, load(d, s))
        tgt = cache.setdefault(t, load(d, t))
        guess = np.array(pair["global_target_from_source"])
        truth = np.array(pair["truth"])

        def icp(max_iteration):
            return reg.registration_icp(
                src, tgt, p["icp_max_correspondence_distance_m"], guess,
                reg.TransformationEstimationPointToPlane(),
                reg.ICPConvergenceCriteria(relative_fitness=p["icp_relative_fitness"],
                                           relative_rmse=p["icp_relative_rmse"],
                                           max_iteration=max_iteration))

        best = float("inf")
        for _ in range(repeat):
            t0 = time.perf_counter()
            r = icp(p["icp_max_iterations"])
            best = min(best, time.perf_counter() - t0)
        total += best
        n_it = next(k for k in range(p["icp_max_iterations"] + 1)
                    if np.allclose(icp(k).transformation, r.transformation, rtol=0, atol=1e-9))
        iters += n_it
        rd, rm = err(r.transformation, truth)
        ok += rd < 1.0 and rm < 2.0
        rot.append(rd)
        tra.append(rm)
    n = len(ours["pairs"])
    print(f"{n} pairs (Open3D {o3d.__version__}): icp incl. its kd-tree {total / n * 1e3:.2f} ms/pair, "
          f"{iters / n:.2f} iterations/pair, success {ok}/{n}, median {np.median(rot):.4f} deg "
          f"{np.median(tra):.4f} mm, p99 {np.percentile(rot, 99):.4f} deg {np.percentile(tra, 99):.4f} mm")


if __name__ == "__main__":
    main()
