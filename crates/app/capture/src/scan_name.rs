//! Turning a phone's (label, side, capture, card) into a safe folder name
//! `{label}_{side}_{capture}[_F]` inside the data folder, never overwriting:
//! a second scan with the same parts gets `-2`, `-3`, ... on its label.

use std::path::{Path, PathBuf};

use crate::CaptureError;

/// Longest label accepted, characters.
pub const MAX_LABEL_CHARS: usize = 48;

/// The validated parts of a scan's folder name.
#[derive(Clone, Debug, PartialEq, Eq, serde::Serialize, serde::Deserialize)]
pub struct ScanName {
    /// Subject pseudonym: ASCII letters, digits and `-` only.
    pub label: String,
    /// `L` or `R`.
    pub side: char,
    /// `R` (robot arm) or `H` (free hand).
    pub capture: char,
    /// Whether the feature card was used (`_F`).
    pub feature_card: bool,
}

impl ScanName {
    /// Validates the parts. Refuses anything that could leave the data folder
    /// or break the `_`-separated name: `/`, `\`, `..`, `_`, control and
    /// non-ASCII characters, empty or over-long labels.
    pub fn new(
        label: &str,
        side: &str,
        capture: &str,
        feature_card: bool,
    ) -> Result<Self, CaptureError> {
        if label.is_empty() {
            return Err(CaptureError::InvalidName("label is empty".into()));
        }
        if label.chars().count() > MAX_LABEL_CHARS {
            return Err(CaptureError::InvalidName(format!(
                "label longer than {MAX_LABEL_CHARS} characters"
            )));
        }
        if let Some(c) = label
            .chars()
            .find(|c| !(c.is_ascii_alphanumeric() || *c == '-'))
        {
            let shown = if c.is_control() {
                format!("U+{:04X}", c as u32)
            } else {
                format!("{c:?}")
            };
            return Err(CaptureError::InvalidName(format!(
                "label {:?} contains {shown}; use ASCII letters, digits and '-'",
                label.escape_debug().to_string()
            )));
        }
        let side = match side {
            "L" | "l" => 'L',
            "R" | "r" => 'R',
            other => {
                return Err(CaptureError::InvalidName(format!(
                    "side must be L or R, got {:?}",
                    other.escape_debug().to_string()
                )));
            }
        };
        let capture = match capture {
            "R" | "r" => 'R',
            "H" | "h" => 'H',
            other => {
                return Err(CaptureError::InvalidName(format!(
                    "capture must be R (robot) or H (hand), got {:?}",
                    other.escape_debug().to_string()
                )));
            }
        };
        Ok(Self {
            label: label.to_string(),
            side,
            capture,
            feature_card,
        })
    }

    /// `{label}_{side}_{capture}[_F]`.
    pub fn folder_name(&self) -> String {
        self.folder_name_with_label(&self.label)
    }

    fn folder_name_with_label(&self, label: &str) -> String {
        let card = if self.feature_card { "_F" } else { "" };
        format!("{label}_{}_{}{card}", self.side, self.capture)
    }

    /// The first free folder in `data_dir`: the plain name, else the label
    /// suffixed `-2`, `-3`, ... (checked against existing folders; the caller
    /// creates it with `create_dir`, which fails rather than reuse a folder
    /// that appeared in between).
    pub fn free_folder(&self, data_dir: &Path) -> Result<PathBuf, CaptureError> {
        for k in 1..10_000u32 {
            let label = if k == 1 {
                self.label.clone()
            } else {
                format!("{}-{k}", self.label)
            };
            let path = data_dir.join(self.folder_name_with_label(&label));
            if !path.exists() {
                return Ok(path);
            }
        }
        Err(CaptureError::InvalidName(format!(
            "no free folder name for {}",
            self.folder_name()
        )))
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn good_names_build_the_dataset_folder() {
        let n = ScanName::new("P01", "L", "R", true).expect("valid");
        assert_eq!(n.folder_name(), "P01_L_R_F");
        let n = ScanName::new("subject-7", "r", "h", false).expect("valid");
        assert_eq!(n.folder_name(), "subject-7_R_H");
    }

    #[test]
    fn dangerous_labels_are_refused() {
        for bad in [
            "",
            "a/b",
            "..",
            "../x",
            "a\\b",
            "a_b",
            "a\nb",
            "a\u{0}b",
            "é",
            "a b",
            &"x".repeat(49),
        ] {
            assert!(
                ScanName::new(bad, "L", "R", false).is_err(),
                "{bad:?} accepted"
            );
        }
        assert!(ScanName::new("P", "X", "R", false).is_err());
        assert!(ScanName::new("P", "L", "Q", false).is_err());
    }

    #[test]
    fn second_scan_gets_a_suffix() {
        let dir = tempfile::tempdir().expect("tempdir");
        let n = ScanName::new("P01", "L", "H", false).expect("valid");
        let first = n.free_folder(dir.path()).expect("free");
        assert!(first.ends_with("P01_L_H"));
        std::fs::create_dir(&first).expect("mkdir");
        let second = n.free_folder(dir.path()).expect("free");
        assert!(second.ends_with("P01-2_L_H"));
    }
}
