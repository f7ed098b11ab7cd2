//! # f2e_pipeline: the stages composed
//!
//! | module | what it holds |
//! | --- | --- |
//! | [`trajectory`] | recording -> camera trajectory: clouds, initial guesses, registration, pose graph, calibration |
//! | [`eval`] | ATE/RPE (Umeyama alignment), evaluation against `groundtruth/` |
#![deny(missing_docs)]

pub use f2e_eval as eval;
pub mod trajectory;
