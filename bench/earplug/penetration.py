#!/usr/bin/env python3
"""How far an earplug reaches into the true skin of a simulated recording.

    bench/.venv/bin/python bench/earplug/penetration.py \
        REC/groundtruth/surface.ply RESULT/earplug.stl [RESULT/trajectory.tum REC/groundtruth/trajectory.tum]

Each plug vertex (STL, millimetres) gets a signed distance to the true skin
(PLY, metres): along the normal of the nearest truth vertex (area-weighted
face normals, skin to air), negative inside tissue. With the two
trajectories the plug is first moved into the truth's frame by the rigid
Umeyama fit of the estimated camera positions to the true ones (what
`fit2ear eval` does), so a plug from `fit2ear reconstruct` can be checked.
Prints the share of vertices deeper than 0.3/0.5/1/2 mm and the deepest one,
and, for the vertices that touch the skin (within 0.6 mm of it either way),
how deep they sit and the share within 0.1 mm of the fit allowance
(`F2E_FIT_MM`, default 0.2: the plug is meant to reach that far into the
skin); the nearest-vertex sign is approximate where the nearest truth vertex
is far away (it is printed).
"""
import sys, struct, numpy as np
from scipy.spatial import cKDTree

def read_ply(path):
    f = open(path, 'rb'); header = []; 
    while True:
        l = f.readline().decode().strip(); header.append(l)
        if l == 'end_header': break
    fmt = [l for l in header if l.startswith('format')][0].split()[1]
    nv = int([l for l in header if l.startswith('element vertex')][0].split()[2])
    nf = int([l for l in header if l.startswith('element face')][0].split()[2])
    props = []; cur = None
    for l in header:
        if l.startswith('element'): cur = l.split()[1]
        elif l.startswith('property') and cur == 'vertex': props.append(l.split()[1])
    tmap = {'float':'f4','float32':'f4','double':'f8','uchar':'u1','uint8':'u1','int':'i4','uint':'u4'}
    assert fmt.startswith('binary_little'), fmt
    dt = np.dtype([(f'p{i}', '<'+tmap[t]) for i, t in enumerate(props)])
    v = np.frombuffer(f.read(nv * dt.itemsize), dtype=dt)
    V = np.stack([v['p0'], v['p1'], v['p2']], 1).astype(float)
    F = np.frombuffer(f.read(nf * 13), dtype=np.dtype([('n','u1'),('i','<i4',3)]))['i']
    return V, F

def read_stl(path):
    b = open(path, 'rb').read(); n = struct.unpack('<I', b[80:84])[0]
    a = np.frombuffer(b[84:84+n*50], dtype=np.dtype([('n','<f4',3),('v','<f4',(3,3)),('a','<u2')]))
    return a['v'].reshape(-1, 3).astype(float) * 1e-3

def tum(path):
    a = np.loadtxt(path, comments='#'); return {round(t, 4): x[:3] for t, *x in a}
V, F = read_ply(sys.argv[1]); P = read_stl(sys.argv[2])
if len(sys.argv) > 4:  # est.tum gt.tum: move the plug into the truth's frame
    e, g = tum(sys.argv[3]), tum(sys.argv[4]); ks = sorted(set(e) & set(g))
    A = np.array([e[k] for k in ks]); B = np.array([g[k] for k in ks])
    ma, mb = A.mean(0), B.mean(0); H = (A - ma).T @ (B - mb)
    U, S, Wt = np.linalg.svd(H); D = np.eye(3); D[2, 2] = np.sign(np.linalg.det(Wt.T @ U.T))
    R = Wt.T @ D @ U.T; t = mb - R @ ma
    print(f"aligned on {len(ks)} poses, residual rms {np.sqrt(np.mean(np.sum((A @ R.T + t - B)**2, 1)))*1e3:.3f} mm")
    P = P @ R.T + t
P = np.unique(P.round(9), axis=0)
fn = np.cross(V[F[:,1]] - V[F[:,0]], V[F[:,2]] - V[F[:,0]])
vn = np.zeros_like(V)
for k in range(3): np.add.at(vn, F[:,k], fn)
vn /= np.linalg.norm(vn, axis=1, keepdims=True) + 1e-30
d, i = cKDTree(V).query(P)
sd = np.einsum('ij,ij->i', P - V[i], vn[i])
for t in (0.3, 0.5, 1.0, 2.0):
    print(f"plug vertices deeper than {t} mm in tissue: {100*np.mean(sd < -t*1e-3):.2f} %")
print(f"deepest {-sd.min()*1e3:.3f} mm at {P[sd.argmin()]*1e3} mm (nearest truth vertex {d[sd.argmin()]*1e3:.3f} mm away)")
import os
fit = float(os.environ.get("F2E_FIT_MM", "0.2")) * 1e-3
touch = np.abs(sd) < 0.6e-3
depth = -sd[touch]
if touch.any():
    q = np.percentile(depth, [5, 50, 95]) * 1e3
    ok = np.mean(np.abs(depth - fit) <= 1e-4)
    print(f"touching the skin: {100*np.mean(touch):.1f} % of plug vertices; depth p5/p50/p95 "
          f"{q[0]:.3f}/{q[1]:.3f}/{q[2]:.3f} mm; within 0.1 mm of the {fit*1e3:.1f} mm allowance: {100*ok:.1f} %")
