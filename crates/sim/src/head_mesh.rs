//! Triangulates the parametric head and ear of [`EarGeometry`] (and the
//! optional feature card) into one mesh in the ear frame: a polar grid on the
//! head ellipsoid centred on the ear (fine near the ear, coarse elsewhere)
//! carrying the relief, plus the helix and canal tubes, each trimmed where it
//! lies inside the other so that only the visible skin remains.

use crate::ear_shape::{EarGeometry, smoothstep};
use f2e_geom::Vec3;

/// Radius around the ear origin meshed at the fine edge length, m.
const FINE_RADIUS_M: f64 = 0.042;
/// Radius beyond which the coarse head edge length applies, m.
const COARSE_RADIUS_M: f64 = 0.085;

/// Material of a triangle.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Material {
    /// Skin of the head and ear.
    Skin,
    /// The printed feature card.
    Card,
}

/// A triangle soup under construction: vertices, triangles, materials.
#[derive(Clone, Debug, Default)]
pub struct MeshParts {
    /// Vertex positions (ear frame).
    pub vertices: Vec<Vec3>,
    /// Counter-clockwise (outward) triangles.
    pub triangles: Vec<[u32; 3]>,
    /// Material per triangle.
    pub materials: Vec<Material>,
}

impl MeshParts {
    fn append(&mut self, mut other: MeshParts) {
        let off = self.vertices.len() as u32;
        self.vertices.append(&mut other.vertices);
        self.triangles
            .extend(other.triangles.iter().map(|t| t.map(|i| i + off)));
        self.materials.append(&mut other.materials);
    }

    fn retain_triangles(&mut self, keep: impl Fn(&[Vec3; 3]) -> bool) {
        let mut tris = Vec::with_capacity(self.triangles.len());
        let mut mats = Vec::with_capacity(self.materials.len());
        for (t, m) in self.triangles.iter().zip(&self.materials) {
            let p = t.map(|i| self.vertices[i as usize]);
            if keep(&p) {
                tris.push(*t);
                mats.push(*m);
            }
        }
        self.triangles = tris;
        self.materials = mats;
    }

    /// Drops vertices no triangle uses.
    pub fn compact(&mut self) {
        let mut map = vec![u32::MAX; self.vertices.len()];
        let mut verts = Vec::new();
        for t in &mut self.triangles {
            for i in t.iter_mut() {
                let m = &mut map[*i as usize];
                if *m == u32::MAX {
                    *m = verts.len() as u32;
                    verts.push(self.vertices[*i as usize]);
                }
                *i = *m;
            }
        }
        self.vertices = verts;
    }
}

/// Grid of `rings x cols` vertices closed around the columns; `pole_start` /
/// `pole_end` add a fan to a single vertex before the first / after the last
/// ring. `flip` reverses the winding.
fn grid_triangles(rings: usize, cols: usize, flip: bool, tris: &mut Vec<[u32; 3]>) {
    let idx = |r: usize, c: usize| (r * cols + c % cols) as u32;
    for r in 0..rings.saturating_sub(1) {
        for c in 0..cols {
            let (a, b, cc, d) = (idx(r, c), idx(r, c + 1), idx(r + 1, c + 1), idx(r + 1, c));
            if flip {
                tris.push([a, cc, b]);
                tris.push([a, d, cc]);
            } else {
                tris.push([a, b, cc]);
                tris.push([a, cc, d]);
            }
        }
    }
}

fn orient_outward(parts: &mut MeshParts, start_tri: usize, inside_point: impl Fn(&Vec3) -> Vec3) {
    // Flip the whole block if its first triangles face the wrong way.
    let mut score = 0.0;
    for t in parts.triangles[start_tri..].iter().take(2000) {
        let [a, b, c] = t.map(|i| parts.vertices[i as usize]);
        let n = (b - a).cross(&(c - a));
        let centroid = (a + b + c) / 3.0;
        score += n.dot(&(centroid - inside_point(&centroid)));
    }
    if score < 0.0 {
        for t in &mut parts.triangles[start_tri..] {
            t.swap(1, 2);
        }
    }
}

/// The head skin with the relief, as a polar grid around the ear.
fn skin(geom: &EarGeometry, ear_edge_m: f64, head_edge_m: f64) -> MeshParts {
    let c = geom.head_center;
    let axes = geom.head_axes;
    let pole = (-c).normalize();
    let e1 = (Vec3::x() - pole * pole.x).normalize();
    let e2 = pole.cross(&e1);
    let cols = ((std::f64::consts::TAU * 0.038 / ear_edge_m).ceil() as usize).max(16);
    let on_ellipsoid = |theta: f64, phi: f64| {
        let d = pole * theta.cos() + (e1 * phi.cos() + e2 * phi.sin()) * theta.sin();
        let rho =
            1.0 / ((d.x / axes.x).powi(2) + (d.y / axes.y).powi(2) + (d.z / axes.z).powi(2)).sqrt();
        c + d * rho
    };
    let place = |p0: Vec3| {
        if p0.z > c.z {
            p0 + Vec3::z() * geom.relief(p0.x, p0.y)
        } else {
            p0
        }
    };
    // Rings: step so that the largest arc per ring matches the wanted edge.
    let mut thetas = Vec::new();
    let mut theta = 0.0_f64;
    let probe = 24;
    while theta < std::f64::consts::PI {
        thetas.push(theta);
        let h = 1e-5;
        let (mut speed, mut radius) = (0.0_f64, 0.0_f64);
        for k in 0..probe {
            let phi = std::f64::consts::TAU * k as f64 / probe as f64;
            let p = on_ellipsoid(theta, phi);
            speed = speed.max((on_ellipsoid(theta + h, phi) - p).norm() / h);
            radius = radius.max(p.xy().norm());
        }
        let edge = ear_edge_m
            + (head_edge_m - ear_edge_m) * smoothstep(FINE_RADIUS_M, COARSE_RADIUS_M, radius);
        theta += edge / speed.max(1e-6);
    }
    let mut parts = MeshParts::default();
    parts.vertices.push(place(on_ellipsoid(0.0, 0.0)));
    for &th in &thetas[1..] {
        for k in 0..cols {
            let phi = std::f64::consts::TAU * k as f64 / cols as f64;
            parts.vertices.push(place(on_ellipsoid(th, phi)));
        }
    }
    parts.vertices.push(c - pole * 0.9 * axes.min());
    let rings = thetas.len() - 1;
    // Pole fan, ring strips, antipode fan.
    for k in 0..cols {
        parts
            .triangles
            .push([0, 1 + k as u32, 1 + ((k + 1) % cols) as u32]);
    }
    let mut strips = Vec::new();
    grid_triangles(rings, cols, false, &mut strips);
    parts
        .triangles
        .extend(strips.iter().map(|t| t.map(|i| i + 1)));
    let last = parts.vertices.len() as u32 - 1;
    let base = 1 + ((rings - 1) * cols) as u32;
    for k in 0..cols as u32 {
        parts
            .triangles
            .push([last, base + (k + 1) % cols as u32, base + k]);
    }
    parts.materials = vec![Material::Skin; parts.triangles.len()];
    orient_outward(&mut parts, 0, |_| c);
    parts
}

/// A tube swept along `centerline` (points and radii). `outward` = normals
/// away from the axis (the helix) or towards it (the canal lumen).
fn tube(centerline: &[(Vec3, f64)], around: usize, outward: bool) -> MeshParts {
    let mut parts = MeshParts::default();
    let n = centerline.len();
    for i in 0..n {
        let prev = centerline[i.saturating_sub(1)].0;
        let next = centerline[(i + 1).min(n - 1)].0;
        let t = (next - prev).normalize();
        let helper = if t.z.abs() < 0.9 {
            Vec3::z()
        } else {
            Vec3::x()
        };
        let nrm = (helper - t * t.dot(&helper)).normalize();
        let bin = t.cross(&nrm);
        let (c, r) = centerline[i];
        for k in 0..around {
            let psi = std::f64::consts::TAU * k as f64 / around as f64;
            parts
                .vertices
                .push(c + (nrm * psi.cos() + bin * psi.sin()) * r);
        }
    }
    grid_triangles(n, around, false, &mut parts.triangles);
    parts.materials = vec![Material::Skin; parts.triangles.len()];
    // Orient: outward means the normal points away from the nearest axis point.
    let axis: Vec<Vec3> = centerline.iter().map(|(c, _)| *c).collect();
    let nearest_axis = |p: &Vec3| {
        axis.iter()
            .min_by(|a, b| (*a - p).norm_squared().total_cmp(&(*b - p).norm_squared()))
            .copied()
            .unwrap_or(*p)
    };
    orient_outward(&mut parts, 0, nearest_axis);
    if !outward {
        for t in &mut parts.triangles {
            t.swap(1, 2);
        }
    }
    parts
}

/// Distance from `p` to a polyline with radii; returns (distance − radius, index of the nearer end).
fn polyline_clearance(p: &Vec3, line: &[(Vec3, f64)]) -> (f64, usize) {
    let mut best = (f64::INFINITY, 0);
    for i in 0..line.len().saturating_sub(1) {
        let (a, ra) = line[i];
        let (b, rb) = line[i + 1];
        let ab = b - a;
        let s = ((p - a).dot(&ab) / ab.norm_squared().max(1e-30)).clamp(0.0, 1.0);
        let d = (a + ab * s - p).norm() - (ra + (rb - ra) * s);
        if d < best.0 {
            best = (d, i);
        }
    }
    best
}

/// The head, ear and (optionally) the card in the ear frame, trimmed.
pub fn build_ear_scene(
    geom: &EarGeometry,
    ear_edge_m: f64,
    head_edge_m: f64,
    card: Option<&CardLayout>,
) -> MeshParts {
    let mut parts = skin(geom, ear_edge_m, head_edge_m);
    // Helix rim tube.
    let helix_len = {
        let coarse = geom.helix_centerline(200);
        coarse
            .windows(2)
            .map(|w| (w[1].0 - w[0].0).norm())
            .sum::<f64>()
    };
    let helix = geom.helix_centerline((helix_len / ear_edge_m).ceil() as usize);
    let helix_around =
        ((std::f64::consts::TAU * geom.shape.helix_radius_m / ear_edge_m).ceil() as usize).max(12);
    let mut helix_mesh = tube(&helix, helix_around, true);
    // Canal tube, normals into the lumen, and the eardrum cap.
    let canal3 =
        geom.canal_centerline(((geom.shape.canal_length_m + 0.004) / ear_edge_m).ceil() as usize);
    let canal: Vec<(Vec3, f64)> = canal3.iter().map(|(c, r, _)| (*c, *r)).collect();
    let canal_around = ((std::f64::consts::TAU * geom.shape.canal_diameter_m / 2.0 / ear_edge_m)
        .ceil() as usize)
        .max(12);
    let mut canal_mesh = tube(&canal, canal_around, false);
    let (end_c, end_r) = canal[canal.len() - 1];
    let end_dir = (end_c - canal[canal.len() - 2].0).normalize();
    let ring0 = ((canal.len() - 1) * canal_around) as u32;
    let centre_idx = canal_mesh.vertices.len() as u32;
    canal_mesh.vertices.push(end_c + end_dir * 0.3 * end_r);
    let cap_start = canal_mesh.triangles.len();
    for k in 0..canal_around as u32 {
        canal_mesh
            .triangles
            .push([centre_idx, ring0 + k, ring0 + (k + 1) % canal_around as u32]);
        canal_mesh.materials.push(Material::Skin);
    }
    // The cap faces back up the canal.
    orient_outward(&mut canal_mesh, cap_start, |p| p + end_dir);
    // Trim: skin inside the tubes goes; tube parts under the skin go.
    let entrance = geom.canal_entrance;
    parts.retain_triangles(|p| {
        let c = (p[0] + p[1] + p[2]) / 3.0;
        if (c - entrance).norm() < 0.02
            && c.z < entrance.z + 0.0015
            && polyline_clearance(&c, &canal).0 < 0.0
        {
            return false;
        }
        !(c.z > 0.0 && polyline_clearance(&c, &helix).0 < 0.0)
    });
    helix_mesh.retain_triangles(|p| {
        let c = (p[0] + p[1] + p[2]) / 3.0;
        c.z > geom.skin_z(c.x, c.y)
    });
    canal_mesh.retain_triangles(|p| {
        let c = (p[0] + p[1] + p[2]) / 3.0;
        c.z < geom.skin_z(c.x, c.y)
    });
    parts.append(helix_mesh);
    parts.append(canal_mesh);
    if let Some(layout) = card {
        parts.append(card_mesh(geom, layout));
    }
    parts.compact();
    parts
}

/// Where the feature card lies, in the ear frame.
#[derive(Clone, Copy, Debug, PartialEq, serde::Serialize, serde::Deserialize)]
pub struct CardLayout {
    /// Card extent along ear x (min, max), m.
    pub x_range_m: (f64, f64),
    /// Card extent along ear y (min, max), m.
    pub y_range_m: (f64, f64),
    /// Height of the card plane above the ear origin along ear z, m.
    pub z_m: f64,
    /// The ear-shaped hole: pinna outline scaled by this factor.
    pub hole_scale: f64,
    /// Grid spacing of the card mesh, m.
    pub edge_m: f64,
}

impl CardLayout {
    /// A 100 x 96 mm card resting on the highest skin point around the ear.
    pub fn around(geom: &EarGeometry) -> Self {
        let mut layout = Self {
            x_range_m: (-0.05, 0.05),
            y_range_m: (-0.048, 0.048),
            z_m: 0.0,
            hole_scale: 1.22,
            edge_m: 0.0006,
        };
        let mut top = f64::NEG_INFINITY;
        let steps = 60;
        for i in 0..=steps {
            for j in 0..=steps {
                let x = layout.x_range_m.0
                    + (layout.x_range_m.1 - layout.x_range_m.0) * i as f64 / steps as f64;
                let y = layout.y_range_m.0
                    + (layout.y_range_m.1 - layout.y_range_m.0) * j as f64 / steps as f64;
                if !layout.in_hole(geom, x, y) {
                    top = top.max(geom.skin_z(x, y));
                }
            }
        }
        layout.z_m = top + 0.0015;
        layout
    }

    /// Whether `(x, y)` (ear frame) is in the card's hole.
    pub fn in_hole(&self, geom: &EarGeometry, x: f64, y: f64) -> bool {
        geom.pinna_outline_s(x, y) < self.hole_scale
    }
}

fn card_mesh(geom: &EarGeometry, layout: &CardLayout) -> MeshParts {
    let nx = ((layout.x_range_m.1 - layout.x_range_m.0) / layout.edge_m).ceil() as usize + 1;
    let ny = ((layout.y_range_m.1 - layout.y_range_m.0) / layout.edge_m).ceil() as usize + 1;
    let mut parts = MeshParts::default();
    for j in 0..ny {
        for i in 0..nx {
            let x = layout.x_range_m.0
                + (layout.x_range_m.1 - layout.x_range_m.0) * i as f64 / (nx - 1) as f64;
            let y = layout.y_range_m.0
                + (layout.y_range_m.1 - layout.y_range_m.0) * j as f64 / (ny - 1) as f64;
            parts.vertices.push(Vec3::new(x, y, layout.z_m));
        }
    }
    for j in 0..ny - 1 {
        for i in 0..nx - 1 {
            let a = (j * nx + i) as u32;
            let (b, c, d) = (a + 1, a + 1 + nx as u32, a + nx as u32);
            let cx = (parts.vertices[a as usize].x + parts.vertices[b as usize].x) / 2.0;
            let cy = (parts.vertices[a as usize].y + parts.vertices[d as usize].y) / 2.0;
            if layout.in_hole(geom, cx, cy) {
                continue;
            }
            parts.triangles.push([a, b, c]);
            parts.triangles.push([a, c, d]);
        }
    }
    parts.materials = vec![Material::Card; parts.triangles.len()];
    parts
}
