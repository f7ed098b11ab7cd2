//! # f2e_register: frame-to-frame registration of TrueDepth clouds
//!
//! The green edges of the Fit2Ear pose graph: depth maps become oriented,
//! coloured clouds; pairs of clouds are aligned from scratch (FPFH + RANSAC)
//! or from a guess (ICP variants), and every result carries the 6x6
//! information matrix the pose graph weights its edge with. No I/O here.
//!
//! | module | what it holds |
//! | --- | --- |
//! | [`depth_to_cloud`] | back-projection, range/validity/flying-pixel filters, ROI crop, voxel downsampling, normals towards the camera, colour |
//! | [`fpfh`] | FPFH descriptors with Open3D's exact definition (3 x 11 bins) |
//! | [`matching`] | nearest-descriptor matching in 33-D (blocked brute force), mutual filter |
//! | [`kabsch`] | closed-form rigid fit of paired points |
//! | [`ransac`] | global registration: RANSAC with Open3D-style checkers, confidence-based termination |
//! | [`icp`] | point-to-plane ICP, generalized ICP, coloured ICP, one Gauss-Newton loop |
//! | [`kernel`] | robust kernels (Huber, Tukey, Cauchy, Geman-McClure) |
//! | [`information`] | the information-matrix convention, its Jacobian, the degeneracy test |
//! | [`pair`] | [`prepare`] + [`register_pair`]: the one-call helper for the pose graph |
//! | [`error`] | [`RegisterError`] |
//!
//! Conventions: `target_from_source` maps source coordinates into the target
//! frame; SI units; every random choice takes a seed; results are
//! deterministic for a seed regardless of the thread count.
#![deny(missing_docs)]
// `!(x > 0.0)` is how validation rejects NaN along with non-positive values.
#![allow(clippy::neg_cmp_op_on_partial_ord)]

pub mod depth_to_cloud;
pub mod error;
pub mod fpfh;
pub mod icp;
pub mod information;
pub mod kabsch;
pub mod kernel;
pub mod matching;
pub mod pair;
pub mod ransac;

pub use depth_to_cloud::{DepthToCloudConfig, PixelRoi, depth_to_cloud};
pub use error::RegisterError;
pub use fpfh::{FPFH_DIM, Fpfh, FpfhConfig, compute_fpfh};
pub use icp::{GicpCovariance, IcpConfig, IcpResult, colored_icp, gicp, icp_point_to_plane};
pub use kernel::RobustKernel;
pub use matching::match_features;
pub use pair::{
    IcpLevel, LocalMethod, PairResult, PreparedCloud, RegistrationConfig, prepare, register_pair,
    register_pair_from_close_guess,
};
pub use ransac::{CorrespondenceCheckers, GlobalResult, RansacConfig, ransac_fpfh};
