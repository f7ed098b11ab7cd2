//! [`recording_info`]: what a user checks first about a recording (the data
//! behind `fit2ear info`): folder parts, sizes, valid depth, time spans and
//! rates, inferred units, gaps and warnings.

use crate::error::IoError;
use crate::read_recording::{ReadOptions, read_recording_with_report};
use crate::recording::{Capture, Recording, Side};
use crate::time_unit::median_spacing;
use std::path::Path;

/// A frame spacing above this many median spacings counts as a gap.
const GAP_FACTOR: f64 = 1.5;

/// A summary of one recording; serialises to the `fit2ear info --json` object.
#[derive(Clone, Debug, PartialEq, serde::Serialize)]
pub struct RecordingInfo {
    /// The folder.
    pub path: String,
    /// Subject pseudonym from the folder name.
    pub label: Option<String>,
    /// `left` or `right`, from the folder name.
    pub side: Option<String>,
    /// `robot` or `hand`, from the folder name.
    pub capture: Option<String>,
    /// Whether the folder name says the feature card was used.
    pub feature_card: Option<bool>,
    /// Frames read (complete ones).
    pub frames: usize,
    /// Frame indices skipped for a missing file.
    pub skipped_frames: Vec<u32>,
    /// Depth map width of the first frame, pixels.
    pub depth_width: Option<u32>,
    /// Depth map height of the first frame, pixels.
    pub depth_height: Option<u32>,
    /// JPEG width of the first frame, pixels.
    pub image_width: Option<u32>,
    /// JPEG height of the first frame, pixels.
    pub image_height: Option<u32>,
    /// Fraction of valid depth pixels over all frames.
    pub valid_depth_fraction: f64,
    /// Smallest valid depth, metres.
    pub depth_min_m: Option<f64>,
    /// Median valid depth, metres.
    pub depth_median_m: Option<f64>,
    /// Largest valid depth, metres.
    pub depth_max_m: Option<f64>,
    /// IMU rows.
    pub imu_samples: usize,
    /// Joint samples (0 without `joints.txt`).
    pub joint_samples: usize,
    /// Time from the first to the last frame, seconds.
    pub duration_s: f64,
    /// Frame rate from the median spacing, Hz.
    pub frame_rate_hz: Option<f64>,
    /// IMU rate from the median spacing, Hz.
    pub imu_rate_hz: Option<f64>,
    /// Joint sample rate from the median spacing, Hz.
    pub joint_rate_hz: Option<f64>,
    /// Time span of the IMU samples, seconds.
    pub imu_duration_s: f64,
    /// Unit of the frame timestamps as stored (`s`, `ms`, `us`, `ns`).
    pub time_unit: Option<String>,
    /// Unit of the IMU timestamps as stored.
    pub imu_time_unit: Option<String>,
    /// Unit of the joint timestamps as stored.
    pub joints_time_unit: Option<String>,
    /// `binary` or `text`.
    pub imu_encoding: Option<String>,
    /// Acceleration unit of `IMU.data` (`g` or `m/s^2`).
    pub accel_unit: Option<String>,
    /// Frame spacings longer than 1.5 median spacings.
    pub frame_gaps: usize,
    /// Longest frame spacing, seconds.
    pub largest_frame_gap_s: Option<f64>,
    /// Joint clock minus frame clock at the start, seconds (the arm keeps
    /// its own clock; a large value is an offset to estimate).
    pub joints_start_offset_s: Option<f64>,
    /// What the reader inferred and how.
    pub inferred: Vec<String>,
    /// Everything worth a look.
    pub warnings: Vec<String>,
}

/// Reads `dir` (without decoding JPEGs) and summarises it.
pub fn recording_info(dir: &Path) -> Result<RecordingInfo, IoError> {
    let options = ReadOptions {
        load_images: false,
        ..ReadOptions::default()
    };
    let (rec, report) = read_recording_with_report(dir, &options)?;
    let mut warnings = rec.warnings.clone();
    // Seconds from a common origin, so that f64 keeps nanosecond precision.
    let origin = rec
        .frames
        .first()
        .map(|f| f.timestamp_ns)
        .or(rec.imu.first().map(|s| s.timestamp_ns))
        .unwrap_or(0);
    let secs = |t: i64| t.saturating_sub(origin) as f64 * 1e-9;
    let frame_t: Vec<f64> = rec.frames.iter().map(|f| secs(f.timestamp_ns)).collect();
    let imu_t: Vec<f64> = rec.imu.iter().map(|s| secs(s.timestamp_ns)).collect();
    let joint_t: Vec<f64> = rec
        .joints
        .iter()
        .flatten()
        .map(|j| secs(j.timestamp_ns))
        .collect();
    let span = |t: &[f64]| match (t.first(), t.last()) {
        (Some(a), Some(b)) => b - a,
        _ => 0.0,
    };
    let rate = |t: &[f64]| median_spacing(t).map(|d| 1.0 / d);
    let (frame_gaps, largest_gap) = gaps(&frame_t);
    if frame_gaps > 0 {
        warnings.push(format!(
            "{frame_gaps} gap(s) in the frame stream, the longest {:.3} s",
            largest_gap.unwrap_or(0.0)
        ));
    }
    check_imu_covers_frames(&frame_t, &imu_t, &mut warnings);
    let (valid, depth_stats) = depth_statistics(&rec);
    if !rec.frames.is_empty() && valid < 0.05 {
        warnings.push(format!(
            "only {:.1} % of depth pixels are valid",
            100.0 * valid
        ));
    }
    let joints_start_offset_s = match (joint_t.first(), frame_t.first()) {
        (Some(j), Some(f)) => Some(j - f),
        _ => None,
    };
    if joints_start_offset_s.is_some_and(|o| o.abs() > 1.0) {
        warnings.push("joints.txt and the frames start more than 1 s apart: the arm's clock has an offset to estimate".into());
    }
    let name = rec.name.as_ref();
    let unit_name = |u: Option<crate::time_unit::TimeUnit>| u.map(|u| u.name().to_string());
    Ok(RecordingInfo {
        path: dir.display().to_string(),
        label: name.map(|n| n.label.clone()),
        side: name.map(|n| match n.side {
            Side::Left => "left".into(),
            Side::Right => "right".into(),
        }),
        capture: name.map(|n| match n.capture {
            Capture::Robot => "robot".into(),
            Capture::Hand => "hand".into(),
        }),
        feature_card: name.map(|n| n.feature_card),
        frames: rec.frames.len(),
        skipped_frames: report.skipped_frames.clone(),
        depth_width: report.depth_size.map(|s| s.0),
        depth_height: report.depth_size.map(|s| s.1),
        image_width: report.image_size.map(|s| s.0),
        image_height: report.image_size.map(|s| s.1),
        valid_depth_fraction: valid,
        depth_min_m: depth_stats.map(|s| s.0),
        depth_median_m: depth_stats.map(|s| s.1),
        depth_max_m: depth_stats.map(|s| s.2),
        imu_samples: rec.imu.len(),
        joint_samples: joint_t.len(),
        duration_s: span(&frame_t),
        frame_rate_hz: rate(&frame_t),
        imu_rate_hz: rate(&imu_t),
        joint_rate_hz: rate(&joint_t),
        imu_duration_s: span(&imu_t),
        time_unit: unit_name(report.frame_time_unit),
        imu_time_unit: unit_name(report.imu_time_unit),
        joints_time_unit: unit_name(report.joints_time_unit),
        imu_encoding: report.imu_encoding.clone(),
        accel_unit: report.accel_unit.clone(),
        frame_gaps,
        largest_frame_gap_s: largest_gap,
        joints_start_offset_s,
        inferred: report.notes.clone(),
        warnings,
    })
}

/// Number of spacings above `GAP_FACTOR` median spacings, and the longest spacing.
fn gaps(t: &[f64]) -> (usize, Option<f64>) {
    let Some(median) = median_spacing(t) else {
        return (0, None);
    };
    let d: Vec<f64> = t.windows(2).map(|w| w[1] - w[0]).collect();
    let n = d.iter().filter(|x| **x > GAP_FACTOR * median).count();
    (n, d.iter().copied().reduce(f64::max))
}

fn check_imu_covers_frames(frame_t: &[f64], imu_t: &[f64], warnings: &mut Vec<String>) {
    let (Some(f0), Some(f1)) = (frame_t.first(), frame_t.last()) else {
        return;
    };
    let (Some(i0), Some(i1)) = (imu_t.first(), imu_t.last()) else {
        warnings.push("no IMU samples".into());
        return;
    };
    if i1 < f0 || i0 > f1 {
        warnings.push(format!(
            "IMU samples ({i0:.3}-{i1:.3} s) and frames ({f0:.3}-{f1:.3} s) do not overlap: different clocks?"
        ));
    } else if i0 > f0 || i1 < f1 {
        warnings.push("the IMU samples do not cover the whole frame span".into());
    }
}

/// Valid fraction over all pixels, and (min, median, max) of a subsample of valid depths.
fn depth_statistics(rec: &Recording) -> (f64, Option<(f64, f64, f64)>) {
    let mut total = 0usize;
    let mut valid = 0usize;
    let mut sample: Vec<f32> = Vec::new();
    let (mut lo, mut hi) = (f32::INFINITY, f32::NEG_INFINITY);
    for f in &rec.frames {
        total += f.depth.depth_m.len();
        for (i, d) in f.depth.depth_m.iter().enumerate() {
            if d.is_finite() && *d > 0.0 {
                valid += 1;
                lo = lo.min(*d);
                hi = hi.max(*d);
                if i % 16 == 0 {
                    sample.push(*d);
                }
            }
        }
    }
    let frac = if total == 0 {
        0.0
    } else {
        valid as f64 / total as f64
    };
    if valid == 0 {
        return (frac, None);
    }
    sample.sort_by(f32::total_cmp);
    let median = sample.get(sample.len() / 2).copied().unwrap_or(lo);
    (frac, Some((lo as f64, median as f64, hi as f64)))
}
