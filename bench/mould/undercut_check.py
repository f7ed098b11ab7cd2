"""Independent check of `fit2ear mould`'s draw direction: is there a draw
direction that leaves a shallower undercut than the one the mould reports?

For each plug (an `earplug.stl` whose `mould_report.json` is in MOULD_DIR),
casts columns along N directions of a Fibonacci hemisphere with Open3D's
ray casting (not our code), counts the plug intervals each column crosses
(gaps under 0.1 mm along the column or across it merged, as the mould
does), and measures the undercut
depth as the mould defines it: the largest lateral distance from a column
crossing the plug more than once to the nearest column crossing it once.
The vent bore is filled by the mould's core pins, so plugs should be built
without a vent (`fit2ear earplug ... --vent-mm 0`) for a like-for-like count.

Usage: bench/.venv/bin/python bench/mould/undercut_check.py PLUG_STL MOULD_DIR [N]
Prints the mould's figure, the same measure along the mould's direction,
and the best over the N directions (coarse 0.5 mm columns, the best 8
re-measured on 0.3 mm columns)."""
import json, sys
import numpy as np
import open3d as o3d
from scipy.spatial import cKDTree

MIN_GAP_MM = 0.1


def basis(d):
    a = np.array([1.0, 0, 0]) if abs(d[0]) < 0.9 else np.array([0, 1.0, 0])
    e1 = np.cross(d, a)
    e1 /= np.linalg.norm(e1)
    return e1, np.cross(d, e1)


def undercut(scene, vertices, draw, spacing):
    e1, e2 = basis(draw)
    rot = np.stack([e1, e2, draw])
    local = vertices @ rot.T
    lo, hi = local.min(0), local.max(0)
    xs = np.arange(lo[0] - 2 * spacing, hi[0] + 2 * spacing, spacing) + 0.137 * spacing
    ys = np.arange(lo[1] - 2 * spacing, hi[1] + 2 * spacing, spacing) + 0.137 * spacing
    gx, gy = np.meshgrid(xs, ys)
    origins = np.stack([gx.ravel(), gy.ravel(), np.full(gx.size, lo[2] - 1.0)], 1) @ rot
    rays = np.concatenate([origins, np.tile(draw, (len(origins), 1))], 1).astype(np.float32)
    hits = scene.list_intersections(o3d.core.Tensor(rays))
    splits, t = hits["ray_splits"].numpy(), hits["t_hit"].numpy()
    # Gaps between plug intervals along each column: (column, gap middle, length).
    gap_col, gap_mid, gap_len, crossed = [], [], [], np.zeros(len(origins), bool)
    for k in range(len(origins)):
        tt = np.sort(t[splits[k]:splits[k + 1]])
        if len(tt) < 2:
            continue
        crossed[k] = True
        for g0, g1 in zip(tt[1:-1:2], tt[2::2]):
            gap_col.append(k)
            gap_mid.append(origins[k] + draw * 0.5 * (g0 + g1))
            gap_len.append(g1 - g0)
    intervals = crossed.astype(int)
    if gap_col:
        # A gap is mould material only if it is thicker than MIN_GAP_MM across,
        # not only along the column: its middle is farther than half that from
        # the plug (a column grazing a rippled wall leaves long thin gaps).
        mids = o3d.core.Tensor(np.array(gap_mid, np.float32))
        clear = scene.compute_distance(mids).numpy() > 0.5 * MIN_GAP_MM
        real = clear & (np.array(gap_len) > MIN_GAP_MM)
        np.add.at(intervals, np.array(gap_col)[real], 1)
    cols = np.stack([gx.ravel(), gy.ravel()], 1)
    trapped, free = intervals > 1, intervals == 1
    if not trapped.any():
        return 0.0, 0.0
    d, _ = cKDTree(cols[free]).query(cols[trapped])
    return max(d.max() - 0.5 * spacing, 0.0), trapped.sum() * spacing * spacing


def main():
    plug_path, mould_dir = sys.argv[1], sys.argv[2]
    n = int(sys.argv[3]) if len(sys.argv) > 3 else 300
    report = json.load(open(f"{mould_dir}/mould_report.json"))
    mesh = o3d.io.read_triangle_mesh(plug_path)  # millimetres
    vertices = np.asarray(mesh.vertices)
    scene = o3d.t.geometry.RaycastingScene()
    scene.add_triangles(o3d.t.geometry.TriangleMesh.from_legacy(mesh))
    draw = np.array(report["draw_direction"], float)
    ours = undercut(scene, vertices, draw / np.linalg.norm(draw), 0.3)
    golden = np.pi * (3 - 5 ** 0.5)
    dirs = []
    for i in range(n):
        z = 1 - (i + 0.5) / n
        r = (1 - z * z) ** 0.5
        dirs.append(np.array([r * np.cos(golden * i), r * np.sin(golden * i), z]))
    coarse = sorted(((undercut(scene, vertices, d, 0.5), d) for d in dirs), key=lambda x: x[0])
    fine = sorted(((undercut(scene, vertices, d, 0.3), d) for _, d in coarse[:8]), key=lambda x: x[0])
    (best_depth, best_area), best_dir = fine[0]
    print(
        f"{plug_path}: mould reports {report['max_undercut_depth_mm']:.2f} mm ({report['undercut_area_mm2']:.1f} mm2); "
        f"Open3D along it {ours[0]:.2f} mm ({ours[1]:.1f} mm2); best of {n} directions {best_depth:.2f} mm "
        f"({best_area:.1f} mm2) along {np.round(best_dir, 3).tolist()}"
    )


if __name__ == "__main__":
    main()
