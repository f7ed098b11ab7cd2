//! `fit2ear config --default`: prints the default configuration as TOML.

use crate::stdout::out;
/// Arguments of `fit2ear config`.
#[derive(clap::Args, Debug)]
pub struct ConfigArgs {
    /// Print the defaults (the only mode for now; a file given to
    /// `reconstruct --config` may override any subset).
    #[arg(long)]
    pub default: bool,
    /// Validate a TOML file instead and print the effective configuration.
    #[arg(long, conflicts_with = "default")]
    pub check: Option<std::path::PathBuf>,
}

/// Runs `fit2ear config`.
pub fn run(args: ConfigArgs) -> anyhow::Result<()> {
    let config = super::reconstruct::load_config(args.check.as_deref())?;
    out!("{}", config.to_toml_string()?);
    Ok(())
}
