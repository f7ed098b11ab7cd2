//! TUM trajectory files: one pose a line, `t tx ty tz qx qy qz qw`, t in
//! seconds, the pose mapping the moving frame to the world (what `evo`
//! reads). `#` lines are comments.

use crate::atomic::write_atomic;
use crate::error::{IoError, read_text};
use f2e_geom::{Se3, So3, Vec3};
use std::path::Path;

/// Reads a TUM file into `(t_s, world_from_x)`.
pub fn read_tum(path: &Path) -> Result<Vec<(f64, Se3)>, IoError> {
    parse_tum(path, &read_text(path)?)
}

/// Parses TUM text (`path` only names the source in errors).
pub fn parse_tum(path: &Path, text: &str) -> Result<Vec<(f64, Se3)>, IoError> {
    let mut out = Vec::new();
    for (i, line) in text.lines().enumerate() {
        let line = line.trim();
        if line.is_empty() || line.starts_with('#') {
            continue;
        }
        let v: Result<Vec<f64>, _> = line
            .split(|c: char| c.is_whitespace() || c == ',')
            .filter(|s| !s.is_empty())
            .map(str::parse::<f64>)
            .collect();
        let v = v.map_err(|e| IoError::malformed(path, format!("line {}: {e}", i + 1)))?;
        if v.len() != 8 {
            return Err(IoError::malformed(
                path,
                format!(
                    "line {}: {} values, expected 8 (t tx ty tz qx qy qz qw)",
                    i + 1,
                    v.len()
                ),
            ));
        }
        if v.iter().any(|x| !x.is_finite()) {
            return Err(IoError::malformed(
                path,
                format!("line {}: non-finite value", i + 1),
            ));
        }
        let rot = So3::from_xyzw(v[4], v[5], v[6], v[7])
            .map_err(|e| IoError::malformed(path, format!("line {}: {e}", i + 1)))?;
        out.push((v[0], Se3::new(rot, Vec3::new(v[1], v[2], v[3]))));
    }
    Ok(out)
}

/// Writes poses as TUM text (atomically).
pub fn write_tum(path: &Path, poses: &[(f64, Se3)]) -> Result<(), IoError> {
    let mut s = String::from("# timestamp tx ty tz qx qy qz qw\n");
    for (t, p) in poses {
        if !t.is_finite() || !p.is_finite() {
            return Err(IoError::invalid(
                path,
                format!("non-finite pose at t = {t}"),
            ));
        }
        let q = p.rotation.to_xyzw();
        let tr = p.translation;
        s.push_str(&format!(
            "{t:.9} {:.9} {:.9} {:.9} {:.9} {:.9} {:.9} {:.9}\n",
            tr.x, tr.y, tr.z, q[0], q[1], q[2], q[3]
        ));
    }
    write_atomic(path, s.as_bytes())
}
