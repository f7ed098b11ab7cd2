//! `fit2ear simulate` and `fit2ear simulate-dataset`.
/// Arguments of this subcommand (not implemented yet).
#[derive(clap::Args, Debug)]
pub struct SimulateArgs {
    /// Free arguments.
    pub args: Vec<String>,
}

/// Runs the subcommand.
pub fn run(_args: SimulateArgs) -> anyhow::Result<()> {
    anyhow::bail!("this subcommand is not implemented yet")
}
/// Arguments of this subcommand (not implemented yet).
#[derive(clap::Args, Debug)]
pub struct SimulateDatasetArgs {
    /// Free arguments.
    pub args: Vec<String>,
}

/// Runs the subcommand.
pub fn run_dataset(_args: SimulateDatasetArgs) -> anyhow::Result<()> {
    anyhow::bail!("this subcommand is not implemented yet")
}
