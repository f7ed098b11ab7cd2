//! # f2e_pipeline: the stages composed
//!
//! The CLI and the capture server call these; each stage's algorithm lives
//! in its own crate, this one only wires them.
//!
//! | module | what it holds |
//! | --- | --- |
//! | [`config`] | [`Config`]: every stage's config nested, TOML in and out |
//! | [`trajectory`] | recording -> camera trajectory: clouds, initial guesses, registration, pose graph, calibration |
//! | [`reconstruct`] | [`reconstruct()`]: recording -> trajectory, ear model, earplug, summary and report, written atomically |
//! | [`evaluate`] | metrics of a reconstruction against `groundtruth/` |
//! | [`report`] | the self-contained `report.html` (SVG plots, WebGL viewer) |
//! | [`progress`] | the [`Progress`] trait front ends implement |
//! | [`output_dir`] | staging folders that appear atomically |
//! | [`eval`] | re-export of `f2e_eval` (ATE/RPE) |
#![deny(missing_docs)]

pub mod config;
pub mod error;
pub mod evaluate;
pub mod output_dir;
pub mod progress;
pub mod reconstruct;
pub mod report;
pub mod trajectory;

pub use config::Config;
pub use error::PipelineError;
pub use f2e_eval as eval;
pub use progress::{NoProgress, Progress};
pub use reconstruct::{ReconstructSummary, reconstruct};
