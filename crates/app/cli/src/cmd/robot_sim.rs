//! `fit2ear robot-sim`: a simulated Niryo Ned on the robot's TCP protocol.

use crate::stdout::outln;
use std::sync::Arc;

/// Arguments of `fit2ear robot-sim`.
#[derive(clap::Args, Debug)]
pub struct RobotSimArgs {
    /// Address to listen on (a real Ned listens on port 40001).
    #[arg(long, default_value = "127.0.0.1:40001")]
    pub bind: String,
    /// Simulate a Ned2 instead of a Ned.
    #[arg(long)]
    pub ned2: bool,
    /// Wall seconds per simulated motion second (0: moves are instant).
    #[arg(long, default_value_t = 1.0)]
    pub time_scale: f64,
    /// Start calibrated (otherwise `CALIBRATE` is needed before moving, as on the real arm).
    #[arg(long)]
    pub calibrated: bool,
}

/// Runs the subcommand (until killed).
pub fn run(args: RobotSimArgs) -> anyhow::Result<()> {
    let model = if args.ned2 {
        f2e_robot::RobotModel::Ned2
    } else {
        f2e_robot::RobotModel::Ned
    };
    let config = f2e_niryo::SimRobotConfig {
        motion_time_scale: args.time_scale,
        start_uncalibrated: !args.calibrated,
        ..Default::default()
    };
    let sim = f2e_niryo::SimRobot::bind(&args.bind, Arc::new(model), config)?;
    outln!("robot-sim: {model:?} listening on {}", sim.local_addr()?);
    sim.serve();
    Ok(())
}
