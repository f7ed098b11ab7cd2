//! `fit2ear info <recording|dataset> [--json]`: what a user checks first.
//!
//! On a recording folder: its name parts, frame count, sizes, valid depth,
//! time spans and rates, inferred units, gaps and warnings. On a dataset
//! folder: one line (or one JSON object) per recording. Exits non-zero if
//! any recording cannot be read.

use crate::stdout::{out, outln};
use anyhow::Context;
use f2e_io::{RecordingInfo, list_recordings, looks_like_recording, recording_info};
use std::path::PathBuf;

/// Arguments of `fit2ear info`.
#[derive(clap::Args, Debug)]
pub struct InfoArgs {
    /// A recording folder, or a dataset folder of recordings.
    pub path: PathBuf,
    /// Print JSON (one object for a recording, an array for a dataset).
    #[arg(long)]
    pub json: bool,
}

/// Runs the subcommand.
pub fn run(args: InfoArgs) -> anyhow::Result<()> {
    if !args.path.is_dir() {
        anyhow::bail!("{}: not a folder", args.path.display());
    }
    if looks_like_recording(&args.path) {
        let info = recording_info(&args.path)
            .with_context(|| format!("reading {}", args.path.display()))?;
        if args.json {
            outln!("{}", serde_json::to_string_pretty(&info)?);
        } else {
            out!("{}", describe(&info));
        }
        return Ok(());
    }
    let recordings = list_recordings(&args.path)?;
    if recordings.is_empty() {
        anyhow::bail!(
            "{} is neither a recording nor a dataset folder (no recordings found in it)",
            args.path.display()
        );
    }
    let results: Vec<(PathBuf, Result<RecordingInfo, f2e_io::IoError>)> = recordings
        .into_iter()
        .map(|p| (p.clone(), recording_info(&p)))
        .collect();
    let failures = results.iter().filter(|(_, r)| r.is_err()).count();
    if args.json {
        let rows: Vec<serde_json::Value> = results
            .iter()
            .map(|(p, r)| match r {
                Ok(info) => serde_json::to_value(info).unwrap_or(serde_json::Value::Null),
                Err(e) => {
                    serde_json::json!({"path": p.display().to_string(), "error": e.to_string()})
                }
            })
            .collect();
        outln!("{}", serde_json::to_string_pretty(&rows)?);
    } else {
        out!("{}", dataset_table(&results));
    }
    if failures > 0 {
        anyhow::bail!(
            "{failures} of {} recordings could not be read",
            results.len()
        );
    }
    Ok(())
}

fn opt<T: std::fmt::Display>(v: Option<T>, unit: &str) -> String {
    v.map_or("-".to_string(), |v| format!("{v}{unit}"))
}

fn size(w: Option<u32>, h: Option<u32>) -> String {
    match (w, h) {
        (Some(w), Some(h)) => format!("{w}x{h}"),
        _ => "-".into(),
    }
}

fn rate(hz: Option<f64>) -> String {
    hz.map_or("-".to_string(), |r| format!("{r:.1} Hz"))
}

/// The human-readable description of one recording.
fn describe(i: &RecordingInfo) -> String {
    let mut s = format!("recording   {}\n", i.path);
    match (&i.label, &i.side, &i.capture, i.feature_card) {
        (Some(l), Some(side), Some(c), Some(card)) => s.push_str(&format!(
            "name        subject {l}, {side} ear, {c} capture, feature card {}\n",
            if card { "yes" } else { "no" }
        )),
        _ => s.push_str("name        (not {label}_{side}_{capture}[_F])\n"),
    }
    s.push_str(&format!(
        "frames      {} ({} skipped), depth {}, image {}, {} over {:.2} s, {} gap(s){}\n",
        i.frames,
        i.skipped_frames.len(),
        size(i.depth_width, i.depth_height),
        size(i.image_width, i.image_height),
        rate(i.frame_rate_hz),
        i.duration_s,
        i.frame_gaps,
        i.largest_frame_gap_s
            .map_or(String::new(), |g| format!(", longest spacing {g:.3} s")),
    ));
    s.push_str(&format!(
        "depth       {:.1} % valid, range {} - {} m, median {} m\n",
        100.0 * i.valid_depth_fraction,
        opt(i.depth_min_m.map(|v| format!("{v:.3}")), ""),
        opt(i.depth_max_m.map(|v| format!("{v:.3}")), ""),
        opt(i.depth_median_m.map(|v| format!("{v:.3}")), ""),
    ));
    s.push_str(&format!(
        "IMU         {} samples, {} over {:.2} s, {} file, acceleration in {}\n",
        i.imu_samples,
        rate(i.imu_rate_hz),
        i.imu_duration_s,
        opt(i.imu_encoding.as_deref(), ""),
        opt(i.accel_unit.as_deref(), ""),
    ));
    if i.joint_samples > 0 {
        s.push_str(&format!(
            "joints      {} samples, {}, clock offset to frames {}\n",
            i.joint_samples,
            rate(i.joint_rate_hz),
            opt(i.joints_start_offset_s.map(|o| format!("{o:.3}")), " s"),
        ));
    } else {
        s.push_str("joints      none\n");
    }
    s.push_str(&format!(
        "time units  frames {}, IMU {}, joints {}\n",
        opt(i.time_unit.as_deref(), ""),
        opt(i.imu_time_unit.as_deref(), ""),
        opt(i.joints_time_unit.as_deref(), ""),
    ));
    for n in &i.inferred {
        s.push_str(&format!("inferred    {n}\n"));
    }
    if i.warnings.is_empty() {
        s.push_str("warnings    none\n");
    }
    for w in &i.warnings {
        s.push_str(&format!("warning     {w}\n"));
    }
    s
}

/// One line per recording of a dataset.
fn dataset_table(results: &[(PathBuf, Result<RecordingInfo, f2e_io::IoError>)]) -> String {
    let mut s = format!(
        "{:<24} {:>5} {:>4} {:>5} {:>6} {:>9} {:>8} {:>6} {:>7} {:>8}\n",
        "recording",
        "side",
        "capt",
        "card",
        "frames",
        "duration",
        "fps",
        "imu",
        "joints",
        "warnings"
    );
    for (p, r) in results {
        let name = p.file_name().map_or_else(
            || p.display().to_string(),
            |n| n.to_string_lossy().into_owned(),
        );
        match r {
            Ok(i) => s.push_str(&format!(
                "{:<24} {:>5} {:>4} {:>5} {:>6} {:>8.2}s {:>8} {:>6} {:>7} {:>8}\n",
                name,
                opt(i.side.as_deref(), ""),
                opt(i.capture.as_deref(), ""),
                opt(i.feature_card.map(|c| if c { "yes" } else { "no" }), ""),
                i.frames,
                i.duration_s,
                i.frame_rate_hz.map_or("-".into(), |r| format!("{r:.1}")),
                i.imu_samples,
                i.joint_samples,
                i.warnings.len(),
            )),
            Err(e) => s.push_str(&format!("{name:<24} error: {e}\n")),
        }
    }
    s
}
