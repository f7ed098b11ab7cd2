//! `fit2ear eval-surface`.
/// Arguments of this subcommand (not implemented yet).
#[derive(clap::Args, Debug)]
pub struct EvalSurfaceArgs {
    /// Free arguments.
    pub args: Vec<String>,
}

/// Runs the subcommand.
pub fn run(_args: EvalSurfaceArgs) -> anyhow::Result<()> {
    anyhow::bail!("this subcommand is not implemented yet")
}
