//! A point cloud with optional per-point normals and colours.

use crate::error::GeomError;
use crate::lie::Se3;
use crate::types::Vec3;

/// Points (metres) in one frame, with optional unit normals and RGB colours
/// in [0, 1]. When present, `normals` and `colors` have one entry per point.
#[derive(Clone, Debug, Default, PartialEq)]
pub struct PointCloud {
    /// Point positions.
    pub points: Vec<Vec3>,
    /// Unit normals, one per point, if estimated.
    pub normals: Option<Vec<Vec3>>,
    /// Linear RGB in [0, 1], one per point, if known.
    pub colors: Option<Vec<[f32; 3]>>,
}

impl PointCloud {
    /// A cloud of bare points.
    pub fn from_points(points: Vec<Vec3>) -> Self {
        Self {
            points,
            normals: None,
            colors: None,
        }
    }

    /// Number of points.
    pub fn len(&self) -> usize {
        self.points.len()
    }

    /// Whether the cloud has no points.
    pub fn is_empty(&self) -> bool {
        self.points.is_empty()
    }

    /// Checks that attribute arrays match the point count and all values are finite.
    pub fn validate(&self) -> Result<(), GeomError> {
        if let Some(n) = &self.normals
            && n.len() != self.points.len()
        {
            return Err(GeomError::LengthMismatch {
                what: "normals",
                got: n.len(),
                expected: self.points.len(),
            });
        }
        if let Some(c) = &self.colors
            && c.len() != self.points.len()
        {
            return Err(GeomError::LengthMismatch {
                what: "colors",
                got: c.len(),
                expected: self.points.len(),
            });
        }
        if !self.points.iter().all(is_finite_point) {
            return Err(GeomError::NonFinite("point cloud points"));
        }
        Ok(())
    }

    /// The cloud mapped by `a_from_b` (points and normals).
    pub fn transformed(&self, a_from_b: &Se3) -> Self {
        Self {
            points: self
                .points
                .iter()
                .map(|p| a_from_b.transform_point(p))
                .collect(),
            normals: self
                .normals
                .as_ref()
                .map(|n| n.iter().map(|v| a_from_b.transform_vector(v)).collect()),
            colors: self.colors.clone(),
        }
    }

    /// Keeps the points whose index satisfies `keep`, with their attributes.
    pub fn filter_indices(&self, keep: impl Fn(usize) -> bool) -> Self {
        let idx: Vec<usize> = (0..self.len()).filter(|&i| keep(i)).collect();
        self.select(&idx)
    }

    /// The points at `indices` (in that order), with their attributes.
    pub fn select(&self, indices: &[usize]) -> Self {
        Self {
            points: indices.iter().map(|&i| self.points[i]).collect(),
            normals: self
                .normals
                .as_ref()
                .map(|n| indices.iter().map(|&i| n[i]).collect()),
            colors: self
                .colors
                .as_ref()
                .map(|c| indices.iter().map(|&i| c[i]).collect()),
        }
    }

    /// Appends another cloud; attributes survive only if both have them.
    pub fn extend(&mut self, other: &PointCloud) {
        let both_normals = self.normals.is_some() && other.normals.is_some();
        let both_colors = self.colors.is_some() && other.colors.is_some();
        let was_empty = self.is_empty();
        self.points.extend_from_slice(&other.points);
        match (&mut self.normals, &other.normals) {
            (Some(a), Some(b)) if both_normals => a.extend_from_slice(b),
            _ if was_empty => self.normals = other.normals.clone(),
            _ => self.normals = None,
        }
        match (&mut self.colors, &other.colors) {
            (Some(a), Some(b)) if both_colors => a.extend_from_slice(b),
            _ if was_empty => self.colors = other.colors.clone(),
            _ => self.colors = None,
        }
    }

    /// The centroid, or `None` for an empty cloud.
    pub fn centroid(&self) -> Option<Vec3> {
        if self.is_empty() {
            return None;
        }
        Some(self.points.iter().sum::<Vec3>() / self.len() as f64)
    }

    /// Axis-aligned bounds `(min, max)`, or `None` for an empty cloud.
    pub fn bounds(&self) -> Option<(Vec3, Vec3)> {
        let first = *self.points.first()?;
        Some(
            self.points
                .iter()
                .fold((first, first), |(lo, hi), p| (lo.inf(p), hi.sup(p))),
        )
    }
}

/// Whether all three coordinates are finite, in one comparison (`0 x` is
/// ±0 for a finite `x`, NaN otherwise): what a pass over every point of a
/// cloud tests.
#[inline]
pub(crate) fn is_finite_point(p: &Vec3) -> bool {
    p.x * 0.0 + p.y * 0.0 + p.z * 0.0 == 0.0
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn validate_catches_mismatch_and_nan() {
        let mut c = PointCloud::from_points(vec![Vec3::zeros(), Vec3::x()]);
        assert!(c.validate().is_ok());
        c.normals = Some(vec![Vec3::z()]);
        assert!(c.validate().is_err());
        c.normals = None;
        c.points.push(Vec3::new(f64::NAN, 0.0, 0.0));
        assert!(c.validate().is_err());
        // Every non-finite value in every coordinate; large finite ones pass.
        for bad in [f64::NAN, f64::INFINITY, f64::NEG_INFINITY] {
            for k in 0..3 {
                let mut p = Vec3::new(f64::MAX, -f64::MAX, f64::MIN_POSITIVE);
                p[k] = bad;
                let c = PointCloud::from_points(vec![Vec3::zeros(), p]);
                assert!(c.validate().is_err(), "{p:?}");
            }
        }
        let big = PointCloud::from_points(vec![Vec3::new(f64::MAX, -f64::MAX, -0.0)]);
        assert!(big.validate().is_ok());
    }

    #[test]
    fn extend_keeps_common_attributes() {
        let mut a = PointCloud {
            points: vec![Vec3::zeros()],
            normals: Some(vec![Vec3::z()]),
            colors: None,
        };
        let b = PointCloud {
            points: vec![Vec3::x()],
            normals: Some(vec![Vec3::z()]),
            colors: Some(vec![[1.0; 3]]),
        };
        a.extend(&b);
        assert_eq!(a.len(), 2);
        assert_eq!(a.normals.as_ref().map(|n| n.len()), Some(2));
        assert!(a.colors.is_none());
        assert!(a.validate().is_ok());
    }
}
