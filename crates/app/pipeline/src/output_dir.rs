//! Outputs appear atomically: everything is written into a hidden sibling
//! folder, which replaces the destination in one rename at the end.

use crate::error::PipelineError;
use std::path::{Path, PathBuf};

/// A folder being filled; [`StagingDir::commit`] moves it into place.
pub struct StagingDir {
    staging: PathBuf,
    dest: PathBuf,
    committed: bool,
}

fn file_err(path: &Path, source: std::io::Error) -> PipelineError {
    PipelineError::File {
        path: path.display().to_string(),
        source,
    }
}

impl StagingDir {
    /// Creates `.<name>.partial-<pid>` beside `dest`.
    pub fn new(dest: &Path) -> Result<Self, PipelineError> {
        let parent = match dest.parent() {
            Some(p) if !p.as_os_str().is_empty() => p.to_path_buf(),
            _ => PathBuf::from("."),
        };
        std::fs::create_dir_all(&parent).map_err(|e| file_err(&parent, e))?;
        let name = dest
            .file_name()
            .map(|n| n.to_string_lossy().into_owned())
            .unwrap_or_else(|| "out".into());
        let staging = parent.join(format!(".{name}.partial-{}", std::process::id()));
        if staging.exists() {
            std::fs::remove_dir_all(&staging).map_err(|e| file_err(&staging, e))?;
        }
        std::fs::create_dir_all(&staging).map_err(|e| file_err(&staging, e))?;
        Ok(Self {
            staging,
            dest: dest.to_path_buf(),
            committed: false,
        })
    }

    /// Where to write files now.
    pub fn path(&self) -> &Path {
        &self.staging
    }

    /// Replaces `dest` with the staged folder (an old `dest` is removed only
    /// after the new one is in place).
    pub fn commit(mut self) -> Result<PathBuf, PipelineError> {
        if self.dest.exists() {
            let old = self.staging.with_extension("old");
            std::fs::rename(&self.dest, &old).map_err(|e| file_err(&self.dest, e))?;
            std::fs::rename(&self.staging, &self.dest).map_err(|e| file_err(&self.dest, e))?;
            let _ = std::fs::remove_dir_all(&old);
        } else {
            std::fs::rename(&self.staging, &self.dest).map_err(|e| file_err(&self.dest, e))?;
        }
        self.committed = true;
        Ok(self.dest.clone())
    }
}

impl Drop for StagingDir {
    fn drop(&mut self) {
        if !self.committed {
            let _ = std::fs::remove_dir_all(&self.staging);
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn dropped_staging_leaves_nothing_and_commit_replaces() {
        let root = std::env::temp_dir().join(format!("f2e_staging_{}", std::process::id()));
        let dest = root.join("result");
        {
            let s = StagingDir::new(&dest).unwrap();
            std::fs::write(s.path().join("a.txt"), "x").unwrap();
        }
        assert!(!dest.exists());
        assert_eq!(std::fs::read_dir(&root).unwrap().count(), 0);
        let s = StagingDir::new(&dest).unwrap();
        std::fs::write(s.path().join("a.txt"), "1").unwrap();
        s.commit().unwrap();
        let s = StagingDir::new(&dest).unwrap();
        std::fs::write(s.path().join("b.txt"), "2").unwrap();
        s.commit().unwrap();
        assert!(!dest.join("a.txt").exists() && dest.join("b.txt").exists());
        std::fs::remove_dir_all(&root).unwrap();
    }
}
