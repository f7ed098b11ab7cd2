//! The facts the web page lists for each recording of the data folder
//! (counted from the files, cheaply, without decoding them).

use std::path::Path;

use crate::storage::{IMU_ROW_BYTES, is_marked_incomplete};

/// What the page shows about one recording.
#[derive(Clone, Debug, PartialEq, serde::Serialize)]
pub struct RecordingFacts {
    /// Folder name.
    pub name: String,
    /// Parsed folder name (label, side, capture, card), if it follows the convention.
    pub parsed: Option<f2e_io::RecordingName>,
    /// Frames with a `time_{n}.data` file.
    pub frames: usize,
    /// Rows of `IMU.data`.
    pub imu_rows: u64,
    /// Lines of `joints.txt`.
    pub joint_lines: usize,
    /// First to last frame time, seconds (when the times are nanoseconds).
    pub duration_s: Option<f64>,
    /// Whether `meta.json` marks it cut off.
    pub incomplete: bool,
    /// Bytes on disk.
    pub bytes: u64,
    /// Whether `reconstruction/report.html` exists.
    pub has_report: bool,
}

/// Facts of every recording under `data_dir`, sorted by name.
pub fn list_facts(data_dir: &Path) -> Vec<RecordingFacts> {
    let Ok(dirs) = f2e_io::list_recordings(data_dir) else {
        return Vec::new();
    };
    let mut out: Vec<RecordingFacts> = dirs.iter().filter_map(|d| facts(d)).collect();
    out.sort_by(|a, b| a.name.cmp(&b.name));
    out
}

/// Facts of one recording folder.
pub fn facts(dir: &Path) -> Option<RecordingFacts> {
    let name = dir.file_name()?.to_string_lossy().to_string();
    let mut frames = 0;
    let mut bytes = 0;
    let mut times = Vec::new();
    for e in std::fs::read_dir(dir).ok()?.flatten() {
        let fname = e.file_name().to_string_lossy().to_string();
        bytes += e.metadata().map(|m| m.len()).unwrap_or(0);
        if fname.starts_with("time_") && fname.ends_with(".data") {
            frames += 1;
            if let Ok(b) = std::fs::read(e.path())
                && b.len() == 8
            {
                times.push(i64::from_le_bytes([
                    b[0], b[1], b[2], b[3], b[4], b[5], b[6], b[7],
                ]));
            }
        }
    }
    let imu_rows = std::fs::metadata(dir.join("IMU.data"))
        .map(|m| m.len() / IMU_ROW_BYTES as u64)
        .unwrap_or(0);
    let joint_lines = std::fs::read_to_string(dir.join("joints.txt"))
        .map(|t| t.lines().filter(|l| !l.trim().is_empty()).count())
        .unwrap_or(0);
    let duration_s = match (times.iter().min(), times.iter().max()) {
        (Some(a), Some(b)) if b > a => Some((b - a) as f64 * 1e-9),
        _ => None,
    };
    Some(RecordingFacts {
        parsed: f2e_io::parse_recording_name(&name),
        name,
        frames,
        imu_rows,
        joint_lines,
        duration_s,
        incomplete: is_marked_incomplete(dir),
        bytes,
        has_report: dir.join("reconstruction").join("report.html").exists(),
    })
}
