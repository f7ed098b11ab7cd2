//! `fit2ear earplug`.
/// Arguments of this subcommand (not implemented yet).
#[derive(clap::Args, Debug)]
pub struct EarplugArgs {
    /// Free arguments.
    pub args: Vec<String>,
}

/// Runs the subcommand.
pub fn run(_args: EarplugArgs) -> anyhow::Result<()> {
    anyhow::bail!("this subcommand is not implemented yet")
}
