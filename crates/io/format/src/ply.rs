//! PLY meshes and clouds, ASCII and binary (little- and big-endian on read;
//! binary little-endian on write).
//!
//! Written files use the layout MeshLab and Open3D expect: `vertex` with
//! `float x y z`, optional `float nx ny nz` and `uchar red green blue`, and
//! `face` with `list uchar int vertex_indices`. The reader accepts any
//! scalar types, extra properties and elements, and polygons (fanned into
//! triangles).

use crate::atomic::write_atomic;
use crate::error::{IoError, read_bytes};
use f2e_geom::{PointCloud, TriangleMesh, Vec3};
use std::path::Path;

/// Reads the triangles (and vertex attributes) of a PLY file.
pub fn read_ply_mesh(path: &Path) -> Result<TriangleMesh, IoError> {
    let d = parse_ply(path, &read_bytes(path)?)?;
    Ok(TriangleMesh {
        vertices: d.vertices,
        triangles: d.triangles,
        normals: d.normals,
        colors: d.colors,
    })
}

/// Reads the vertices of a PLY file as a cloud (faces are ignored).
pub fn read_ply_cloud(path: &Path) -> Result<PointCloud, IoError> {
    let d = parse_ply(path, &read_bytes(path)?)?;
    Ok(PointCloud {
        points: d.vertices,
        normals: d.normals,
        colors: d.colors,
    })
}

/// Writes a mesh (binary little-endian or ASCII), atomically.
pub fn write_ply_mesh(path: &Path, mesh: &TriangleMesh, binary: bool) -> Result<(), IoError> {
    mesh.validate()
        .map_err(|e| IoError::invalid(path, e.to_string()))?;
    write_atomic(
        path,
        &encode_ply(
            &mesh.vertices,
            mesh.normals.as_deref(),
            mesh.colors.as_deref(),
            Some(&mesh.triangles),
            binary,
        ),
    )
}

/// Writes a cloud (binary little-endian or ASCII), atomically.
pub fn write_ply_cloud(path: &Path, cloud: &PointCloud, binary: bool) -> Result<(), IoError> {
    cloud
        .validate()
        .map_err(|e| IoError::invalid(path, e.to_string()))?;
    write_atomic(
        path,
        &encode_ply(
            &cloud.points,
            cloud.normals.as_deref(),
            cloud.colors.as_deref(),
            None,
            binary,
        ),
    )
}

fn color_byte(c: f32) -> u8 {
    (c.clamp(0.0, 1.0) * 255.0).round() as u8
}

fn encode_ply(
    v: &[Vec3],
    n: Option<&[Vec3]>,
    c: Option<&[[f32; 3]]>,
    faces: Option<&[[u32; 3]]>,
    binary: bool,
) -> Vec<u8> {
    let mut h = String::from("ply\n");
    h.push_str(if binary {
        "format binary_little_endian 1.0\n"
    } else {
        "format ascii 1.0\n"
    });
    h.push_str("comment fit2ear (metres)\n");
    h.push_str(&format!(
        "element vertex {}\nproperty float x\nproperty float y\nproperty float z\n",
        v.len()
    ));
    if n.is_some() {
        h.push_str("property float nx\nproperty float ny\nproperty float nz\n");
    }
    if c.is_some() {
        h.push_str("property uchar red\nproperty uchar green\nproperty uchar blue\n");
    }
    if let Some(f) = faces {
        h.push_str(&format!(
            "element face {}\nproperty list uchar int vertex_indices\n",
            f.len()
        ));
    }
    h.push_str("end_header\n");
    let mut out = h.into_bytes();
    for i in 0..v.len() {
        let mut floats = vec![v[i].x, v[i].y, v[i].z];
        if let Some(n) = n {
            floats.extend([n[i].x, n[i].y, n[i].z]);
        }
        if binary {
            for f in &floats {
                out.extend((*f as f32).to_le_bytes());
            }
            if let Some(c) = c {
                out.extend(c[i].map(color_byte));
            }
        } else {
            let mut parts: Vec<String> =
                floats.iter().map(|f| format!("{:?}", *f as f32)).collect();
            if let Some(c) = c {
                parts.extend(c[i].map(|x| color_byte(x).to_string()));
            }
            out.extend(parts.join(" ").into_bytes());
            out.push(b'\n');
        }
    }
    for t in faces.unwrap_or(&[]) {
        if binary {
            out.push(3);
            for i in t {
                out.extend((*i as i32).to_le_bytes());
            }
        } else {
            out.extend(format!("3 {} {} {}\n", t[0], t[1], t[2]).into_bytes());
        }
    }
    out
}

/// What a PLY file held.
#[derive(Debug, Default)]
struct PlyData {
    vertices: Vec<Vec3>,
    normals: Option<Vec<Vec3>>,
    colors: Option<Vec<[f32; 3]>>,
    triangles: Vec<[u32; 3]>,
}

#[derive(Clone, Copy, Debug, PartialEq)]
enum Encoding {
    Ascii,
    BinaryLe,
    BinaryBe,
}

#[derive(Clone, Copy, Debug, PartialEq)]
enum Scalar {
    I8,
    U8,
    I16,
    U16,
    I32,
    U32,
    F32,
    F64,
}

impl Scalar {
    fn parse(s: &str) -> Option<Self> {
        Some(match s {
            "char" | "int8" => Scalar::I8,
            "uchar" | "uint8" => Scalar::U8,
            "short" | "int16" => Scalar::I16,
            "ushort" | "uint16" => Scalar::U16,
            "int" | "int32" => Scalar::I32,
            "uint" | "uint32" => Scalar::U32,
            "float" | "float32" => Scalar::F32,
            "double" | "float64" => Scalar::F64,
            _ => return None,
        })
    }

    fn size(self) -> usize {
        match self {
            Scalar::I8 | Scalar::U8 => 1,
            Scalar::I16 | Scalar::U16 => 2,
            Scalar::I32 | Scalar::U32 | Scalar::F32 => 4,
            Scalar::F64 => 8,
        }
    }
}

#[derive(Clone, Debug)]
struct Property {
    name: String,
    kind: Scalar,
    /// The count type, for list properties.
    list: Option<Scalar>,
}

#[derive(Clone, Debug)]
struct Element {
    name: String,
    count: usize,
    properties: Vec<Property>,
}

fn parse_header(path: &Path, bytes: &[u8]) -> Result<(Encoding, Vec<Element>, usize), IoError> {
    let bad = |m: String| IoError::malformed(path, m);
    let marker = b"end_header";
    let pos = bytes
        .windows(marker.len())
        .position(|w| w == marker)
        .ok_or_else(|| bad("not a PLY file: no end_header".into()))?;
    let mut body = pos + marker.len();
    while body < bytes.len() && (bytes[body] == b'\r' || bytes[body] == b' ') {
        body += 1;
    }
    if body < bytes.len() && bytes[body] == b'\n' {
        body += 1;
    }
    let header =
        std::str::from_utf8(&bytes[..pos]).map_err(|_| bad("the PLY header is not text".into()))?;
    let mut lines = header.lines().map(str::trim);
    if lines.next() != Some("ply") {
        return Err(bad("not a PLY file: it does not start with \"ply\"".into()));
    }
    let mut encoding = None;
    let mut elements: Vec<Element> = Vec::new();
    for line in lines {
        let t: Vec<&str> = line.split_whitespace().collect();
        match t.as_slice() {
            [] | ["comment", ..] | ["obj_info", ..] => {}
            ["format", f, _] => {
                encoding = Some(match *f {
                    "ascii" => Encoding::Ascii,
                    "binary_little_endian" => Encoding::BinaryLe,
                    "binary_big_endian" => Encoding::BinaryBe,
                    other => return Err(bad(format!("unknown PLY format {other}"))),
                })
            }
            ["element", name, count] => elements.push(Element {
                name: name.to_string(),
                count: count
                    .parse()
                    .map_err(|_| bad(format!("bad element count in {line:?}")))?,
                properties: Vec::new(),
            }),
            ["property", "list", ct, it, name] => {
                let e = elements
                    .last_mut()
                    .ok_or_else(|| bad("property before any element".into()))?;
                let (Some(c), Some(i)) = (Scalar::parse(ct), Scalar::parse(it)) else {
                    return Err(bad(format!("unknown type in {line:?}")));
                };
                e.properties.push(Property {
                    name: name.to_string(),
                    kind: i,
                    list: Some(c),
                });
            }
            ["property", ty, name] => {
                let e = elements
                    .last_mut()
                    .ok_or_else(|| bad("property before any element".into()))?;
                let kind =
                    Scalar::parse(ty).ok_or_else(|| bad(format!("unknown type in {line:?}")))?;
                e.properties.push(Property {
                    name: name.to_string(),
                    kind,
                    list: None,
                });
            }
            _ => return Err(bad(format!("unexpected PLY header line {line:?}"))),
        }
    }
    let encoding = encoding.ok_or_else(|| bad("no format line in the PLY header".into()))?;
    Ok((encoding, elements, body))
}

/// Sequential reader of values from the body.
struct Body<'a> {
    bytes: &'a [u8],
    pos: usize,
    encoding: Encoding,
}

impl Body<'_> {
    fn next_token(&mut self) -> Option<&str> {
        while self.pos < self.bytes.len() && self.bytes[self.pos].is_ascii_whitespace() {
            self.pos += 1;
        }
        let start = self.pos;
        while self.pos < self.bytes.len() && !self.bytes[self.pos].is_ascii_whitespace() {
            self.pos += 1;
        }
        std::str::from_utf8(&self.bytes[start..self.pos])
            .ok()
            .filter(|s| !s.is_empty())
    }

    fn read(&mut self, kind: Scalar) -> Option<f64> {
        if self.encoding == Encoding::Ascii {
            return self.next_token()?.parse::<f64>().ok();
        }
        let n = kind.size();
        let raw = self.bytes.get(self.pos..self.pos + n)?;
        self.pos += n;
        let mut b = [0u8; 8];
        b[..n].copy_from_slice(raw);
        if self.encoding == Encoding::BinaryBe {
            b[..n].reverse();
        }
        Some(match kind {
            Scalar::I8 => b[0] as i8 as f64,
            Scalar::U8 => b[0] as f64,
            Scalar::I16 => i16::from_le_bytes([b[0], b[1]]) as f64,
            Scalar::U16 => u16::from_le_bytes([b[0], b[1]]) as f64,
            Scalar::I32 => i32::from_le_bytes([b[0], b[1], b[2], b[3]]) as f64,
            Scalar::U32 => u32::from_le_bytes([b[0], b[1], b[2], b[3]]) as f64,
            Scalar::F32 => f32::from_le_bytes([b[0], b[1], b[2], b[3]]) as f64,
            Scalar::F64 => f64::from_le_bytes(b),
        })
    }
}

fn parse_ply(path: &Path, bytes: &[u8]) -> Result<PlyData, IoError> {
    let (encoding, elements, start) = parse_header(path, bytes)?;
    let mut body = Body {
        bytes,
        pos: start,
        encoding,
    };
    let mut out = PlyData::default();
    let truncated = |what: &str, i: usize| {
        IoError::malformed(path, format!("truncated or malformed body: {what} {i}"))
    };
    for e in &elements {
        let idx = |n: &str| {
            e.properties
                .iter()
                .position(|p| p.name == n && p.list.is_none())
        };
        let pos = [idx("x"), idx("y"), idx("z")];
        let nrm = [idx("nx"), idx("ny"), idx("nz")];
        let col = [idx("red"), idx("green"), idx("blue")];
        let face = e.properties.iter().position(|p| {
            p.list.is_some() && (p.name == "vertex_indices" || p.name == "vertex_index")
        });
        let is_vertex = e.name == "vertex";
        let is_face = e.name == "face";
        if is_vertex && pos.iter().any(Option::is_none) {
            return Err(IoError::malformed(
                path,
                "the vertex element has no x, y, z",
            ));
        }
        let cap = e.count.min(bytes.len());
        let has_n = is_vertex && nrm.iter().all(Option::is_some);
        let has_c = is_vertex && col.iter().all(Option::is_some);
        if is_vertex {
            out.vertices.reserve(cap);
            out.normals = has_n.then(|| Vec::with_capacity(cap));
            out.colors = has_c.then(|| Vec::with_capacity(cap));
        }
        let mut scalars = vec![0.0f64; e.properties.len()];
        let mut list: Vec<f64> = Vec::new();
        for i in 0..e.count {
            for (k, p) in e.properties.iter().enumerate() {
                match p.list {
                    None => scalars[k] = body.read(p.kind).ok_or_else(|| truncated(&e.name, i))?,
                    Some(ct) => {
                        let n = body.read(ct).ok_or_else(|| truncated(&e.name, i))?;
                        if !(0.0..=1e6).contains(&n) || n.fract() != 0.0 {
                            return Err(IoError::malformed(
                                path,
                                format!("{} {i}: bad list length {n}", e.name),
                            ));
                        }
                        let keep = Some(k) == face && is_face;
                        if keep {
                            list.clear();
                        }
                        for _ in 0..n as usize {
                            let v = body.read(p.kind).ok_or_else(|| truncated(&e.name, i))?;
                            if keep {
                                list.push(v);
                            }
                        }
                    }
                }
            }
            let get = |o: Option<usize>| o.map_or(0.0, |k| scalars[k]);
            if is_vertex {
                out.vertices
                    .push(Vec3::new(get(pos[0]), get(pos[1]), get(pos[2])));
                if let Some(n) = out.normals.as_mut() {
                    n.push(Vec3::new(get(nrm[0]), get(nrm[1]), get(nrm[2])));
                }
                if let Some(c) = out.colors.as_mut() {
                    let scale = if e.properties[col[0].unwrap_or(0)].kind == Scalar::U8 {
                        1.0 / 255.0
                    } else {
                        1.0
                    };
                    c.push([get(col[0]), get(col[1]), get(col[2])].map(|x| (x * scale) as f32));
                }
            } else if is_face && face.is_some() {
                for j in 1..list.len().saturating_sub(1) {
                    let t = [list[0], list[j], list[j + 1]];
                    if t.iter()
                        .any(|v| !(0.0..4.0e9).contains(v) || v.fract() != 0.0)
                    {
                        return Err(IoError::malformed(
                            path,
                            format!("face {i}: bad vertex index"),
                        ));
                    }
                    out.triangles.push(t.map(|v| v as u32));
                }
            }
        }
    }
    let n = out.vertices.len();
    if let Some(t) = out
        .triangles
        .iter()
        .position(|t| t.iter().any(|&i| i as usize >= n))
    {
        return Err(IoError::malformed(
            path,
            format!("face {t} refers to a vertex beyond the {n} vertices"),
        ));
    }
    if out
        .vertices
        .iter()
        .any(|v| !v.iter().all(|x| x.is_finite()))
    {
        return Err(IoError::malformed(path, "non-finite vertex coordinate"));
    }
    Ok(out)
}

/// Parses PLY bytes into a mesh (for fuzzing and in-memory use; `path`
/// names the source in errors).
pub fn parse_ply_mesh(path: &Path, bytes: &[u8]) -> Result<TriangleMesh, IoError> {
    let d = parse_ply(path, bytes)?;
    Ok(TriangleMesh {
        vertices: d.vertices,
        triangles: d.triangles,
        normals: d.normals,
        colors: d.colors,
    })
}
