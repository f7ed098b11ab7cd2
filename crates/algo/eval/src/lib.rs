//! # f2e_eval: evaluation against ground truth
//!
//! | module | what it holds |
//! | --- | --- |
//! | [`trajectory_metrics`] | ATE and RPE as `evo_ape -a` / `evo_rpe` compute them, with timestamp association |
//! | [`scene_alignment`] | the rigid alignment that superimposes what the cameras see, for surface metrics |
#![deny(missing_docs)]

pub mod scene_alignment;
pub mod trajectory_metrics;

pub use f2e_geom::alignment::umeyama_se3;
pub use scene_alignment::scene_alignment;
pub use trajectory_metrics::{
    DEFAULT_MAX_DIFF_S, ErrorStats, TrajectoryMetrics, associate, ate, evaluate_trajectory,
    evaluate_trajectory_with, rpe,
};
