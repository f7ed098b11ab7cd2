//! `fit2ear eval`.
/// Arguments of this subcommand (not implemented yet).
#[derive(clap::Args, Debug)]
pub struct EvalArgs {
    /// Free arguments.
    pub args: Vec<String>,
}

/// Runs the subcommand.
pub fn run(_args: EvalArgs) -> anyhow::Result<()> {
    anyhow::bail!("this subcommand is not implemented yet")
}
