//! `fit2ear batch`.
/// Arguments of this subcommand (not implemented yet).
#[derive(clap::Args, Debug)]
pub struct BatchArgs {
    /// Free arguments.
    pub args: Vec<String>,
}

/// Runs the subcommand.
pub fn run(_args: BatchArgs) -> anyhow::Result<()> {
    anyhow::bail!("this subcommand is not implemented yet")
}
