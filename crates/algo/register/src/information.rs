//! The 6x6 information matrix of a registration edge, and the degeneracy test
//! built on it.
//!
//! **Convention (fixed; the pose graph relies on it).** `information` is
//! `Σ JᵢᵀJᵢ` over the inlier correspondences `(pᵢ, qᵢ, nᵢ)` of the
//! point-to-plane residual `rᵢ = nᵢ · (T pᵢ − qᵢ)`, differentiated with
//! respect to a LEFT perturbation `T = exp(δ) · T̂` of `target_from_source`,
//! `δ = [ρ; φ]` (translation first), in metres and radians, without any noise
//! scaling. With `p'ᵢ = T̂ pᵢ` that is `Jᵢ = [nᵢᵀ, (p'ᵢ × nᵢ)ᵀ]`. It is
//! Open3D's `get_information_matrix_from_point_clouds` idea, but for the
//! point-to-plane residual and in our `[ρ; φ]` ordering. Multiply by
//! `1 / σ²` (σ the point-to-plane noise in metres) to get an inverse
//! covariance.

use f2e_geom::{Mat6, NearestNeighbors, PointCloud, Se3, Vec3, Vec6};
use rayon::prelude::*;

/// Points per parallel chunk (fixed, so sums are reproducible).
pub(crate) const CHUNK: usize = 1024;

/// The Jacobian row `[nᵀ, (p' × n)ᵀ]` of the point-to-plane residual at the
/// aligned source point `p'` with target normal `n` (left perturbation).
#[inline]
pub fn point_to_plane_jacobian(p_aligned: &Vec3, n: &Vec3) -> Vec6 {
    let c = p_aligned.cross(n);
    Vec6::new(n.x, n.y, n.z, c.x, c.y, c.z)
}

/// Adds `a bᵀ` to the lower triangle of a symmetric 6x6 sum stored row by
/// row (`lower[k]` is entry `(r, c)`, `c ≤ r`, in order): 21 products, each
/// `a_r b_c` as the full outer product would have it.
#[inline]
pub(crate) fn add_lower_outer(lower: &mut [f64; 21], a: &Vec6, b: &Vec6) {
    let mut k = 0;
    for r in 0..6 {
        for c in 0..=r {
            lower[k] += a[r] * b[c];
            k += 1;
        }
    }
}

/// `m` plus the symmetric matrix whose lower triangle is `lower` (the
/// layout of [`add_lower_outer`]).
#[inline]
pub(crate) fn add_symmetric(mut m: Mat6, lower: &[f64; 21]) -> Mat6 {
    let mut k = 0;
    for r in 0..6 {
        for c in 0..=r {
            m[(r, c)] += lower[k];
            if c != r {
                m[(c, r)] += lower[k];
            }
            k += 1;
        }
    }
    m
}

/// `Σ JᵀJ` of point-to-plane rows accumulated about a reference point `o`
/// near the points: each pair `(p', n)` adds the row `[n; (p' − o) × n]`
/// (its lower triangle, 21 products), and the sums of `p' − o` and
/// `|p' − o|²`. From these, one pass gives both the information about the
/// camera origin (the module convention) and the centred, scaled one that
/// [`constraint_ratio`] needs, each a change of coordinates `A H Aᵀ` of the
/// sum with no cancellation worth the name (`o` is within the cloud).
#[derive(Clone, Copy, Debug)]
pub(crate) struct InformationSum {
    origin: Vec3,
    lower: [f64; 21],
    sum_p: Vec3,
    sum_p_sq: f64,
    count: usize,
}

impl InformationSum {
    pub(crate) fn new(origin: Vec3) -> Self {
        Self {
            origin,
            lower: [0.0; 21],
            sum_p: Vec3::zeros(),
            sum_p_sq: 0.0,
            count: 0,
        }
    }

    /// Adds the pair of aligned source point `p_aligned` and target normal `n`.
    pub(crate) fn add(&mut self, p_aligned: &Vec3, n: &Vec3) {
        let d = p_aligned - self.origin;
        let j = point_to_plane_jacobian(&d, n);
        add_lower_outer(&mut self.lower, &j, &j);
        self.sum_p += d;
        self.sum_p_sq += d.norm_squared();
        self.count += 1;
    }

    /// Both sums together (same origin).
    pub(crate) fn merge(mut self, other: &Self) -> Self {
        for (l, o) in self.lower.iter_mut().zip(&other.lower) {
            *l += o;
        }
        self.sum_p += other.sum_p;
        self.sum_p_sq += other.sum_p_sq;
        self.count += other.count;
        self
    }

    pub(crate) fn count(&self) -> usize {
        self.count
    }

    /// `A H Aᵀ` for rows re-expressed as `[n; ((p' − o) × n − s × n) / r]`:
    /// `A = [[I, 0], [−[s]× / r, I / r]]`.
    fn moved(&self, s: &Vec3, r: f64) -> Mat6 {
        let mut a = Mat6::identity();
        let sx = s.cross_matrix();
        for i in 0..3 {
            for j in 0..3 {
                a[(3 + i, j)] = -sx[(i, j)] / r;
            }
            a[(3 + i, 3 + i)] = 1.0 / r;
        }
        a * add_symmetric(Mat6::zeros(), &self.lower) * a.transpose()
    }

    /// `Σ JᵀJ` with the module's rows `[n; p' × n]` (about the camera origin).
    pub(crate) fn information(&self) -> Mat6 {
        // p' × n = (p' − o) × n − (−o) × n.
        self.moved(&(-self.origin), 1.0)
    }

    /// [`constraint_ratio`] of the pairs added.
    pub(crate) fn constraint_ratio(&self) -> f64 {
        if self.count < 6 {
            return 0.0;
        }
        let count = self.count as f64;
        let mean = self.sum_p / count;
        let radius = (self.sum_p_sq / count - mean.norm_squared())
            .max(0.0)
            .sqrt()
            .max(1e-12);
        let eig = self.moved(&mean, radius).symmetric_eigenvalues();
        let (lo, hi) = (eig.min(), eig.max());
        if hi > 0.0 && lo.is_finite() {
            (lo / hi).max(0.0)
        } else {
            0.0
        }
    }
}

/// The accumulated sum of `pairs` `(p', n)` about their first point.
pub(crate) fn sum_of_pairs(pairs: &[(Vec3, Vec3)]) -> InformationSum {
    let origin = pairs.first().map_or(Vec3::zeros(), |(p, _)| *p);
    pairs
        .par_chunks(CHUNK)
        .map(|chunk| {
            let mut sum = InformationSum::new(origin);
            for (p, n) in chunk {
                sum.add(p, n);
            }
            sum
        })
        .collect::<Vec<_>>()
        .iter()
        .fold(InformationSum::new(origin), |a, b| a.merge(b))
}

/// `Σ JᵀJ` over pairs `(p', n)` (see the module docs).
pub fn information_from_pairs(pairs: &[(Vec3, Vec3)]) -> Mat6 {
    sum_of_pairs(pairs).information()
}

/// The aligned source points with a target point within
/// `max_correspondence_distance_m`, paired with that target point's normal,
/// and the sum of their squared distances, m². `target` must carry normals
/// and `target_index` must index its points.
pub(crate) fn inlier_pairs(
    source: &PointCloud,
    target: &PointCloud,
    target_index: &impl NearestNeighbors,
    target_from_source: &Se3,
    max_correspondence_distance_m: f64,
) -> (Vec<(Vec3, Vec3)>, f64) {
    let Some(normals) = target.normals.as_deref() else {
        return (Vec::new(), 0.0);
    };
    let max_sq = max_correspondence_distance_m.powi(2);
    let (rotation, t) = (
        target_from_source.rotation.matrix(),
        target_from_source.translation,
    );
    let chunks: Vec<(Vec<(Vec3, Vec3)>, f64)> = source
        .points
        .par_chunks(CHUNK)
        .map(|chunk| {
            let mut out = Vec::with_capacity(chunk.len());
            let mut sum_sq = 0.0;
            for p in chunk {
                let pa = rotation * p + t;
                if let Some(nb) = target_index.nearest_within(&pa, max_correspondence_distance_m)
                    && nb.distance_sq <= max_sq
                    && let Some(n) = normals.get(nb.index)
                {
                    out.push((pa, *n));
                    sum_sq += nb.distance_sq;
                }
            }
            (out, sum_sq)
        })
        .collect();
    let mut pairs = Vec::with_capacity(chunks.iter().map(|c| c.0.len()).sum());
    let mut sum_sq = 0.0;
    for (c, s) in chunks {
        pairs.extend(c);
        sum_sq += s;
    }
    (pairs, sum_sq)
}

/// The information matrix of `source` aligned onto `target` by
/// `target_from_source` (module convention), and the inlier count.
pub fn information_matrix(
    source: &PointCloud,
    target: &PointCloud,
    target_index: &impl NearestNeighbors,
    target_from_source: &Se3,
    max_correspondence_distance_m: f64,
) -> (Mat6, usize) {
    let (pairs, _) = inlier_pairs(
        source,
        target,
        target_index,
        target_from_source,
        max_correspondence_distance_m,
    );
    (information_from_pairs(&pairs), pairs.len())
}

/// Smallest over largest eigenvalue of the point-to-plane information of
/// `pairs`, re-expressed about their centroid with rotations scaled by their
/// RMS radius, so that the ratio is unit-free: about 0 when a direction
/// (in-plane slide, spin about the normal of a plane) is unconstrained.
pub fn constraint_ratio(pairs: &[(Vec3, Vec3)]) -> f64 {
    sum_of_pairs(pairs).constraint_ratio()
}

#[cfg(test)]
mod tests {
    use super::*;
    use f2e_geom::testing::assert_jacobian_numeric;
    use nalgebra::{DMatrix, DVector};

    #[test]
    fn jacobian_matches_numeric_left_perturbation() {
        let t_hat = Se3::exp(&Vec6::new(0.02, -0.01, 0.03, 0.2, -0.1, 0.3));
        let p = Vec3::new(0.01, 0.02, 0.2);
        let q = Vec3::new(0.015, 0.01, 0.25);
        let n = Vec3::new(0.3, -0.2, 0.9).normalize();
        let f = |d: &DVector<f64>| {
            let delta = Vec6::from_iterator(d.iter().copied());
            let t = Se3::exp(&delta) * t_hat;
            DVector::from_element(1, n.dot(&(t.transform_point(&p) - q)))
        };
        let j = point_to_plane_jacobian(&t_hat.transform_point(&p), &n);
        let analytic = DMatrix::from_row_slice(1, 6, j.as_slice());
        assert_jacobian_numeric(f, &DVector::zeros(6), &analytic, 1e-7);
    }

    /// The one-pass sums against the definitions computed directly: `Σ JᵀJ`
    /// with the rows `[n; p' × n]`, and the rows re-expressed about the
    /// centroid with the RMS radius.
    #[test]
    fn one_pass_sums_match_the_definitions() {
        let mut next = f2e_geom::testing::lcg(5);
        let pairs: Vec<(Vec3, Vec3)> = (0..2000)
            .map(|_| {
                let p = Vec3::new(next() * 0.06 - 0.03, next() * 0.05, 0.22 + next() * 0.03);
                let n = Vec3::new(next() - 0.5, next() - 0.5, -1.0).normalize();
                (p, n)
            })
            .collect();
        let outer = |rows: &mut dyn Iterator<Item = Vec6>| {
            rows.fold(Mat6::zeros(), |acc, j| acc + j * j.transpose())
        };
        let direct = outer(&mut pairs.iter().map(|(p, n)| point_to_plane_jacobian(p, n)));
        let ours = information_from_pairs(&pairs);
        assert!(
            (ours - direct).norm() <= 1e-12 * direct.norm(),
            "{ours} vs {direct}"
        );
        let c = pairs.iter().map(|(p, _)| p).sum::<Vec3>() / pairs.len() as f64;
        let r = (pairs
            .iter()
            .map(|(p, _)| (p - c).norm_squared())
            .sum::<f64>()
            / pairs.len() as f64)
            .sqrt();
        let centred = outer(
            &mut pairs
                .iter()
                .map(|(p, n)| point_to_plane_jacobian(&((p - c) / r), n)),
        );
        let eig = centred.symmetric_eigenvalues();
        let want = eig.min() / eig.max();
        let got = constraint_ratio(&pairs);
        assert!((got - want).abs() <= 1e-9 * want, "{got} vs {want}");
        assert!(want > 1e-3);
    }

    #[test]
    fn a_plane_is_degenerate_and_a_box_corner_is_not() {
        let mut plane = Vec::new();
        let mut corner = Vec::new();
        for i in 0..20 {
            for j in 0..20 {
                let (a, b) = (i as f64 * 1e-3, j as f64 * 1e-3);
                plane.push((Vec3::new(a, b, 0.2), Vec3::z()));
                corner.push((Vec3::new(a, b, 0.0), Vec3::z()));
                corner.push((Vec3::new(a, 0.0, b), Vec3::y()));
                corner.push((Vec3::new(0.0, a, b), Vec3::x()));
            }
        }
        assert!(constraint_ratio(&plane) < 1e-12);
        assert!(constraint_ratio(&corner) > 1e-2);
    }
}
