//! Recording folder names (`{label}_{side}_{capture}[_F]`) and listing the
//! recordings of a dataset folder.

use crate::error::IoError;
use crate::recording::{Capture, RecordingName, Side};
use std::path::{Path, PathBuf};

/// Parses a folder name `{label}_{side}_{capture}` or
/// `{label}_{side}_{capture}_F`; `None` if it does not follow the convention.
pub fn parse_recording_name(folder_name: &str) -> Option<RecordingName> {
    let parts: Vec<&str> = folder_name.split('_').collect();
    let (label, side, capture, feature_card) = match parts.as_slice() {
        [l, s, c] => (*l, *s, *c, false),
        [l, s, c, "F"] => (*l, *s, *c, true),
        _ => return None,
    };
    if label.is_empty() {
        return None;
    }
    let side = match side {
        "L" => Side::Left,
        "R" => Side::Right,
        _ => return None,
    };
    let capture = match capture {
        "R" => Capture::Robot,
        "H" => Capture::Hand,
        _ => return None,
    };
    Some(RecordingName {
        label: label.to_string(),
        side,
        capture,
        feature_card,
    })
}

/// Whether `dir` holds the files of a recording (any `depth_{n}.data` or an
/// `IMU.data`).
pub fn looks_like_recording(dir: &Path) -> bool {
    let Ok(entries) = std::fs::read_dir(dir) else {
        return false;
    };
    entries.flatten().any(|e| {
        let name = e.file_name();
        let name = name.to_string_lossy();
        name == "IMU.data" || (name.starts_with("depth_") && name.ends_with(".data"))
    })
}

/// The recordings of a dataset folder, sorted by path: every sub-folder that
/// holds recording files.
pub fn list_recordings(dataset_dir: &Path) -> Result<Vec<PathBuf>, IoError> {
    let entries = std::fs::read_dir(dataset_dir).map_err(|e| IoError::io(dataset_dir, e))?;
    let mut out = Vec::new();
    for entry in entries {
        let entry = entry.map_err(|e| IoError::io(dataset_dir, e))?;
        let path = entry.path();
        if path.is_dir() && looks_like_recording(&path) {
            out.push(path);
        }
    }
    out.sort();
    Ok(out)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn parses_the_four_forms_and_rejects_others() {
        let n = parse_recording_name("S03_L_R_F").expect("valid");
        assert_eq!(n.label, "S03");
        assert_eq!(n.side, Side::Left);
        assert_eq!(n.capture, Capture::Robot);
        assert!(n.feature_card);
        let n = parse_recording_name("anna_R_H").expect("valid");
        assert_eq!(
            (n.side, n.capture, n.feature_card),
            (Side::Right, Capture::Hand, false)
        );
        for bad in ["", "a_L", "a_X_R", "a_L_Q", "a_L_R_G", "_L_R", "a_b_L_R"] {
            assert!(parse_recording_name(bad).is_none(), "{bad}");
        }
    }
}
