//! `fit2ear robot-sim`.
/// Arguments of this subcommand (not implemented yet).
#[derive(clap::Args, Debug)]
pub struct RobotSimArgs {
    /// Free arguments.
    pub args: Vec<String>,
}

/// Runs the subcommand.
pub fn run(_args: RobotSimArgs) -> anyhow::Result<()> {
    anyhow::bail!("this subcommand is not implemented yet")
}
