//! `fit2ear register`.
/// Arguments of this subcommand (not implemented yet).
#[derive(clap::Args, Debug)]
pub struct RegisterArgs {
    /// Free arguments.
    pub args: Vec<String>,
}

/// Runs the subcommand.
pub fn run(_args: RegisterArgs) -> anyhow::Result<()> {
    anyhow::bail!("this subcommand is not implemented yet")
}
