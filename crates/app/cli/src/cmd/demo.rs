//! `fit2ear demo [--out DIR]`: the README's main job. Simulates a Niryo Ned
//! scan of an ear with the feature card, reconstructs it end to end (trajectory,
//! ear model, earplug) and prints how close it came to the truth.

use crate::stdout::outln;
use anyhow::Context;
use std::path::PathBuf;

/// Arguments of `fit2ear demo`.
#[derive(clap::Args, Debug)]
pub struct DemoArgs {
    /// Where the simulated recording and the reconstruction go.
    #[arg(long, default_value = "fit2ear-demo")]
    pub out: PathBuf,
    /// Seed of the simulated subject, noise and trajectory.
    #[arg(long, default_value_t = 1)]
    pub seed: u64,
    /// Frames to simulate (10 Hz).
    #[arg(long, default_value_t = 100)]
    pub frames: u32,
    /// Simulate a free-hand scan instead of the robot arm.
    #[arg(long)]
    pub hand: bool,
}

/// Runs `fit2ear demo`.
pub fn run(args: DemoArgs) -> anyhow::Result<()> {
    let mut sim = if args.hand {
        f2e_sim::SimConfig::hand_default(args.seed)
    } else {
        f2e_sim::SimConfig::robot_default(args.seed)
    };
    sim.feature_card = true;
    sim.frames = args.frames;
    let recording = args.out.join(sim.folder_name());
    if recording.exists() {
        std::fs::remove_dir_all(&recording)
            .with_context(|| format!("clearing {}", recording.display()))?;
    }
    std::fs::create_dir_all(&args.out)
        .with_context(|| format!("creating {}", args.out.display()))?;
    eprintln!(
        "simulating {} frames -> {}",
        sim.frames,
        recording.display()
    );
    let start = std::time::Instant::now();
    f2e_sim::simulate(&sim, &recording).context("simulating the demo scan")?;
    eprintln!("simulated in {:.1} s", start.elapsed().as_secs_f64());
    let result = args.out.join("result");
    let progress = crate::progress::TerminalProgress::new("");
    let summary = f2e_pipeline::reconstruct(
        &recording,
        &result,
        &f2e_pipeline::Config::default(),
        &progress,
    )
    .context("reconstructing the demo scan")?;
    super::reconstruct::print_summary(&summary, &result);
    outln!(
        "outputs: {}",
        summary
            .outputs
            .iter()
            .map(|o| result.join(o).display().to_string())
            .collect::<Vec<_>>()
            .join(", ")
    );
    super::reconstruct::earplug_outcome(&summary, &result)
}
