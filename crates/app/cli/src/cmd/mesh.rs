//! `fit2ear mesh`.
/// Arguments of this subcommand (not implemented yet).
#[derive(clap::Args, Debug)]
pub struct MeshArgs {
    /// Free arguments.
    pub args: Vec<String>,
}

/// Runs the subcommand.
pub fn run(_args: MeshArgs) -> anyhow::Result<()> {
    anyhow::bail!("this subcommand is not implemented yet")
}
