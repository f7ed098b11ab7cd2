//! `fit2ear`: from smartphone depth scans of an ear to an ear model and a
//! printable earplug. Each subcommand lives in `cmd/<name>.rs`: it parses its
//! arguments, loads with `f2e_io`, runs the libraries and saves with `f2e_io`.

use clap::{Parser, Subcommand};
use std::process::ExitCode;

/// mimalloc instead of glibc malloc: the stages free and reallocate hundreds
/// of megabytes from rayon threads, which glibc's per-thread arenas keep.
#[global_allocator]
static GLOBAL: mimalloc::MiMalloc = mimalloc::MiMalloc;

mod cmd;
mod progress;
mod stdout;

/// fit2ear: smartphone depth scans of an ear to a 3D ear model and a personalised earplug.
#[derive(Parser, Debug)]
#[command(name = "fit2ear", version, about, long_about = None)]
struct Cli {
    /// More log output (-v info, -vv debug, -vvv trace); `RUST_LOG` overrides.
    #[arg(short, long, global = true, action = clap::ArgAction::Count)]
    verbose: u8,
    #[command(subcommand)]
    command: Command,
}

#[derive(Subcommand, Debug)]
enum Command {
    /// Simulate a robot scan with the feature card, reconstruct it and compare with the truth.
    Demo(cmd::demo::DemoArgs),
    /// Describe a recording (or every recording of a dataset folder).
    Info(cmd::info::InfoArgs),
    /// Simulate one recording with ground truth.
    Simulate(cmd::simulate::SimulateArgs),
    /// Simulate the paper's 96-recording dataset layout.
    SimulateDataset(cmd::simulate::SimulateDatasetArgs),
    /// Register two frames of a recording.
    Register(cmd::register::RegisterArgs),
    /// Estimate the camera trajectory of a recording (pose graph).
    Trajectory(cmd::trajectory::TrajectoryArgs),
    /// ATE and RPE of a TUM trajectory against another.
    EvalTrajectory(cmd::eval_trajectory::EvalTrajectoryArgs),
    /// Fuse a recording's depth frames at given poses into a mesh and an ear model.
    Mesh(cmd::mesh::MeshArgs),
    /// Chamfer, accuracy and completeness of a mesh against a reference surface.
    EvalSurface(cmd::eval_surface::EvalSurfaceArgs),
    /// Build a printable earplug from an ear model.
    Earplug(cmd::earplug::EarplugArgs),
    /// Build a two-part casting mould around an earplug.
    Mould(cmd::mould::MouldArgs),
    /// The main job: recording folder to trajectory, ear model, earplug and report.
    Reconstruct(cmd::reconstruct::ReconstructArgs),
    /// Reconstruct every recording of a dataset folder.
    Batch(cmd::batch::BatchArgs),
    /// All metrics of a reconstruction against the recording's ground truth.
    Eval(cmd::eval::EvalArgs),
    /// Print the default configuration as TOML.
    Config(cmd::config::ConfigArgs),
    /// The capture server and the phone stand-in.
    Capture(cmd::capture::CaptureArgs),
    /// A simulated Niryo Ned speaking the robot's TCP protocol.
    RobotSim(cmd::robot_sim::RobotSimArgs),
}

fn main() -> ExitCode {
    let cli = Cli::parse();
    init_logging(cli.verbose);
    match run(cli.command) {
        Ok(()) => ExitCode::SUCCESS,
        Err(err) => {
            eprintln!("error: {err:#}");
            ExitCode::FAILURE
        }
    }
}

fn init_logging(verbose: u8) {
    let level = match verbose {
        0 => "warn",
        1 => "info",
        2 => "debug",
        _ => "trace",
    };
    let filter = tracing_subscriber::EnvFilter::try_from_default_env()
        .unwrap_or_else(|_| tracing_subscriber::EnvFilter::new(level));
    let _ = tracing_subscriber::fmt()
        .with_env_filter(filter)
        .with_writer(std::io::stderr)
        .try_init();
}

fn run(command: Command) -> anyhow::Result<()> {
    match command {
        Command::Demo(a) => cmd::demo::run(a),
        Command::Info(a) => cmd::info::run(a),
        Command::Simulate(a) => cmd::simulate::run(a),
        Command::SimulateDataset(a) => cmd::simulate::run_dataset(a),
        Command::Register(a) => cmd::register::run(a),
        Command::Trajectory(a) => cmd::trajectory::run(a),
        Command::EvalTrajectory(a) => cmd::eval_trajectory::run(a),
        Command::Mesh(a) => cmd::mesh::run(a),
        Command::EvalSurface(a) => cmd::eval_surface::run(a),
        Command::Earplug(a) => cmd::earplug::run(a),
        Command::Mould(a) => cmd::mould::run(a),
        Command::Reconstruct(a) => cmd::reconstruct::run(a),
        Command::Batch(a) => cmd::batch::run(a),
        Command::Eval(a) => cmd::eval::run(a),
        Command::Config(a) => cmd::config::run(a),
        Command::Capture(a) => cmd::capture::run(a),
        Command::RobotSim(a) => cmd::robot_sim::run(a),
    }
}
