//! Wavefront OBJ meshes (read only): `v x y z [r g b]` and `f` lines with
//! `i`, `i/j`, `i//k` or `i/j/k` corners, negative (relative) indices, and
//! polygons fanned into triangles. Units are taken as metres.

use crate::error::{IoError, read_text};
use f2e_geom::{TriangleMesh, Vec3};
use std::path::Path;

/// Reads an OBJ file.
pub fn read_obj(path: &Path) -> Result<TriangleMesh, IoError> {
    parse_obj(path, &read_text(path)?)
}

/// Parses OBJ text (`path` names the source in errors).
pub fn parse_obj(path: &Path, text: &str) -> Result<TriangleMesh, IoError> {
    let mut vertices = Vec::new();
    let mut colors: Vec<[f32; 3]> = Vec::new();
    let mut triangles = Vec::new();
    for (i, line) in text.lines().enumerate() {
        let err = |m: &str| IoError::malformed(path, format!("line {}: {m}", i + 1));
        let mut t = line.split_whitespace();
        match t.next() {
            Some("v") => {
                let v: Result<Vec<f64>, _> = t.map(str::parse::<f64>).collect();
                let v = v.map_err(|_| err("a vertex needs numbers"))?;
                if !(v.len() == 3 || v.len() == 6) || v.iter().any(|x| !x.is_finite()) {
                    return Err(err("a vertex needs 3 (or 6 with colour) finite numbers"));
                }
                vertices.push(Vec3::new(v[0], v[1], v[2]));
                if v.len() == 6 {
                    colors.push([v[3] as f32, v[4] as f32, v[5] as f32]);
                }
            }
            Some("f") => {
                let mut ids = Vec::new();
                for corner in t {
                    let first = corner.split('/').next().unwrap_or("");
                    let k: i64 = first.parse().map_err(|_| err("bad face index"))?;
                    let n = vertices.len() as i64;
                    let idx = if k < 0 { n + k } else { k - 1 };
                    if idx < 0 || idx >= n {
                        return Err(err(&format!(
                            "face index {k} outside the {n} vertices read so far"
                        )));
                    }
                    ids.push(idx as u32);
                }
                if ids.len() < 3 {
                    return Err(err("a face needs at least 3 corners"));
                }
                for j in 1..ids.len() - 1 {
                    triangles.push([ids[0], ids[j], ids[j + 1]]);
                }
            }
            _ => {}
        }
    }
    let mut mesh = TriangleMesh::new(vertices, triangles);
    if !colors.is_empty() && colors.len() == mesh.vertices.len() {
        mesh.colors = Some(colors);
    }
    Ok(mesh)
}
