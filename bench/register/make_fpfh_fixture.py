#!/usr/bin/env python3
"""Writes Open3D 0.20's FPFH of a small cloud as a fixture for f2e_register's tests.

Run once (needs open3d, e.g. the bench venv):
    bench/.venv/bin/python bench/register/make_fpfh_fixture.py
Output: crates/algo/register/tests/fixtures/fpfh_open3d.json with the points,
the normals (estimated by Open3D, oriented towards the origin), the search
parameters and Open3D's 33 x N features, so `cargo test` needs no Python.
"""
import json
import pathlib

import numpy as np
import open3d as o3d

ROOT = pathlib.Path(__file__).resolve().parents[2]
OUT = ROOT / "crates/algo/register/tests/fixtures/fpfh_open3d.json"

RADIUS_M = 0.005
MAX_NN = 100
NORMAL_RADIUS_M = 0.003
NORMAL_MAX_NN = 30


def main():
    rng = np.random.default_rng(7)
    n = 400
    xy = rng.uniform(-0.01, 0.01, size=(n, 2))
    z = 0.2 - 0.004 * np.exp(-(xy[:, 0] ** 2 + xy[:, 1] ** 2) / (2 * 0.004 ** 2)) \
        + 0.002 * np.sin(300 * xy[:, 0]) * np.cos(200 * xy[:, 1])
    pts = np.column_stack([xy, z])
    pcd = o3d.geometry.PointCloud(o3d.utility.Vector3dVector(pts))
    pcd.estimate_normals(o3d.geometry.KDTreeSearchParamHybrid(radius=NORMAL_RADIUS_M, max_nn=NORMAL_MAX_NN))
    pcd.orient_normals_towards_camera_location(np.zeros(3))
    fpfh = o3d.pipelines.registration.compute_fpfh_feature(
        pcd, o3d.geometry.KDTreeSearchParamHybrid(radius=RADIUS_M, max_nn=MAX_NN))
    data = {
        "open3d_version": o3d.__version__,
        "radius_m": RADIUS_M,
        "max_nn": MAX_NN,
        "points": np.asarray(pcd.points).tolist(),
        "normals": np.asarray(pcd.normals).tolist(),
        "fpfh": np.asarray(fpfh.data).T.tolist(),
    }
    OUT.parent.mkdir(parents=True, exist_ok=True)
    tmp = OUT.with_suffix(".tmp")
    tmp.write_text(json.dumps(data))
    tmp.replace(OUT)
    print(f"wrote {OUT} ({n} points, open3d {o3d.__version__})")


if __name__ == "__main__":
    main()
