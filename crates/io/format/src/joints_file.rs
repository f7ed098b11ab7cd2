//! `joints.txt`: one sample a line, a timestamp then joints 1..6 of the
//! Niryo Ned in radians.

use crate::error::IoError;
use crate::recording::JointSample;
use crate::text_table::{TextNumber, parse_number_rows};
use crate::time_unit::RawTime;
use std::path::Path;

/// Joint rows before the time unit is known.
pub fn parse_joints_file(path: &Path, text: &str) -> Result<Vec<(RawTime, [f64; 6])>, IoError> {
    let rows = parse_number_rows(path, text, 7)?;
    let mut out = Vec::with_capacity(rows.len());
    for (line, row) in rows {
        let t = match row[0] {
            TextNumber::Int(i) => RawTime::Int(i),
            TextNumber::Float(f) => RawTime::Float(f),
        };
        let mut q = [0.0; 6];
        for (k, x) in q.iter_mut().enumerate() {
            *x = row[k + 1].as_f64();
        }
        if q.iter().any(|v| !v.is_finite()) {
            return Err(IoError::malformed(
                path,
                format!("line {line}: non-finite joint angle"),
            ));
        }
        out.push((t, q));
    }
    Ok(out)
}

/// Canonical text of joint samples: `t_ns j1 .. j6`, shortest round-trip floats.
pub fn encode_joints(samples: &[JointSample]) -> String {
    let mut s = String::new();
    for j in samples {
        s.push_str(&j.timestamp_ns.to_string());
        for q in j.joints_rad {
            s.push(' ');
            s.push_str(&format!("{q:?}"));
        }
        s.push('\n');
    }
    s
}
