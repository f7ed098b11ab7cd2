//! One module per subcommand (each owned by the part of the toolkit it fronts).

pub mod batch;
pub mod capture;
pub mod config;
pub mod demo;
pub mod earplug;
pub mod eval;
pub mod eval_surface;
pub mod eval_trajectory;
pub mod info;
pub mod mesh;
pub mod mould;
pub mod reconstruct;
pub mod register;
pub mod robot_sim;
pub mod simulate;
pub mod trajectory;
