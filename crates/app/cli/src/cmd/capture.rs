//! `fit2ear capture`: the capture server (`serve`) and the phone stand-in (`replay`).

use crate::stdout::outln;
use std::net::SocketAddr;
use std::path::PathBuf;

use anyhow::Context;

/// Arguments of `fit2ear capture`.
#[derive(clap::Args, Debug)]
pub struct CaptureArgs {
    /// What to run.
    #[command(subcommand)]
    pub command: CaptureCommand,
}

/// The capture subcommands.
#[derive(clap::Subcommand, Debug)]
pub enum CaptureCommand {
    /// Run the capture server: web page, phone protocol (Socket.IO), storage, arm.
    Serve(ServeArgs),
    /// Stream an existing recording to a capture server, as a phone would.
    Replay(ReplayArgs),
}

/// `fit2ear capture serve`.
#[derive(clap::Args, Debug)]
pub struct ServeArgs {
    /// Data folder: each scan becomes DIR/{label}_{side}_{capture}[_F]/.
    #[arg(long, value_name = "DIR")]
    pub data: PathBuf,
    /// Address to listen on.
    #[arg(long, default_value = "127.0.0.1:8080")]
    pub bind: SocketAddr,
    /// Allow a non-loopback --bind (phones on the network can then connect; they still need the token).
    #[arg(long)]
    pub allow_remote: bool,
    /// Use this pairing token instead of a random one.
    #[arg(long)]
    pub token: Option<String>,
    /// The arm's TCP address (a Ned, or `fit2ear robot-sim`); robot scans then run the sweep.
    #[arg(long, value_name = "HOST:PORT")]
    pub robot: Option<String>,
    /// TOML file with a `[capture]` table (CaptureConfig) and/or a `[trajectory]` table
    /// (ScanTrajectoryConfig; its `[trajectory.sweep]` table is the planned arc's geometry).
    #[arg(long)]
    pub config: Option<PathBuf>,
}

/// `fit2ear capture replay`.
#[derive(clap::Args, Debug)]
pub struct ReplayArgs {
    /// The recording folder to stream.
    pub recording: PathBuf,
    /// The capture server.
    #[arg(long, default_value = "http://127.0.0.1:8080")]
    pub server: String,
    /// The pairing token the server printed.
    #[arg(long)]
    pub token: String,
    /// Playback speed (1 = real time, 0 = as fast as acknowledgements allow).
    #[arg(long, default_value_t = 1.0)]
    pub speed: f64,
    /// Wait for the web page's Start button and stream until its Stop.
    #[arg(long)]
    pub wait_for_start: bool,
    /// With --wait-for-start: loop the recording until Stop.
    #[arg(long)]
    pub repeat: bool,
    /// Label to send instead of the folder's.
    #[arg(long)]
    pub label: Option<String>,
}

#[derive(serde::Deserialize, Default)]
#[serde(default, deny_unknown_fields)]
struct ServeFile {
    capture: f2e_capture::CaptureConfig,
    trajectory: f2e_niryo::ScanTrajectoryConfig,
}

/// Runs the subcommand.
pub fn run(args: CaptureArgs) -> anyhow::Result<()> {
    match args.command {
        CaptureCommand::Serve(a) => serve(a),
        CaptureCommand::Replay(a) => replay(a),
    }
}

fn serve(a: ServeArgs) -> anyhow::Result<()> {
    let file: ServeFile = match &a.config {
        Some(p) => {
            let text =
                std::fs::read_to_string(p).with_context(|| format!("reading {}", p.display()))?;
            toml::from_str(&text).with_context(|| format!("parsing {}", p.display()))?
        }
        None => ServeFile::default(),
    };
    file.trajectory
        .validate()
        .context("the [trajectory] table")?;
    if a.robot.is_some() {
        // Plan now, so an unreachable sweep stops the server before any scan.
        let waypoints = file
            .trajectory
            .waypoints()
            .context("planning the robot sweep ([trajectory] table)")?;
        let how = if file.trajectory.keyframes_rad.is_empty() {
            let s = &file.trajectory.sweep;
            format!(
                "a {}° arc at {} m around the ear at {:?} m in the {} base frame",
                s.arc_deg, s.distance_m, s.ear_centre_in_base_m, s.robot_model
            )
        } else {
            format!("{} joint keyframes", file.trajectory.keyframes_rad.len())
        };
        // The fastest joint between waypoints, against the arm's limits.
        let vmax = file.trajectory.sweep.model()?.max_joint_velocity_radps();
        let peak = waypoints
            .windows(2)
            .flat_map(|w| (0..6).map(move |j| (w[1][j] - w[0][j]).abs() / vmax[j]))
            .fold(0.0, f64::max)
            * file.trajectory.sample_rate_hz;
        outln!(
            "robot sweep: {} waypoints over {} s, {how}; fastest joint at {:.0}% of its speed limit (velocity_percent {})",
            waypoints.len(),
            file.trajectory.duration_s,
            peak * 100.0,
            file.trajectory.velocity_percent
        );
        if peak * 100.0 > f64::from(file.trajectory.velocity_percent) {
            outln!(
                "warning: the sweep needs more than velocity_percent allows; the arm will fall behind the {} Hz schedule (lengthen duration_s)",
                file.trajectory.sample_rate_hz
            );
        }
    }
    let options = f2e_capture::ServeOptions {
        data_dir: a.data,
        bind: a.bind,
        allow_remote: a.allow_remote,
        token: a.token,
        config: file.capture,
        robot: a.robot.map(|addr| f2e_capture::RobotSettings {
            addr,
            trajectory: file.trajectory,
        }),
        fit2ear_exe: std::env::current_exe().ok(),
    };
    f2e_capture::serve_blocking(options, |server| {
        outln!("listening: http://{}/", server.addr);
        // Scans a crash cut off are listed before the token line, which
        // front ends (and the tests) read as "the server is ready".
        for r in &server.recovered {
            outln!("incomplete: {}", r.display());
        }
        outln!("token: {}", server.token);
        use std::io::Write;
        let _ = std::io::stdout().flush();
    })?;
    Ok(())
}

fn replay(a: ReplayArgs) -> anyhow::Result<()> {
    let config = f2e_capture::ReplayConfig {
        speed: a.speed,
        wait_for_start: a.wait_for_start,
        repeat: a.repeat,
        label: a.label,
        ..Default::default()
    };
    let report = f2e_capture::replay_recording(&a.recording, &a.server, &a.token, &config)
        .with_context(|| format!("replaying {}", a.recording.display()))?;
    outln!("{}", serde_json::to_string_pretty(&report)?);
    Ok(())
}
