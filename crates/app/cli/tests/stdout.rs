//! Printing into a closed pipe ends the process quietly, not with a panic.

use std::process::{Command, Stdio};

/// `fit2ear config` into a pipe whose reader is gone before it starts (as
/// `fit2ear config | head -0`): status 141 as for SIGPIPE, nothing on stderr.
#[test]
fn a_closed_stdout_pipe_ends_quietly() {
    let (reader, writer) = std::io::pipe().expect("pipe");
    drop(reader);
    let out = Command::new(env!("CARGO_BIN_EXE_fit2ear"))
        .arg("config")
        .stdout(Stdio::from(writer))
        .stderr(Stdio::piped())
        .output()
        .expect("run fit2ear");
    let stderr = String::from_utf8_lossy(&out.stderr);
    assert_eq!(out.status.code(), Some(141), "stderr: {stderr}");
    assert!(stderr.is_empty(), "stderr: {stderr}");
}
