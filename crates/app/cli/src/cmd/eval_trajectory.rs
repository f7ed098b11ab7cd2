//! `fit2ear eval-trajectory`.
/// Arguments of this subcommand (not implemented yet).
#[derive(clap::Args, Debug)]
pub struct EvalTrajectoryArgs {
    /// Free arguments.
    pub args: Vec<String>,
}

/// Runs the subcommand.
pub fn run(_args: EvalTrajectoryArgs) -> anyhow::Result<()> {
    anyhow::bail!("this subcommand is not implemented yet")
}
