//! STL meshes. Files are in millimetres (what slicers assume), meshes in
//! memory in metres. Writes binary STL; reads binary and ASCII STL and welds
//! the triangle soup back into an indexed mesh (exactly coincident corners
//! become one vertex).

use crate::atomic::write_atomic;
use crate::error::{IoError, read_bytes};
use f2e_geom::{TriangleMesh, Vec3};
use std::collections::HashMap;
use std::path::Path;

/// Millimetres per metre.
const MM_PER_M: f64 = 1000.0;

/// Reads a binary or ASCII STL (mm) into a welded mesh (m).
pub fn read_stl(path: &Path) -> Result<TriangleMesh, IoError> {
    parse_stl(path, &read_bytes(path)?)
}

/// Parses STL bytes (`path` names the source in errors).
pub fn parse_stl(path: &Path, bytes: &[u8]) -> Result<TriangleMesh, IoError> {
    let binary_len = |n: u32| 84 + 50 * n as usize;
    let corners: Vec<[f32; 3]> = if bytes.len() >= 84
        && binary_len(u32::from_le_bytes([
            bytes[80], bytes[81], bytes[82], bytes[83],
        ])) == bytes.len()
    {
        bytes[84..]
            .chunks_exact(50)
            .flat_map(|t| {
                (0..3).map(move |k| {
                    let o = 12 + 12 * k;
                    let f = |i: usize| {
                        f32::from_le_bytes([
                            t[o + 4 * i],
                            t[o + 4 * i + 1],
                            t[o + 4 * i + 2],
                            t[o + 4 * i + 3],
                        ])
                    };
                    [f(0), f(1), f(2)]
                })
            })
            .collect()
    } else if bytes.trim_ascii_start().starts_with(b"solid") {
        parse_ascii(path, bytes)?
    } else if bytes.len() >= 84 {
        let n = u32::from_le_bytes([bytes[80], bytes[81], bytes[82], bytes[83]]);
        return Err(IoError::malformed(
            path,
            format!(
                "binary STL header says {n} triangles ({} bytes) but the file has {} bytes",
                binary_len(n),
                bytes.len()
            ),
        ));
    } else {
        return Err(IoError::malformed(
            path,
            format!("{} bytes is too short for an STL file", bytes.len()),
        ));
    };
    if corners.iter().flatten().any(|v| !v.is_finite()) {
        return Err(IoError::malformed(path, "non-finite vertex coordinate"));
    }
    Ok(weld(&corners))
}

fn parse_ascii(path: &Path, bytes: &[u8]) -> Result<Vec<[f32; 3]>, IoError> {
    let text = std::str::from_utf8(bytes)
        .map_err(|_| IoError::malformed(path, "ASCII STL that is not text"))?;
    let mut corners = Vec::new();
    for (i, line) in text.lines().enumerate() {
        let mut t = line.split_whitespace();
        if t.next() != Some("vertex") {
            continue;
        }
        let v: Result<Vec<f32>, _> = t.map(str::parse::<f32>).collect();
        match v {
            Ok(v) if v.len() == 3 => corners.push([v[0], v[1], v[2]]),
            _ => {
                return Err(IoError::malformed(
                    path,
                    format!("line {}: a vertex needs 3 numbers", i + 1),
                ));
            }
        }
    }
    if corners.len() % 3 != 0 {
        return Err(IoError::malformed(
            path,
            format!(
                "{} vertices is not a whole number of triangles",
                corners.len()
            ),
        ));
    }
    Ok(corners)
}

fn weld(corners: &[[f32; 3]]) -> TriangleMesh {
    let mut index: HashMap<[u32; 3], u32> = HashMap::new();
    let mut vertices = Vec::new();
    let mut ids = Vec::with_capacity(corners.len());
    for c in corners {
        // +0.0 and -0.0 are the same point.
        let key = c.map(|v| (v + 0.0).to_bits());
        let id = *index.entry(key).or_insert_with(|| {
            vertices.push(Vec3::new(c[0] as f64, c[1] as f64, c[2] as f64) / MM_PER_M);
            (vertices.len() - 1) as u32
        });
        ids.push(id);
    }
    let triangles = ids.chunks_exact(3).map(|t| [t[0], t[1], t[2]]).collect();
    TriangleMesh::new(vertices, triangles)
}

/// Writes a binary STL in millimetres (atomically).
pub fn write_stl(path: &Path, mesh: &TriangleMesh) -> Result<(), IoError> {
    mesh.validate()
        .map_err(|e| IoError::invalid(path, e.to_string()))?;
    let n = u32::try_from(mesh.triangles.len())
        .map_err(|_| IoError::invalid(path, "too many triangles for STL"))?;
    let mut out = Vec::with_capacity(84 + 50 * n as usize);
    let mut header = [b' '; 80];
    let title = b"fit2ear binary STL, millimetres";
    header[..title.len()].copy_from_slice(title);
    out.extend(header);
    out.extend(n.to_le_bytes());
    for t in 0..mesh.triangles.len() {
        let [a, b, c] = mesh.triangle_vertices(t);
        let normal = (b - a)
            .cross(&(c - a))
            .try_normalize(0.0)
            .unwrap_or_else(Vec3::zeros);
        for v in [normal, a * MM_PER_M, b * MM_PER_M, c * MM_PER_M] {
            for x in v.iter() {
                out.extend((*x as f32).to_le_bytes());
            }
        }
        out.extend([0u8, 0]);
    }
    write_atomic(path, &out)
}
