//! # f2e_eval: evaluation against ground truth
//!
//! | module | what it holds |
//! | --- | --- |
//! | [`umeyama`] | closed-form rigid alignment of point sets |
//! | [`trajectory_metrics`] | ATE and RPE as `evo_ape -a` / `evo_rpe` compute them, with timestamp association |
#![deny(missing_docs)]

pub mod trajectory_metrics;
pub mod umeyama;

pub use trajectory_metrics::{
    DEFAULT_MAX_DIFF_S, ErrorStats, TrajectoryMetrics, associate, ate, evaluate_trajectory,
    evaluate_trajectory_with, rpe,
};
pub use umeyama::umeyama_se3;
