//! `fit2ear trajectory`.
/// Arguments of this subcommand (not implemented yet).
#[derive(clap::Args, Debug)]
pub struct TrajectoryArgs {
    /// Free arguments.
    pub args: Vec<String>,
}

/// Runs the subcommand.
pub fn run(_args: TrajectoryArgs) -> anyhow::Result<()> {
    anyhow::bail!("this subcommand is not implemented yet")
}
