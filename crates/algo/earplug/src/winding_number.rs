//! The generalized winding number of a triangle mesh: which side of an open,
//! holed surface a point is on, robustly.
//!
//! `w(q) = Σ Ω_t(q) / 4π` over the triangles' signed solid angles (Jacobson,
//! Kavan and Sorkine-Hornung, "Robust inside-outside segmentation using
//! generalized winding numbers", SIGGRAPH 2013). For a closed mesh whose
//! normals point out it is 1 inside and 0 outside; for an open surface such
//! as an ear model (normals from skin to air) it is near +½ just behind the
//! surface, near −½ just in front of it, and it varies smoothly and
//! harmonically everywhere else, so its sign says on which side a point is
//! even far from the surface, behind holes and off open boundaries, where
//! the closest feature's normal says nothing.
//!
//! Evaluated as Barill et al. ("Fast winding numbers for soups and clouds",
//! SIGGRAPH 2018) do, to first order: a node of the triangle hierarchy that is
//! farther from the query than [`FAR_FIELD_RATIO`] times its radius counts as
//! one dipole (its area-weighted normal at its area centroid); nearer nodes
//! are opened down to exact per-triangle solid angles (Van Oosterom and
//! Strackee 1983).

use f2e_geom::Vec3;

use crate::bvh::TriangleBvh;

/// A node counts as a dipole when the query is farther than this many node
/// radii from its centroid (Barill et al.'s β; the first-order error falls
/// as the square of its inverse). At 2 the error is a few hundredths (under 0.06 near a sphere), far
/// below the ±½ that tells the two sides apart.
pub const FAR_FIELD_RATIO: f64 = 2.0;

/// The far-field summary of one node.
#[derive(Clone, Copy, Debug)]
struct Dipole {
    /// Area-weighted centroid of the node's triangles, m.
    center: Vec3,
    /// Σ area × unit normal of the node's triangles, m².
    area_normal: Vec3,
    /// Distance from `center` beyond which every triangle of the node lies within, m.
    radius_m: f64,
}

/// Fast generalized winding numbers over the triangles of a [`TriangleBvh`].
#[derive(Clone, Debug)]
pub struct WindingNumber<'a> {
    bvh: &'a TriangleBvh,
    dipoles: Vec<Dipole>,
    far_field_ratio: f64,
}

impl<'a> WindingNumber<'a> {
    /// Sums the hierarchy's nodes into dipoles (children before parents),
    /// with the default [`FAR_FIELD_RATIO`].
    pub fn new(bvh: &'a TriangleBvh) -> Self {
        Self::with_far_field_ratio(bvh, FAR_FIELD_RATIO)
    }

    /// [`Self::new`] with another far-field ratio β (larger: more exact and slower; at least 1).
    pub fn with_far_field_ratio(bvh: &'a TriangleBvh, far_field_ratio: f64) -> Self {
        let far_field_ratio = far_field_ratio.max(1.0);
        let nodes = bvh.nodes();
        let tris = bvh.triangles();
        let order = bvh.order();
        let mut area = vec![0.0f64; nodes.len()];
        let mut dipoles = vec![
            Dipole {
                center: Vec3::zeros(),
                area_normal: Vec3::zeros(),
                radius_m: 0.0,
            };
            nodes.len()
        ];
        if tris.is_empty() {
            return Self {
                bvh,
                dipoles,
                far_field_ratio,
            };
        }
        for ni in (0..nodes.len()).rev() {
            let node = &nodes[ni];
            let (mut weighted, mut normal, mut total) = (Vec3::zeros(), Vec3::zeros(), 0.0);
            if node.count > 0 {
                for slot in node.start..node.start + node.count {
                    let t = &tris[order[slot as usize] as usize];
                    let n = 0.5 * (t[1] - t[0]).cross(&(t[2] - t[0]));
                    let a = n.norm();
                    weighted += (t[0] + t[1] + t[2]) * (a / 3.0);
                    normal += n;
                    total += a;
                }
            } else {
                for child in [node.start as usize, node.start as usize + 1] {
                    weighted += dipoles[child].center * area[child];
                    normal += dipoles[child].area_normal;
                    total += area[child];
                }
            }
            let center = if total > 0.0 {
                weighted / total
            } else {
                0.5 * (node.lo + node.hi)
            };
            let reach = (node.hi - center).abs().sup(&(center - node.lo).abs());
            area[ni] = total;
            dipoles[ni] = Dipole {
                center,
                area_normal: normal,
                radius_m: reach.norm(),
            };
        }
        Self {
            bvh,
            dipoles,
            far_field_ratio,
        }
    }

    /// The winding number at `q`: about +½ just behind the surface (against
    /// its normals), −½ just in front, 1 inside and 0 outside a closed mesh
    /// with outward normals.
    pub fn at(&self, q: &Vec3) -> f64 {
        let nodes = self.bvh.nodes();
        let tris = self.bvh.triangles();
        let order = self.bvh.order();
        if tris.is_empty() {
            return 0.0;
        }
        let mut omega = 0.0;
        let mut stack = vec![0u32];
        while let Some(ni) = stack.pop() {
            let node = &nodes[ni as usize];
            let dipole = &self.dipoles[ni as usize];
            let r = dipole.center - q;
            let d2 = r.norm_squared();
            let far = self.far_field_ratio * dipole.radius_m;
            if d2 > far * far {
                omega += dipole.area_normal.dot(&r) / (d2 * d2.sqrt());
            } else if node.count > 0 {
                for slot in node.start..node.start + node.count {
                    omega += solid_angle(&tris[order[slot as usize] as usize], q);
                }
            } else {
                stack.push(node.start);
                stack.push(node.start + 1);
            }
        }
        omega / (4.0 * std::f64::consts::PI)
    }
}

/// The signed solid angle triangle `t` subtends at `q` (positive seen from
/// behind, against the normal `(t1 - t0) × (t2 - t0)`), in steradians.
pub fn solid_angle(t: &[Vec3; 3], q: &Vec3) -> f64 {
    let (a, b, c) = (t[0] - q, t[1] - q, t[2] - q);
    let (la, lb, lc) = (a.norm(), b.norm(), c.norm());
    let det = a.dot(&b.cross(&c));
    let den = la * lb * lc + a.dot(&b) * lc + b.dot(&c) * la + c.dot(&a) * lb;
    2.0 * det.atan2(den)
}

/// The exact winding number at `q`: every triangle's solid angle summed (the
/// reference [`WindingNumber::at`] is tested against).
pub fn exact_winding_number(tris: &[[Vec3; 3]], q: &Vec3) -> f64 {
    tris.iter().map(|t| solid_angle(t, q)).sum::<f64>() / (4.0 * std::f64::consts::PI)
}

#[cfg(test)]
mod tests {
    use super::*;
    use f2e_geom::TriangleMesh;

    /// A UV sphere of radius `r` with outward normals; with `open` the caps
    /// above `z > 0.5 r` are left out (a bowl with a hole).
    fn sphere(r: f64, open: bool) -> TriangleMesh {
        let (nu, nv) = (48usize, 24usize);
        let mut vertices = Vec::new();
        for j in 0..=nv {
            let th = std::f64::consts::PI * j as f64 / nv as f64;
            for i in 0..nu {
                let ph = 2.0 * std::f64::consts::PI * i as f64 / nu as f64;
                vertices.push(Vec3::new(
                    r * th.sin() * ph.cos(),
                    r * th.sin() * ph.sin(),
                    r * th.cos(),
                ));
            }
        }
        let at = |i: usize, j: usize| (j * nu + i % nu) as u32;
        let mut triangles = Vec::new();
        for j in 0..nv {
            for i in 0..nu {
                let quad = [at(i, j), at(i + 1, j), at(i + 1, j + 1), at(i, j + 1)];
                let z = vertices[quad[0] as usize]
                    .z
                    .min(vertices[quad[2] as usize].z);
                if open && z > 0.5 * r {
                    continue;
                }
                // Rows run from the north pole down: (i, j) -> (i+1, j) -> (i+1, j+1) winds outward.
                triangles.push([quad[0], quad[2], quad[1]]);
                triangles.push([quad[0], quad[3], quad[2]]);
            }
        }
        TriangleMesh::new(vertices, triangles)
    }

    fn lcg(state: &mut u64) -> f64 {
        *state = state
            .wrapping_mul(6364136223846793005)
            .wrapping_add(1442695040888963407);
        (*state >> 11) as f64 / (1u64 << 53) as f64
    }

    #[test]
    fn a_closed_sphere_is_one_inside_and_zero_outside() {
        let mesh = sphere(1.0, false);
        let bvh = TriangleBvh::new(&mesh);
        let w = WindingNumber::new(&bvh);
        for q in [
            Vec3::zeros(),
            Vec3::new(0.3, -0.2, 0.5),
            Vec3::new(0.0, 0.0, -0.9),
        ] {
            assert!((w.at(&q) - 1.0).abs() < 0.06, "inside {q:?}: {}", w.at(&q));
        }
        for q in [
            Vec3::new(1.2, 0.0, 0.0),
            Vec3::new(3.0, 2.0, -1.0),
            Vec3::new(0.0, 0.0, 1.05),
        ] {
            assert!(w.at(&q).abs() < 0.06, "outside {q:?}: {}", w.at(&q));
        }
    }

    #[test]
    fn the_hierarchy_matches_the_exact_sum_on_an_open_bowl() {
        let mesh = sphere(1.0, true);
        let bvh = TriangleBvh::new(&mesh);
        let w = WindingNumber::new(&bvh);
        let fine = WindingNumber::with_far_field_ratio(&bvh, 6.0);
        let tris: Vec<[Vec3; 3]> = (0..mesh.triangles.len())
            .map(|t| mesh.triangle_vertices(t))
            .collect();
        let mut s = 7u64;
        let (mut worst, mut worst_fine) = (0.0f64, 0.0f64);
        for _ in 0..400 {
            let q = Vec3::new(
                3.0 * lcg(&mut s) - 1.5,
                3.0 * lcg(&mut s) - 1.5,
                3.0 * lcg(&mut s) - 1.5,
            );
            let exact = exact_winding_number(&tris, &q);
            worst = worst.max((w.at(&q) - exact).abs());
            worst_fine = worst_fine.max((fine.at(&q) - exact).abs());
        }
        assert!(worst < 0.04, "worst error {worst}");
        assert!(
            worst_fine < 0.1 * worst,
            "β = 6: {worst_fine}, β = 2: {worst}"
        );
        // Inside the bowl (behind its normals) positive, outside it negative,
        // and through the hole the value passes smoothly between the two.
        assert!(w.at(&Vec3::new(0.0, 0.0, -0.5)) > 0.5);
        assert!(w.at(&Vec3::new(0.0, 0.0, -1.3)) < 0.0);
        let through_hole = w.at(&Vec3::new(0.0, 0.0, 0.87));
        assert!(through_hole > 0.0 && through_hole < 0.5, "{through_hole}");
    }

    #[test]
    fn solid_angle_of_a_triangle_seen_from_behind_is_positive() {
        let t = [
            Vec3::new(0.0, 0.0, 1.0),
            Vec3::new(1.0, 0.0, 1.0),
            Vec3::new(0.0, 1.0, 1.0),
        ];
        // Normal +z; the origin is behind it.
        assert!(solid_angle(&t, &Vec3::zeros()) > 0.0);
        assert!(solid_angle(&t, &Vec3::new(0.0, 0.0, 2.0)) < 0.0);
        // A big square's two halves from close behind: nearly a half sphere (2π).
        let big = 1e3;
        let sq = [
            [
                Vec3::new(-big, -big, 1e-3),
                Vec3::new(big, -big, 1e-3),
                Vec3::new(big, big, 1e-3),
            ],
            [
                Vec3::new(-big, -big, 1e-3),
                Vec3::new(big, big, 1e-3),
                Vec3::new(-big, big, 1e-3),
            ],
        ];
        let w = exact_winding_number(&sq, &Vec3::zeros());
        assert!((w - 0.5).abs() < 1e-5, "{w}");
    }
}
