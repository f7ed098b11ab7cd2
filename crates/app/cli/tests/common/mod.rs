//! Scaffolding shared by the CLI's integration tests.
#![allow(dead_code, clippy::unwrap_used)]

use std::path::{Path, PathBuf};
use std::process::{Command, Output};

/// A fresh scratch folder, removed on drop (the CLI crate has no tempfile
/// dependency). `name` and the process id keep parallel tests apart.
pub struct Scratch(PathBuf);

impl Scratch {
    pub fn new(name: &str) -> Self {
        let dir = std::env::temp_dir().join(format!("f2e_cli_{name}_{}", std::process::id()));
        let _ = std::fs::remove_dir_all(&dir);
        std::fs::create_dir_all(&dir).unwrap();
        Self(dir)
    }

    pub fn path(&self) -> &Path {
        &self.0
    }
}

impl Drop for Scratch {
    fn drop(&mut self) {
        let _ = std::fs::remove_dir_all(&self.0);
    }
}

/// Runs the `fit2ear` binary under test.
pub fn fit2ear(args: &[&str]) -> Output {
    Command::new(env!("CARGO_BIN_EXE_fit2ear"))
        .args(args)
        .output()
        .unwrap()
}

/// Runs the binary and fails the test, with its output, unless it succeeds.
pub fn fit2ear_ok(args: &[&str]) -> Output {
    let out = fit2ear(args);
    assert!(
        out.status.success(),
        "fit2ear {args:?} failed:\n{}\n{}",
        String::from_utf8_lossy(&out.stdout),
        String::from_utf8_lossy(&out.stderr)
    );
    out
}
