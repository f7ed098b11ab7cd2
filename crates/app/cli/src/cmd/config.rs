//! `fit2ear config`.
/// Arguments of this subcommand (not implemented yet).
#[derive(clap::Args, Debug)]
pub struct ConfigArgs {
    /// Free arguments.
    pub args: Vec<String>,
}

/// Runs the subcommand.
pub fn run(_args: ConfigArgs) -> anyhow::Result<()> {
    anyhow::bail!("this subcommand is not implemented yet")
}
