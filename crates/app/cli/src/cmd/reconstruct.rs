//! `fit2ear reconstruct`.
/// Arguments of this subcommand (not implemented yet).
#[derive(clap::Args, Debug)]
pub struct ReconstructArgs {
    /// Free arguments.
    pub args: Vec<String>,
}

/// Runs the subcommand.
pub fn run(_args: ReconstructArgs) -> anyhow::Result<()> {
    anyhow::bail!("this subcommand is not implemented yet")
}
