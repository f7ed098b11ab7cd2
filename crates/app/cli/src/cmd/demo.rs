//! `fit2ear demo`.
/// Arguments of this subcommand (not implemented yet).
#[derive(clap::Args, Debug)]
pub struct DemoArgs {
    /// Free arguments.
    pub args: Vec<String>,
}

/// Runs the subcommand.
pub fn run(_args: DemoArgs) -> anyhow::Result<()> {
    anyhow::bail!("this subcommand is not implemented yet")
}
