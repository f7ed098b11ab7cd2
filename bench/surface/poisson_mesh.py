#!/usr/bin/env python3
"""Screened Poisson (Kazhdan & Hoppe 2013, Open3D 0.20's PoissonRecon) on the
frames of a fit2ear recording at given camera poses, for the TSDF-vs-Poisson
comparison of `bench/surface/poisson_vs_tsdf.sh`.

    poisson_mesh.py RECORDING TRAJECTORY.tum --center X Y Z --out mesh.ply
        [--radius 0.045] [--voxel 0.0003] [--depth 10] [--trim 0.05]

Every frame's depth is back-projected (Apple's corner-origin intrinsics,
scaled to the depth size), cropped to the ball around --center, voxel
downsampled and given normals oriented towards its camera; the frames are
merged, downsampled again, and meshed by screened Poisson at --depth.
Vertices whose Poisson density is in the lowest --trim share are removed
(Open3D's documented way to drop the surface Poisson invents where no point
was). Prints one JSON line (points, vertices, seconds).
"""
import argparse
import json
import os
import sys
import time

import numpy as np
import open3d as o3d
from scipy.spatial.transform import Rotation

sys.path.insert(0, os.path.join(os.path.dirname(__file__), "..", "reconstruct"))
from open3d_pipeline import load  # noqa: E402  (the shared recording loader)


def read_tum(path):
    poses = []
    for line in open(path):
        if not line.strip() or line.startswith("#"):
            continue
        v = [float(x) for x in line.split()]
        T = np.eye(4)
        T[:3, :3] = Rotation.from_quat(v[4:8]).as_matrix()
        T[:3, 3] = v[1:4]
        poses.append((v[0], T))
    return poses


def main():
    ap = argparse.ArgumentParser()
    ap.add_argument("recording")
    ap.add_argument("trajectory")
    ap.add_argument("--center", type=float, nargs=3, required=True)
    ap.add_argument("--out", required=True)
    ap.add_argument("--radius", type=float, default=0.045)
    ap.add_argument("--voxel", type=float, default=0.0003)
    ap.add_argument("--depth", type=int, default=10)
    ap.add_argument("--trim", type=float, default=0.05)
    ap.add_argument("--max-depth", type=float, default=0.6)
    a = ap.parse_args()
    o3d.utility.set_verbosity_level(o3d.utility.VerbosityLevel.Error)
    t0 = time.time()
    frames = load(a.recording)
    poses = read_tum(a.trajectory)
    stamps = np.array([p[0] for p in poses])
    center = np.array(a.center)
    merged = o3d.geometry.PointCloud()
    for t, n, path, K in frames:
        k = int(np.argmin(np.abs(stamps - t * 1e-9)))
        if abs(stamps[k] - t * 1e-9) > 1e-3:
            continue  # a frame the trajectory does not have
        world_from_camera = poses[k][1]
        img = np.asarray(o3d.io.read_image(os.path.join(a.recording, f"image_{n}.jpeg")))
        h, w = img.shape[0], img.shape[1]
        d = np.fromfile(path, dtype="<f4")
        dw = int(round((d.size * w / h) ** 0.5))
        dh = d.size // dw
        d = np.nan_to_num(d.reshape(dh, dw), nan=0.0, posinf=0.0, neginf=0.0).astype(np.float32)
        Kd = K.copy()
        Kd[0] *= dw / w
        Kd[1] *= dh / h
        ic = o3d.camera.PinholeCameraIntrinsic(dw, dh, Kd[0, 0], Kd[1, 1], Kd[0, 2] - 0.5, Kd[1, 2] - 0.5)
        pc = o3d.geometry.PointCloud.create_from_depth_image(
            o3d.geometry.Image(d), ic, depth_scale=1.0, depth_trunc=a.max_depth)
        pc.transform(world_from_camera)
        pts = np.asarray(pc.points)
        keep = np.nonzero(np.linalg.norm(pts - center, axis=1) < a.radius)[0]
        pc = pc.select_by_index(keep).voxel_down_sample(a.voxel)
        if len(pc.points) < 10:
            continue
        pc.estimate_normals(o3d.geometry.KDTreeSearchParamHybrid(radius=6 * a.voxel, max_nn=30))
        pc.orient_normals_towards_camera_location(world_from_camera[:3, 3])
        merged += pc
    merged = merged.voxel_down_sample(a.voxel)
    mesh, density = o3d.geometry.TriangleMesh.create_from_point_cloud_poisson(merged, depth=a.depth)
    density = np.asarray(density)
    mesh.remove_vertices_by_mask(density < np.quantile(density, a.trim))
    # Poisson closes the surface far outside the data; keep the ball.
    v = np.asarray(mesh.vertices)
    mesh.remove_vertices_by_mask(np.linalg.norm(v - center, axis=1) > a.radius)
    mesh.remove_unreferenced_vertices()
    o3d.io.write_triangle_mesh(a.out, mesh)
    print(json.dumps({"points": len(merged.points), "vertices": len(mesh.vertices),
                      "triangles": len(mesh.triangles), "seconds": round(time.time() - t0, 2)}))


if __name__ == "__main__":
    main()
