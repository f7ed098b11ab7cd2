//! Settings and result shared by every ICP variant.

use crate::error::RegisterError;
use crate::kernel::RobustKernel;
use f2e_geom::{Mat6, Se3};

/// Where generalized ICP takes each point's covariance from.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, serde::Serialize, serde::Deserialize)]
#[serde(rename_all = "kebab-case")]
pub enum GicpCovariance {
    /// From the point's `gicp_num_neighbors` nearest neighbours, regularised
    /// to a disc (Segal et al. 2009; Open3D).
    Neighbors,
    /// The same disc, across the normal the cloud already carries
    /// ([`crate::icp::covariances_from_normals`]): no neighbour search, and
    /// the cloud's normals (fitted over a radius, averaged by the voxel
    /// downsampling) are steadier than 20 neighbours' on noisy depth. Clouds
    /// without normals fall back to [`GicpCovariance::Neighbors`].
    #[default]
    Normals,
}

/// ICP settings (one scale; [`crate::RegistrationConfig`] chains scales).
#[derive(Clone, Debug, PartialEq, serde::Serialize, serde::Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct IcpConfig {
    /// Source points farther than this from their nearest target point are
    /// not correspondences, metres. Default 3 mm.
    pub max_correspondence_distance_m: f64,
    /// Gauss-Newton iterations at most. Default 30.
    pub max_iterations: usize,
    /// Converged when the translation step is below this, metres... Default
    /// 10 µm: far below what one pair of TrueDepth frames can resolve (about
    /// 0.3 mm, 0.3° for an ear), and loose enough that the hopping of nearest
    /// neighbours on noisy depth does not stop a good alignment from counting
    /// as converged (1 µm made about 7 % of good pairs fall back to global
    /// registration on simulated scans).
    pub translation_eps_m: f64,
    /// ...and the rotation step below this, radians. Default 10 µrad.
    pub rotation_eps_rad: f64,
    /// Also converged when, between two consecutive correspondence searches,
    /// the fitness changed by less than this... (Open3D's
    /// `ICPConvergenceCriteria::relative_fitness`). Default 1e-6 as in
    /// Open3D: on simulated scans it stops after 2-4 iterations instead of
    /// the ~8 the step thresholds alone take, with the same accuracy
    /// (`register_eval eval`). 0 turns it off.
    pub relative_fitness: f64,
    /// ...and the inlier RMSE by less than this, metres (Open3D's
    /// `relative_rmse`). Default 1e-6 (1 µm).
    pub relative_rmse_m: f64,
    /// Robust kernel on the geometric residual (metres). Default Huber, k = 1 mm.
    pub kernel: RobustKernel,
    /// Fewer inlier correspondences than this: not converged. Default 30.
    pub min_inliers: usize,
    /// A result whose constraint ratio ([`crate::information::constraint_ratio`])
    /// is below this is degenerate (e.g. a plane) and not converged. Default 1e-3.
    pub min_constraint_ratio: f64,
    /// GICP: neighbours of each point's covariance. Default 20.
    pub gicp_num_neighbors: usize,
    /// GICP: where each point's covariance comes from. Default
    /// [`GicpCovariance::Normals`] (Open3D fits them to neighbours:
    /// [`GicpCovariance::Neighbors`]).
    pub gicp_covariance: GicpCovariance,
    /// GICP: covariances are regularised to eigenvalues `(ε, 1, 1)` times the
    /// largest (Segal et al. 2009 plane model). Default 1e-3.
    pub gicp_epsilon: f64,
    /// Coloured ICP: weight λ of the geometric term, `1 − λ` for colour (Park
    /// et al. 2017; Open3D's `lambda_geometric`). Default 0.968.
    pub colored_lambda_geometric: f64,
    /// Coloured ICP: neighbours of the target colour-gradient fit, searched
    /// within twice `max_correspondence_distance_m` (Open3D). Default 30.
    pub colored_gradient_max_neighbors: usize,
}

impl Default for IcpConfig {
    fn default() -> Self {
        Self {
            max_correspondence_distance_m: 0.003,
            max_iterations: 30,
            translation_eps_m: 1e-5,
            rotation_eps_rad: 1e-5,
            relative_fitness: 1e-6,
            relative_rmse_m: 1e-6,
            kernel: RobustKernel::Huber { k: 0.001 },
            min_inliers: 30,
            min_constraint_ratio: 1e-3,
            gicp_num_neighbors: 20,
            gicp_covariance: GicpCovariance::Normals,
            gicp_epsilon: 1e-3,
            colored_lambda_geometric: 0.968,
            colored_gradient_max_neighbors: 30,
        }
    }
}

impl IcpConfig {
    /// Radius of the coloured-ICP gradient fit (derived, Open3D's choice).
    pub fn colored_gradient_radius_m(&self) -> f64 {
        2.0 * self.max_correspondence_distance_m
    }

    /// Checks ranges.
    pub fn validate(&self) -> Result<(), RegisterError> {
        let bad = |m: String| Err(RegisterError::InvalidConfig(m));
        if !(self.max_correspondence_distance_m > 0.0
            && self.max_correspondence_distance_m.is_finite())
        {
            return bad(format!(
                "ICP max_correspondence_distance_m {} must be > 0",
                self.max_correspondence_distance_m
            ));
        }
        if !(self.translation_eps_m >= 0.0
            && self.rotation_eps_rad >= 0.0
            && self.relative_fitness >= 0.0
            && self.relative_rmse_m >= 0.0)
        {
            return bad("ICP convergence thresholds must be >= 0".into());
        }
        if !(self.colored_lambda_geometric >= 0.0 && self.colored_lambda_geometric <= 1.0) {
            return bad(format!(
                "colored_lambda_geometric {} must be in [0, 1]",
                self.colored_lambda_geometric
            ));
        }
        if self.gicp_num_neighbors < 3 || !(self.gicp_epsilon > 0.0) {
            return bad("gicp_num_neighbors must be >= 3 and gicp_epsilon > 0".into());
        }
        self.kernel.validate().map_err(RegisterError::InvalidConfig)
    }
}

/// What an ICP run found.
#[derive(Clone, Debug, PartialEq)]
pub struct IcpResult {
    /// The refined transform.
    pub target_from_source: Se3,
    /// The step (or, if enabled, the change of fitness and RMSE) fell below
    /// the thresholds, enough inliers remained and the
    /// geometry constrains all six directions.
    pub converged: bool,
    /// The geometry leaves a direction unconstrained (a plane, a cylinder).
    pub degenerate: bool,
    /// Gauss-Newton iterations run.
    pub iterations: usize,
    /// Source points with a target point within the correspondence distance
    /// at the final transform.
    pub num_inliers: usize,
    /// `num_inliers / source points`.
    pub fitness: f64,
    /// RMS point-to-point distance of the inliers, metres (Open3D's `inlier_rmse`).
    pub rmse_m: f64,
    /// Point-to-plane information at the result (see [`crate::information`]).
    pub information: Mat6,
    /// Unit-free conditioning of `information` ([`crate::information::constraint_ratio`]).
    pub constraint_ratio: f64,
}
