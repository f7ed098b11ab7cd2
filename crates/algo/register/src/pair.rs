//! The one-call helper the pose graph uses: prepare each cloud once (index,
//! normals, features, a coarse-to-fine pyramid), then register pairs —
//! globally (FPFH + RANSAC, then ICP) or from a guess (ICP, with a sanity
//! check that falls back to global registration).

use crate::error::RegisterError;
use crate::fpfh::{Fpfh, FpfhConfig, compute_fpfh};
use crate::icp::{
    Covariances, IcpConfig, IcpResult, color_gradients, colored_icp_with, covariances_for,
    gicp_with, icp_point_to_plane_with_index,
};
use crate::ransac::{GlobalResult, RansacConfig, ransac_fpfh};
use f2e_geom::{
    KdTree, LazyKdTree, Mat6, NormalConfig, PointCloud, Se3, Vec3, estimate_normals_indexed,
    orient_normals_towards, voxel_downsample,
};
use std::sync::OnceLock;

/// The local refinement used by [`register_pair`].
#[derive(Clone, Copy, Debug, PartialEq, Eq, serde::Serialize, serde::Deserialize)]
#[serde(rename_all = "kebab-case")]
pub enum LocalMethod {
    /// [`crate::icp_point_to_plane`].
    PointToPlane,
    /// [`crate::gicp`].
    Gicp,
    /// [`crate::colored_icp`] (needs colours; falls back to point-to-plane without).
    Colored,
}

/// One scale of the coarse-to-fine ICP schedule.
#[derive(Clone, Copy, Debug, PartialEq, serde::Serialize, serde::Deserialize)]
#[serde(deny_unknown_fields)]
pub struct IcpLevel {
    /// Downsample the prepared cloud to this voxel edge, metres; 0 uses it as is.
    pub voxel_size_m: f64,
    /// Correspondence gate at this scale, metres.
    pub max_correspondence_distance_m: f64,
    /// Iterations at this scale.
    pub max_iterations: usize,
}

/// Everything [`prepare`] and [`register_pair`] need.
#[derive(Clone, Debug, PartialEq, serde::Serialize, serde::Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct RegistrationConfig {
    /// Normals for clouds that arrive without them (oriented towards the
    /// origin, i.e. the camera of a camera-frame cloud).
    pub normal: NormalConfig,
    /// Descriptors for global registration.
    pub fpfh: FpfhConfig,
    /// Global registration.
    pub ransac: RansacConfig,
    /// Local registration; each level overrides its distance and iterations.
    pub icp: IcpConfig,
    /// Coarse-to-fine schedule, coarsest first. Default: 2 mm voxels with a
    /// 4 mm gate, then the prepared cloud with a 2 mm gate.
    pub levels: Vec<IcpLevel>,
    /// The local method. Default generalized ICP with the covariances from
    /// the clouds' normals ([`IcpConfig::gicp_covariance`]): point-to-plane
    /// ICP of 1 mm-voxel ear clouds makes the camera trajectory 0.03-0.28 %
    /// too large (0.16 % with no depth noise at all), generalized ICP about
    /// a fifth of that. On the 32 simulated recordings of subjects 1-4 the
    /// camera ATE median went 0.145 -> 0.114 mm on robot scans (13 of 16
    /// better) and 0.188 -> 0.141 mm free-hand (11 of 16), for 13-28 % more
    /// trajectory time (`bench/robustness/RESULTS.md`).
    pub method: LocalMethod,
    /// A local result with a lower fitness is not trusted. Default 0.3.
    pub min_fitness: f64,
    /// A local result with a higher inlier RMSE is not trusted, metres. Default 1 mm.
    pub max_rmse_m: f64,
    /// If local registration from a guess is not trusted, try global. Default true.
    pub fallback_to_global: bool,
    /// Allow global registration (FPFH + RANSAC). The features of a cloud are
    /// computed the first time a pair needs them and kept, so a pose graph
    /// whose guesses all hold pays nothing for them. Default true.
    pub compute_features: bool,
}

impl Default for RegistrationConfig {
    fn default() -> Self {
        Self {
            normal: NormalConfig::default(),
            fpfh: FpfhConfig::default(),
            ransac: RansacConfig::default(),
            icp: IcpConfig::default(),
            levels: vec![
                IcpLevel {
                    voxel_size_m: 0.002,
                    max_correspondence_distance_m: 0.004,
                    max_iterations: 15,
                },
                IcpLevel {
                    voxel_size_m: 0.0,
                    max_correspondence_distance_m: 0.002,
                    max_iterations: 30,
                },
            ],
            method: LocalMethod::Gicp,
            min_fitness: 0.3,
            max_rmse_m: 0.001,
            fallback_to_global: true,
            compute_features: true,
        }
    }
}

/// One pyramid level of a prepared cloud. Its k-d tree is built on first
/// use: ICP searches a grid it builds per run and only falls back to the
/// tree when a cloud does not suit one, so most levels never need it
/// (building the trees eagerly was a tenth of a recording's trajectory time).
#[derive(Debug)]
struct Level {
    cloud: PointCloud,
    tree: OnceLock<KdTree>,
    covariances: Option<Covariances>,
    gradients: Option<Vec<Vec3>>,
}

/// A cloud ready for registration: normals, features (on first use) and the
/// pyramid, computed once and reused for every pair it takes part in.
#[derive(Debug)]
pub struct PreparedCloud {
    cloud: PointCloud,
    /// FPFH, computed on first use (see [`PreparedCloud::features`]).
    fpfh: OnceLock<Fpfh>,
    levels: Vec<Level>,
}

impl Level {
    fn index(&self) -> LazyKdTree<'_> {
        LazyKdTree::new(&self.cloud.points, &self.tree)
    }
}

impl PreparedCloud {
    /// The cloud (with normals).
    pub fn cloud(&self) -> &PointCloud {
        &self.cloud
    }

    /// Its FPFH descriptors, if already computed.
    pub fn fpfh(&self) -> Option<&Fpfh> {
        self.fpfh.get()
    }

    /// Its FPFH descriptors, computed with `config` on the first call and
    /// cached (thread-safe; concurrent first calls may both compute, one
    /// result is kept).
    pub fn features(&self, config: &FpfhConfig) -> Result<&Fpfh, RegisterError> {
        if let Some(f) = self.fpfh.get() {
            return Ok(f);
        }
        let f = compute_fpfh(&self.cloud, config)?;
        Ok(self.fpfh.get_or_init(|| f))
    }
}

/// Prepares `cloud` (in any frame; normals are estimated and oriented towards
/// the origin if missing) for [`register_pair`].
pub fn prepare(
    mut cloud: PointCloud,
    config: &RegistrationConfig,
) -> Result<PreparedCloud, RegisterError> {
    if cloud.len() < 3 {
        return Err(RegisterError::TooFewPoints {
            what: "cloud to prepare",
            got: cloud.len(),
            needed: 3,
        });
    }
    cloud.validate()?;
    config.icp.validate()?;
    if config.levels.is_empty() {
        return Err(RegisterError::InvalidConfig(
            "registration needs at least one ICP level".into(),
        ));
    }
    if cloud.normals.is_none() {
        let mut n = estimate_normals_indexed(&cloud, &config.normal);
        orient_normals_towards(&cloud.points, &mut n, &Vec3::zeros());
        cloud.normals = Some(n);
    }
    config.fpfh.validate()?;
    let levels = config
        .levels
        .iter()
        .map(|l| prepare_level(&cloud, l, config))
        .collect::<Result<_, _>>()?;
    Ok(PreparedCloud {
        cloud,
        fpfh: OnceLock::new(),
        levels,
    })
}

fn prepare_level(
    cloud: &PointCloud,
    level: &IcpLevel,
    config: &RegistrationConfig,
) -> Result<Level, RegisterError> {
    let cloud = if level.voxel_size_m > 0.0 {
        voxel_downsample(cloud, level.voxel_size_m)?
    } else {
        cloud.clone()
    };
    let tree = OnceLock::new();
    let index = LazyKdTree::new(&cloud.points, &tree);
    let covariances =
        (config.method == LocalMethod::Gicp).then(|| covariances_for(&cloud, &index, &config.icp));
    let gradients = if config.method == LocalMethod::Colored && cloud.colors.is_some() {
        Some(color_gradients(
            &cloud,
            &index,
            2.0 * level.max_correspondence_distance_m,
            config.icp.colored_gradient_max_neighbors,
        )?)
    } else {
        None
    };
    Ok(Level {
        cloud,
        tree,
        covariances,
        gradients,
    })
}

/// What [`register_pair`] found: a pose-graph edge.
#[derive(Clone, Debug, PartialEq)]
pub struct PairResult {
    /// Maps source coordinates into the target frame.
    pub target_from_source: Se3,
    /// Point-to-plane information (convention in [`crate::information`]).
    pub information: Mat6,
    /// Inlier source points over all source points, finest level.
    pub fitness: f64,
    /// Inlier RMS distance, metres.
    pub rmse_m: f64,
    /// ICP converged, the geometry is not degenerate and the fitness and
    /// RMSE pass the sanity thresholds: safe to use as an edge.
    pub converged: bool,
    /// Global registration produced the starting point.
    pub used_global: bool,
    /// Inliers over the smaller cloud's size: the overlap of the two views.
    pub overlap: f64,
    /// Inlier count at the finest level.
    pub num_inliers: usize,
    /// ICP iterations over all levels.
    pub iterations: usize,
    /// The geometry leaves a direction unconstrained.
    pub degenerate: bool,
    /// The global stage's result, when it ran.
    pub global: Option<GlobalResult>,
}

/// Registers `source` onto `target`. `guess: None` runs FPFH + RANSAC then
/// ICP; `Some(target_from_source)` runs ICP from it, and if the result fails
/// the sanity check (and `fallback_to_global`), global registration too,
/// keeping the better of the two.
pub fn register_pair(
    source: &PreparedCloud,
    target: &PreparedCloud,
    guess: Option<&Se3>,
    config: &RegistrationConfig,
) -> Result<PairResult, RegisterError> {
    check_levels(source, target, config)?;
    match guess {
        Some(g) => {
            let local = refine(source, target, g, 0, config)?;
            let first = finish(source, target, local, false, None, config);
            if first.converged || !config.fallback_to_global || !config.compute_features {
                return Ok(first);
            }
            let second = global_then_local(source, target, config)?;
            Ok(
                if second.converged && (!first.converged || second.fitness > first.fitness) {
                    second
                } else {
                    first
                },
            )
        }
        None => global_then_local(source, target, config),
    }
}

/// [`register_pair`] from a guess known to be within the finest level's
/// correspondence distance of the truth (e.g. from the arm's kinematics, or
/// from a registration chain a few frames long): ICP at the finest level
/// alone; if that does not converge, [`register_pair`] from the same guess
/// (the whole coarse-to-fine schedule, then global registration if allowed).
/// On simulated scans the coarse level of such pairs only repeated what the
/// fine level finds (the pose graph's group pairs: camera ATE within
/// 0.008 mm over 32 recordings).
pub fn register_pair_from_close_guess(
    source: &PreparedCloud,
    target: &PreparedCloud,
    guess: &Se3,
    config: &RegistrationConfig,
) -> Result<PairResult, RegisterError> {
    check_levels(source, target, config)?;
    let finest = config.levels.len().saturating_sub(1);
    let local = refine(source, target, guess, finest, config)?;
    let fine = finish(source, target, local, false, None, config);
    if fine.converged {
        return Ok(fine);
    }
    register_pair(source, target, Some(guess), config)
}

/// Both clouds were prepared with `config`'s ICP levels.
fn check_levels(
    source: &PreparedCloud,
    target: &PreparedCloud,
    config: &RegistrationConfig,
) -> Result<(), RegisterError> {
    if source.levels.len() != config.levels.len() || target.levels.len() != config.levels.len() {
        return Err(RegisterError::InvalidConfig(
            "clouds were prepared with a different number of ICP levels".into(),
        ));
    }
    Ok(())
}

fn global_then_local(
    source: &PreparedCloud,
    target: &PreparedCloud,
    config: &RegistrationConfig,
) -> Result<PairResult, RegisterError> {
    if !config.compute_features {
        return Err(RegisterError::InvalidConfig(
            "global registration needs compute_features = true".into(),
        ));
    }
    let (fs, ft) = (
        source.features(&config.fpfh)?,
        target.features(&config.fpfh)?,
    );
    let global = ransac_fpfh(&source.cloud, fs, &target.cloud, ft, &config.ransac)?;
    let local = refine(source, target, &global.target_from_source, 0, config)?;
    Ok(finish(source, target, local, true, Some(global), config))
}

/// Runs the ICP schedule coarse to fine from level `first_level`; returns
/// the finest result and the total iteration count.
fn refine(
    source: &PreparedCloud,
    target: &PreparedCloud,
    start: &Se3,
    first_level: usize,
    config: &RegistrationConfig,
) -> Result<(IcpResult, usize), RegisterError> {
    let mut current = *start;
    let mut total = 0;
    let mut last = None;
    for (k, level) in config.levels.iter().enumerate().skip(first_level) {
        let icp = IcpConfig {
            max_correspondence_distance_m: level.max_correspondence_distance_m,
            max_iterations: level.max_iterations,
            ..config.icp.clone()
        };
        let (s, t) = (&source.levels[k], &target.levels[k]);
        let result = match (config.method, &s.covariances, &t.covariances, &t.gradients) {
            (LocalMethod::Gicp, Some(cs), Some(ct), _) => {
                gicp_with(&s.cloud, cs, &t.cloud, ct, &t.index(), &current, &icp)?
            }
            (LocalMethod::Colored, _, _, Some(grad)) if s.cloud.colors.is_some() => {
                colored_icp_with(&s.cloud, &t.cloud, grad, &t.index(), &current, &icp)?
            }
            _ => icp_point_to_plane_with_index(&s.cloud, &t.cloud, &t.index(), &current, &icp)?,
        };
        total += result.iterations;
        current = result.target_from_source;
        last = Some(result);
    }
    last.map(|r| (r, total)).ok_or_else(|| {
        RegisterError::InvalidConfig("registration needs at least one ICP level".into())
    })
}

fn finish(
    source: &PreparedCloud,
    target: &PreparedCloud,
    (local, iterations): (IcpResult, usize),
    used_global: bool,
    global: Option<GlobalResult>,
    config: &RegistrationConfig,
) -> PairResult {
    let smaller = source
        .levels
        .last()
        .map_or(1, |l| l.cloud.len())
        .min(target.levels.last().map_or(1, |l| l.cloud.len()));
    let sane = local.fitness >= config.min_fitness && local.rmse_m <= config.max_rmse_m;
    PairResult {
        target_from_source: local.target_from_source,
        information: local.information,
        fitness: local.fitness,
        rmse_m: local.rmse_m,
        converged: local.converged && sane,
        used_global,
        overlap: local.num_inliers as f64 / smaller.max(1) as f64,
        num_inliers: local.num_inliers,
        iterations,
        degenerate: local.degenerate,
        global,
    }
}
