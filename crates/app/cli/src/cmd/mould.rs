//! `fit2ear mould`.
/// Arguments of this subcommand (not implemented yet).
#[derive(clap::Args, Debug)]
pub struct MouldArgs {
    /// Free arguments.
    pub args: Vec<String>,
}

/// Runs the subcommand.
pub fn run(_args: MouldArgs) -> anyhow::Result<()> {
    anyhow::bail!("this subcommand is not implemented yet")
}
