//! `fit2ear capture`.
/// Arguments of this subcommand (not implemented yet).
#[derive(clap::Args, Debug)]
pub struct CaptureArgs {
    /// Free arguments.
    pub args: Vec<String>,
}

/// Runs the subcommand.
pub fn run(_args: CaptureArgs) -> anyhow::Result<()> {
    anyhow::bail!("this subcommand is not implemented yet")
}
