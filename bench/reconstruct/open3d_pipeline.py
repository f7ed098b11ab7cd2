#!/usr/bin/env python3
"""Reference pipeline in stock Open3D 0.20, for the side-by-side benchmark.

Reads a canonical fit2ear recording (FORMAT.md), then:
point-to-plane ICP between consecutive frames from the identity, FPFH +
RANSAC first where that fails (odometry),
loop edges (ICP from the odometry guess) between all pairs inside groups of
G frames, Open3D's LM pose-graph optimisation, and a VoxelBlockGrid TSDF.
Writes trajectory.tum (world_from_camera, seconds) and mesh.ply into --out.
Prints one JSON line with wall time and peak RSS.
"""
import argparse, glob, json, os, re, resource, sys, time
import numpy as np
import open3d as o3d
from scipy.spatial.transform import Rotation  # installed with open3d

def load(rec):
    frames = []
    for p in glob.glob(os.path.join(rec, "depth_*.data")):
        n = re.search(r"depth_(\d+)\.data$", p).group(1)
        t = np.fromfile(os.path.join(rec, f"time_{n}.data"), dtype="<i8")[0]
        K = np.fromfile(os.path.join(rec, f"intrinsic_{n}.data"), dtype="<f4").reshape(3, 3).T  # column-major on disk
        frames.append((t, n, p, K))
    frames.sort()
    return frames

def main():
    ap = argparse.ArgumentParser()
    ap.add_argument("recording"); ap.add_argument("--out", required=True)
    ap.add_argument("--voxel", type=float, default=0.001); ap.add_argument("--group", type=int, default=6)
    ap.add_argument("--tsdf-voxel", type=float, default=0.00075); ap.add_argument("--max-depth", type=float, default=0.5)
    a = ap.parse_args()
    o3d.utility.set_verbosity_level(o3d.utility.VerbosityLevel.Error)
    t0 = time.time()
    frames = load(a.recording)
    clouds, depths, intr = [], [], []
    for t, n, p, K in frames:
        img = o3d.io.read_image(os.path.join(a.recording, f"image_{n}.jpeg"))
        w, h = np.asarray(img).shape[1], np.asarray(img).shape[0]
        d = np.fromfile(p, dtype="<f4")
        dw = int(round((d.size * w / h) ** 0.5)); dh = d.size // dw
        d = d.reshape(dh, dw); d = np.nan_to_num(d, nan=0.0, posinf=0.0, neginf=0.0).astype(np.float32)
        Kd = K.copy(); Kd[0] *= dw / w; Kd[1] *= dh / h
        # fit2ear uses Apple's corner-origin pixels; Open3D pixel centres are integers.
        ic = o3d.camera.PinholeCameraIntrinsic(dw, dh, Kd[0, 0], Kd[1, 1], Kd[0, 2] - 0.5, Kd[1, 2] - 0.5)
        dimg = o3d.geometry.Image(d)
        pc = o3d.geometry.PointCloud.create_from_depth_image(dimg, ic, depth_scale=1.0, depth_trunc=a.max_depth)
        pc = pc.voxel_down_sample(a.voxel)
        pc.estimate_normals(o3d.geometry.KDTreeSearchParamHybrid(radius=3 * a.voxel, max_nn=30))
        pc.orient_normals_towards_camera_location(np.zeros(3))
        clouds.append(pc); depths.append(dimg); intr.append(ic)
    reg = o3d.pipelines.registration
    def fpfh(pc):
        return reg.compute_fpfh_feature(pc, o3d.geometry.KDTreeSearchParamHybrid(radius=5 * a.voxel, max_nn=100))
    feats = [fpfh(pc) for pc in clouds]
    def pair(i, j, init=None):
        if init is None:
            # Consecutive frames move a few millimetres: ICP from the identity
            # first (as fit2ear does), FPFH + RANSAC only when that fails.
            icp0 = reg.registration_icp(clouds[i], clouds[j], 2 * a.voxel, np.eye(4),
                                        reg.TransformationEstimationPointToPlane(),
                                        reg.ICPConvergenceCriteria(max_iteration=30))
            if icp0.fitness >= 0.6:
                init = icp0.transformation
        if init is None:
            r = reg.registration_ransac_based_on_feature_matching(
                clouds[i], clouds[j], feats[i], feats[j], True, 1.5 * a.voxel,
                reg.TransformationEstimationPointToPoint(False), 3,
                [reg.CorrespondenceCheckerBasedOnEdgeLength(0.9), reg.CorrespondenceCheckerBasedOnDistance(1.5 * a.voxel)],
                reg.RANSACConvergenceCriteria(100000, 0.999))
            init = r.transformation
        icp = reg.registration_icp(clouds[i], clouds[j], 1.5 * a.voxel, init, reg.TransformationEstimationPointToPlane(),
                                   reg.ICPConvergenceCriteria(max_iteration=30))
        info = reg.get_information_matrix_from_point_clouds(clouds[i], clouds[j], 1.5 * a.voxel, icp.transformation)
        return icp.transformation, info  # j_from_i
    pg = reg.PoseGraph(); world_from = [np.eye(4)]
    pg.nodes.append(reg.PoseGraphNode(np.eye(4)))
    for i in range(len(clouds) - 1):
        T, info = pair(i, i + 1)
        world_from.append(world_from[-1] @ np.linalg.inv(T))
        pg.nodes.append(reg.PoseGraphNode(world_from[-1]))
        pg.edges.append(reg.PoseGraphEdge(i, i + 1, T, info, uncertain=False))
    for g0 in range(0, len(clouds), a.group):
        idx = list(range(g0, min(g0 + a.group, len(clouds))))
        for x in idx:
            for y in idx:
                if y > x + 1:
                    init = np.linalg.inv(world_from[y]) @ world_from[x]
                    T, info = pair(x, y, init)
                    pg.edges.append(reg.PoseGraphEdge(x, y, T, info, uncertain=True))
    opt = reg.GlobalOptimizationOption(max_correspondence_distance=1.5 * a.voxel, edge_prune_threshold=0.25, reference_node=0)
    reg.global_optimization(pg, reg.GlobalOptimizationLevenbergMarquardt(), reg.GlobalOptimizationConvergenceCriteria(), opt)
    t_reg = time.time() - t0
    dev = o3d.core.Device("CPU:0")
    vbg = o3d.t.geometry.VoxelBlockGrid(attr_names=("tsdf", "weight"), attr_dtypes=(o3d.core.float32, o3d.core.float32),
                                        attr_channels=((1), (1)), voxel_size=a.tsdf_voxel, block_resolution=8, block_count=100000, device=dev)
    for k, node in enumerate(pg.nodes):
        extr = o3d.core.Tensor(np.linalg.inv(node.pose), o3d.core.float64)
        K = o3d.core.Tensor(intr[k].intrinsic_matrix, o3d.core.float64)
        dt = o3d.t.geometry.Image.from_legacy(depths[k])
        blocks = vbg.compute_unique_block_coordinates(dt, K, extr, 1.0, a.max_depth)
        vbg.integrate(blocks, dt, K, extr, 1.0, a.max_depth)
    mesh = vbg.extract_triangle_mesh().to_legacy()
    os.makedirs(a.out, exist_ok=True)
    with open(os.path.join(a.out, "trajectory.tum"), "w") as f:
        for (t, *_), node in zip(frames, pg.nodes):
            T = node.pose
            x, y, z, w = Rotation.from_matrix(T[:3, :3]).as_quat()
            f.write(f"{t * 1e-9:.9f} {T[0,3]:.9f} {T[1,3]:.9f} {T[2,3]:.9f} {x:.9f} {y:.9f} {z:.9f} {w:.9f}\n")
    o3d.io.write_triangle_mesh(os.path.join(a.out, "mesh.ply"), mesh)
    wall = time.time() - t0
    rss_mb = resource.getrusage(resource.RUSAGE_SELF).ru_maxrss / 1024.0
    print(json.dumps({"wall_s": wall, "registration_s": t_reg, "peak_rss_mb": rss_mb, "frames": len(frames), "triangles": len(mesh.triangles)}))

if __name__ == "__main__":
    main()
