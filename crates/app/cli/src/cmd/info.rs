//! `fit2ear info`.
/// Arguments of this subcommand (not implemented yet).
#[derive(clap::Args, Debug)]
pub struct InfoArgs {
    /// Free arguments.
    pub args: Vec<String>,
}

/// Runs the subcommand.
pub fn run(_args: InfoArgs) -> anyhow::Result<()> {
    anyhow::bail!("this subcommand is not implemented yet")
}
