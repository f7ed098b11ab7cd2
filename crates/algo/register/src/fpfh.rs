//! Fast Point Feature Histograms (Rusu et al. 2009) with Open3D's exact
//! definition, so our features compare one-to-one with
//! `open3d.pipelines.registration.compute_fpfh_feature`.
//!
//! Open3D's variant (`pipelines/registration/Feature.cpp`, 0.20):
//! * neighbourhoods come from a hybrid search (at most `max_neighbors`
//!   nearest within `radius_m`, the query point itself included and skipped);
//! * SPFH: 3 x 11 bins of `(θ, α, φ)` per point, each neighbour adding
//!   `100 / (k - 1)`;
//! * FPFH: the SPFH of the point plus the neighbours' SPFH weighted by
//!   `1 / d²` (squared distance), each 11-bin block rescaled to sum to 100.

use crate::error::RegisterError;
use f2e_geom::{DenseGrid, KdTree, NearestNeighbors, Neighbor, PointCloud, Vec3, cmp_neighbors};
use rayon::prelude::*;
use std::f64::consts::PI;

/// Number of histogram bins: 3 angle features x 11 bins.
pub const FPFH_DIM: usize = 33;

/// One 33-bin FPFH descriptor per point, in point order.
#[derive(Clone, Debug, Default, PartialEq)]
pub struct Fpfh(pub Vec<[f32; FPFH_DIM]>);

impl Fpfh {
    /// Number of descriptors.
    pub fn len(&self) -> usize {
        self.0.len()
    }

    /// Whether there are no descriptors.
    pub fn is_empty(&self) -> bool {
        self.0.is_empty()
    }
}

/// Neighbourhood of the descriptor (Open3D `KDTreeSearchParamHybrid`).
#[derive(Clone, Copy, Debug, PartialEq, serde::Serialize, serde::Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct FpfhConfig {
    /// Search radius, metres. Default 5 mm (5 voxels of 1 mm, as in Open3D's
    /// global registration tutorial).
    pub radius_m: f64,
    /// At most this many neighbours, the point itself included. Default 100.
    pub max_neighbors: usize,
}

impl Default for FpfhConfig {
    fn default() -> Self {
        Self {
            radius_m: 0.005,
            max_neighbors: 100,
        }
    }
}

impl FpfhConfig {
    /// Checks a positive, finite radius and at least two neighbours.
    pub fn validate(&self) -> Result<(), RegisterError> {
        if !(self.radius_m > 0.0 && self.radius_m.is_finite()) || self.max_neighbors < 2 {
            return Err(RegisterError::InvalidConfig(format!(
                "FPFH radius {} m must be > 0 and max_neighbors {} >= 2",
                self.radius_m, self.max_neighbors
            )));
        }
        Ok(())
    }
}

/// FPFH of every point of `cloud`, which must carry normals. The
/// neighbourhoods come from a [`DenseGrid`] with cells of the feature radius
/// when the cloud suits one (a depth frame's does), else a [`KdTree`]: the
/// same neighbours either way.
pub fn compute_fpfh(cloud: &PointCloud, config: &FpfhConfig) -> Result<Fpfh, RegisterError> {
    check_input(cloud, config)?;
    match DenseGrid::new(&cloud.points, config.radius_m) {
        Some(grid) => compute_fpfh_with_index(cloud, &grid, config),
        None => compute_fpfh_with_index(cloud, &KdTree::new(&cloud.points), config),
    }
}

/// [`compute_fpfh`] with a prebuilt index over `cloud.points`.
pub fn compute_fpfh_with_index(
    cloud: &PointCloud,
    index: &impl NearestNeighbors,
    config: &FpfhConfig,
) -> Result<Fpfh, RegisterError> {
    check_input(cloud, config)?;
    let normals = cloud
        .normals
        .as_deref()
        .ok_or(RegisterError::MissingNormals("cloud for FPFH"))?;
    let points = &cloud.points;
    // One neighbourhood search per point, shared by both passes: Open3D's
    // hybrid search, the nearest `max_neighbors` within the radius (ties to
    // the lower index), with the nearest one first (the point itself, which
    // both passes skip). The rest need no order: each SPFH bin adds equal
    // increments, and the FPFH's weighted sums only change in the last bits.
    let neighborhoods: Vec<Vec<Neighbor>> = points
        .par_iter()
        .map(|p| {
            let mut out = Vec::with_capacity(config.max_neighbors);
            index.radius_unsorted(p, config.radius_m, &mut out);
            if out.len() > config.max_neighbors {
                out.select_nth_unstable_by(config.max_neighbors - 1, cmp_neighbors);
                out.truncate(config.max_neighbors);
            }
            if let Some(first) = (0..out.len()).min_by(|&a, &b| cmp_neighbors(&out[a], &out[b])) {
                out.swap(0, first);
            }
            out
        })
        .collect();
    let spfh: Vec<[f64; FPFH_DIM]> = (0..points.len())
        .into_par_iter()
        .map(|i| spfh_of(i, &neighborhoods[i], points, normals))
        .collect();
    let fpfh: Vec<_> = (0..points.len())
        .into_par_iter()
        .map(|i| fpfh_of(i, &neighborhoods[i], &spfh))
        .collect();
    Ok(Fpfh(fpfh))
}

fn check_input(cloud: &PointCloud, config: &FpfhConfig) -> Result<(), RegisterError> {
    config.validate()?;
    if cloud.is_empty() {
        return Err(RegisterError::Empty("cloud for FPFH"));
    }
    if cloud.normals.is_none() {
        return Err(RegisterError::MissingNormals("cloud for FPFH"));
    }
    cloud.validate()?;
    Ok(())
}

/// Open3D's `ComputePairFeatures`: `(θ, α, φ, d)` of the Darboux frame of a
/// point pair; zeros for coincident points or a degenerate frame.
#[cfg(test)]
fn pair_features(p1: &Vec3, n1: &Vec3, p2: &Vec3, n2: &Vec3) -> [f64; 4] {
    match darboux(p1, n1, p2, n2) {
        Some(f) => [
            f.theta_sin.atan2(f.theta_cos),
            f.alpha,
            f.phi,
            (p2 - p1).norm(),
        ],
        None => [0.0; 4],
    }
}

/// The angle features of Open3D's `ComputePairFeatures` with θ left as the
/// two arguments of its `atan2` (the SPFH bins no distance).
struct PairFeatures {
    /// `θ = atan2(theta_sin, theta_cos)`.
    theta_sin: f64,
    theta_cos: f64,
    alpha: f64,
    phi: f64,
}

/// The Darboux frame's features of a point pair; `None` for coincident
/// points or a degenerate frame (Open3D's zeros).
#[inline(always)]
fn darboux(p1: &Vec3, n1: &Vec3, p2: &Vec3, n2: &Vec3) -> Option<PairFeatures> {
    let mut dp2p1 = p2 - p1;
    let d = dp2p1.norm();
    if d == 0.0 {
        return None;
    }
    let (mut n1c, mut n2c) = (*n1, *n2);
    let angle1 = n1c.dot(&dp2p1) / d;
    let angle2 = n2c.dot(&dp2p1) / d;
    let phi;
    // Open3D's `acos(|angle1|) > acos(|angle2|)` without the two acos: acos
    // is decreasing, and is NaN (comparison false) above 1.
    let (a1, a2) = (angle1.abs(), angle2.abs());
    if a1 < a2 && a2 <= 1.0 {
        n1c = *n2;
        n2c = *n1;
        dp2p1 = -dp2p1;
        phi = -angle2;
    } else {
        phi = angle1;
    }
    let v = dp2p1.cross(&n1c);
    let v_norm = v.norm();
    if v_norm == 0.0 {
        return None;
    }
    let v = v / v_norm;
    let w = n1c.cross(&v);
    Some(PairFeatures {
        theta_sin: w.dot(&n2c),
        theta_cos: n1c.dot(&n2c),
        alpha: v.dot(&n2c),
        phi,
    })
}

/// A monotone stand-in for `atan2(y, x)` on `(−π, π]`: from −2 (at −π)
/// through 0 (at 0) to 2 (at π), the sign of a zero `y` kept as `atan2`
/// keeps it. NaN for `x = y = 0`.
#[inline(always)]
fn pseudo_angle(y: f64, x: f64) -> f64 {
    (1.0 - x / (x.abs() + y.abs())).copysign(y)
}

/// The pseudo-angles of the 10 inner edges of the 11 θ bins over `[−π, π]`.
static THETA_EDGES: std::sync::LazyLock<[f64; 10]> = std::sync::LazyLock::new(|| {
    std::array::from_fn(|k| {
        let edge = -PI + (k + 1) as f64 * 2.0 * PI / 11.0;
        pseudo_angle(edge.sin(), edge.cos())
    })
});

/// `bin(atan2(y, x), −π, 2π)` without the `atan2`: the θ bins' edges
/// compared in pseudo-angle (a third of the SPFH's time went into `atan2`).
/// The same bin but within rounding of an edge.
#[inline(always)]
fn theta_bin(y: f64, x: f64, edges: &[f64; 10]) -> usize {
    if x == 0.0 && y == 0.0 {
        return bin(y.atan2(x), -PI, 2.0 * PI);
    }
    let p = pseudo_angle(y, x);
    edges.iter().map(|&e| usize::from(p >= e)).sum()
}

/// Bin of a value in `[lo, lo + span]` among 11, clamped as in Open3D.
fn bin(value: f64, lo: f64, span: f64) -> usize {
    // Truncation, not floor: the two differ only below 0, which clamps to 0
    // either way (NaN too: both give bin 0).
    ((11.0 * (value - lo) / span) as i64).clamp(0, 10) as usize
}

/// The simplified point feature histogram of point `i` (Open3D `ComputeSPFHFeature`).
fn spfh_of(i: usize, nbrs: &[Neighbor], points: &[Vec3], normals: &[Vec3]) -> [f64; FPFH_DIM] {
    let mut h = [0.0; FPFH_DIM];
    if nbrs.len() <= 1 {
        return h;
    }
    let incr = 100.0 / (nbrs.len() - 1) as f64;
    let edges = &*THETA_EDGES;
    for nb in &nbrs[1..] {
        let bins = match darboux(
            &points[i],
            &normals[i],
            &points[nb.index],
            &normals[nb.index],
        ) {
            Some(f) => [
                theta_bin(f.theta_sin, f.theta_cos, edges),
                bin(f.alpha, -1.0, 2.0),
                bin(f.phi, -1.0, 2.0),
            ],
            // Open3D's zero features.
            None => [
                bin(0.0, -PI, 2.0 * PI),
                bin(0.0, -1.0, 2.0),
                bin(0.0, -1.0, 2.0),
            ],
        };
        h[bins[0]] += incr;
        h[11 + bins[1]] += incr;
        h[22 + bins[2]] += incr;
    }
    h
}

/// The FPFH of point `i` from its neighbours' SPFH (Open3D `ComputeFPFHFeature`).
fn fpfh_of(i: usize, nbrs: &[Neighbor], spfh: &[[f64; FPFH_DIM]]) -> [f32; FPFH_DIM] {
    let mut f = [0.0f64; FPFH_DIM];
    if nbrs.len() <= 1 {
        return [0.0; FPFH_DIM];
    }
    let mut sum = [0.0f64; 3];
    for nb in &nbrs[1..] {
        if nb.distance_sq == 0.0 {
            continue;
        }
        let w = 1.0 / nb.distance_sq;
        for (b, (fb, sb)) in f
            .chunks_exact_mut(11)
            .zip(spfh[nb.index].chunks_exact(11))
            .enumerate()
        {
            for (fj, s) in fb.iter_mut().zip(sb) {
                let val = s * w;
                sum[b] += val;
                *fj += val;
            }
        }
    }
    for s in &mut sum {
        if *s != 0.0 {
            *s = 100.0 / *s;
        }
    }
    let mut out = [0.0f32; FPFH_DIM];
    for j in 0..FPFH_DIM {
        out[j] = (f[j] * sum[j / 11] + spfh[i][j]) as f32;
    }
    out
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn pair_features_of_a_known_pair() {
        // Two points along x with normals z and a normal tilted about x.
        let t = 0.3f64;
        let f = pair_features(
            &Vec3::zeros(),
            &Vec3::z(),
            &Vec3::new(1.0, 0.0, 0.0),
            &Vec3::new(0.0, -t.sin(), t.cos()),
        );
        // u = n1 = z, v = d x u = x x z = -y, w = u x v = z x -y = x.
        assert!((f[1] - t.sin()).abs() < 1e-12, "alpha {}", f[1]);
        assert!(f[2].abs() < 1e-12, "phi {}", f[2]);
        assert!(
            (f[0] - 0.0f64.atan2(t.cos())).abs() < 1e-12,
            "theta {}",
            f[0]
        );
        assert_eq!(f[3], 1.0);
        assert_eq!(
            pair_features(&Vec3::zeros(), &Vec3::z(), &Vec3::zeros(), &Vec3::z()),
            [0.0; 4]
        );
    }

    #[test]
    fn blocks_sum_to_two_hundred_and_rigid_motion_is_invariant() {
        let mut pts = Vec::new();
        for i in 0..30 {
            for j in 0..30 {
                let (x, y) = (i as f64 * 1e-3, j as f64 * 1e-3);
                pts.push(Vec3::new(x, y, 0.2 + 3.0 * (x * x + 0.5 * y * y)));
            }
        }
        let mut cloud = PointCloud::from_points(pts);
        let tree = KdTree::new(&cloud.points);
        let mut n = f2e_geom::estimate_normals(&cloud, &tree, &Default::default());
        f2e_geom::orient_normals_towards(&cloud.points, &mut n, &Vec3::zeros());
        cloud.normals = Some(n);
        let f = compute_fpfh(&cloud, &FpfhConfig::default()).unwrap();
        for h in &f.0 {
            for b in 0..3 {
                let s: f32 = h[11 * b..11 * b + 11].iter().sum();
                assert!((s - 200.0).abs() < 1e-3, "block sum {s}");
            }
        }
        let moved = cloud.transformed(&f2e_geom::Se3::exp(&f2e_geom::Vec6::new(
            0.01, -0.02, 0.03, 0.3, -0.2, 0.5,
        )));
        let g = compute_fpfh(&moved, &FpfhConfig::default()).unwrap();
        for (a, b) in f.0.iter().zip(&g.0) {
            for (x, y) in a.iter().zip(b) {
                assert!((x - y).abs() < 1e-2, "{x} vs {y}");
            }
        }
    }

    #[test]
    fn theta_bins_match_atan2_bins() {
        // A deterministic spread of directions, the axes and signed zeros:
        // the same bin as Open3D's `atan2` then truncation.
        let mut state = 0x9e37_79b9_7f4a_7c15u64;
        let mut next = || {
            state = state
                .wrapping_mul(6364136223846793005)
                .wrapping_add(1442695040888963407);
            (state >> 11) as f64 / (1u64 << 53) as f64 * 2.0 - 1.0
        };
        let mut cases: Vec<(f64, f64)> = (0..200_000).map(|_| (next(), next())).collect();
        for y in [0.0, -0.0, 1.0, -1.0, 1e-300, -1e-300] {
            for x in [0.0, -0.0, 1.0, -1.0, 1e-300, -1e-300] {
                cases.push((y, x));
            }
        }
        let edges = &*THETA_EDGES;
        for (y, x) in cases {
            assert_eq!(
                theta_bin(y, x, edges),
                bin(y.atan2(x), -PI, 2.0 * PI),
                "atan2({y}, {x})"
            );
        }
        // On an edge's own direction either neighbouring bin is right (both
        // sides round).
        for k in 1..11 {
            let edge = -PI + k as f64 * 2.0 * PI / 11.0;
            let b = theta_bin(edge.sin(), edge.cos(), edges);
            assert!(b == k || b + 1 == k, "edge {k}: bin {b}");
        }
    }

    #[test]
    fn needs_normals_and_points() {
        let c = PointCloud::from_points(vec![Vec3::zeros()]);
        assert_eq!(
            compute_fpfh(&c, &FpfhConfig::default()),
            Err(RegisterError::MissingNormals("cloud for FPFH"))
        );
        assert!(compute_fpfh(&PointCloud::default(), &FpfhConfig::default()).is_err());
    }
}
