//! An indexed triangle mesh.

use crate::error::GeomError;
use crate::lie::Se3;
use crate::types::Vec3;

/// Vertices (metres) and counter-clockwise triangles (outward normals by the
/// right-hand rule), with optional per-vertex normals and colours.
#[derive(Clone, Debug, Default, PartialEq)]
pub struct TriangleMesh {
    /// Vertex positions.
    pub vertices: Vec<Vec3>,
    /// Triangles as vertex indices.
    pub triangles: Vec<[u32; 3]>,
    /// Per-vertex unit normals, if computed.
    pub normals: Option<Vec<Vec3>>,
    /// Per-vertex linear RGB in [0, 1], if known.
    pub colors: Option<Vec<[f32; 3]>>,
}

impl TriangleMesh {
    /// A mesh from vertices and triangles, without attributes.
    pub fn new(vertices: Vec<Vec3>, triangles: Vec<[u32; 3]>) -> Self {
        Self {
            vertices,
            triangles,
            normals: None,
            colors: None,
        }
    }

    /// Checks indices are in range, attribute lengths match and values are finite.
    pub fn validate(&self) -> Result<(), GeomError> {
        let n = self.vertices.len();
        if let Some(t) = self
            .triangles
            .iter()
            .find(|t| t.iter().any(|&i| i as usize >= n))
        {
            return Err(GeomError::InvalidParameter(format!(
                "triangle {t:?} indexes past {n} vertices"
            )));
        }
        if let Some(nr) = &self.normals
            && nr.len() != n
        {
            return Err(GeomError::LengthMismatch {
                what: "vertex normals",
                got: nr.len(),
                expected: n,
            });
        }
        if let Some(c) = &self.colors
            && c.len() != n
        {
            return Err(GeomError::LengthMismatch {
                what: "vertex colors",
                got: c.len(),
                expected: n,
            });
        }
        if !self
            .vertices
            .iter()
            .all(|p| p.iter().all(|x| x.is_finite()))
        {
            return Err(GeomError::NonFinite("mesh vertices"));
        }
        Ok(())
    }

    /// The three corners of triangle `t`.
    pub fn triangle_vertices(&self, t: usize) -> [Vec3; 3] {
        let [a, b, c] = self.triangles[t];
        [
            self.vertices[a as usize],
            self.vertices[b as usize],
            self.vertices[c as usize],
        ]
    }

    /// Total surface area, m².
    pub fn area_m2(&self) -> f64 {
        (0..self.triangles.len())
            .map(|t| {
                let [a, b, c] = self.triangle_vertices(t);
                0.5 * (b - a).cross(&(c - a)).norm()
            })
            .sum()
    }

    /// Signed enclosed volume (m³) by the divergence theorem; positive for a
    /// closed mesh with outward orientation.
    pub fn signed_volume_m3(&self) -> f64 {
        (0..self.triangles.len())
            .map(|t| {
                let [a, b, c] = self.triangle_vertices(t);
                a.dot(&b.cross(&c)) / 6.0
            })
            .sum()
    }

    /// Area-weighted per-vertex normals, stored in `normals`.
    pub fn compute_vertex_normals(&mut self) {
        let mut acc = vec![Vec3::zeros(); self.vertices.len()];
        for t in 0..self.triangles.len() {
            let [a, b, c] = self.triangle_vertices(t);
            let n = (b - a).cross(&(c - a));
            for &i in &self.triangles[t] {
                acc[i as usize] += n;
            }
        }
        for n in &mut acc {
            let len = n.norm();
            *n = if len > 0.0 { *n / len } else { Vec3::z() };
        }
        self.normals = Some(acc);
    }

    /// The mesh mapped by `a_from_b`.
    pub fn transformed(&self, a_from_b: &Se3) -> Self {
        Self {
            vertices: self
                .vertices
                .iter()
                .map(|p| a_from_b.transform_point(p))
                .collect(),
            triangles: self.triangles.clone(),
            normals: self
                .normals
                .as_ref()
                .map(|n| n.iter().map(|v| a_from_b.transform_vector(v)).collect()),
            colors: self.colors.clone(),
        }
    }

    /// Axis-aligned bounds `(min, max)`, or `None` without vertices.
    pub fn bounds(&self) -> Option<(Vec3, Vec3)> {
        let first = *self.vertices.first()?;
        Some(
            self.vertices
                .iter()
                .fold((first, first), |(lo, hi), p| (lo.inf(p), hi.sup(p))),
        )
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use approx::assert_relative_eq;

    fn cube() -> TriangleMesh {
        crate::testing::box_mesh(Vec3::zeros(), Vec3::repeat(1.0))
    }

    #[test]
    fn cube_volume_and_area() {
        let c = cube();
        assert!(c.validate().is_ok());
        assert_relative_eq!(c.signed_volume_m3(), 1.0, epsilon = 1e-12);
        assert_relative_eq!(c.area_m2(), 6.0, epsilon = 1e-12);
    }

    #[test]
    fn validate_catches_bad_index() {
        let mut c = cube();
        c.triangles.push([0, 1, 99]);
        assert!(c.validate().is_err());
    }
}
