//! Local registration from an initial guess: point-to-plane ICP,
//! generalized ICP and coloured ICP, sharing one Gauss-Newton loop.
//!
//! Every variant linearises its residuals with respect to a LEFT
//! perturbation `T = exp(δ) · T̂` of `target_from_source`, `δ = [ρ; φ]`, so
//! the 6x6 systems and the reported information matrix share one convention
//! (see [`crate::information`]).

mod colored;
mod config;
mod engine;
mod gicp;
mod point_to_plane;

pub use colored::{color_gradients, colored_icp, colored_icp_with};
pub use config::{GicpCovariance, IcpConfig, IcpResult};
pub use gicp::{
    Covariances, covariances_for, covariances_from_normals, estimate_covariances, gicp, gicp_with,
};
pub use point_to_plane::{icp_point_to_plane, icp_point_to_plane_with_index};
