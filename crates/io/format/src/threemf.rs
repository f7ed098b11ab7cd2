//! 3MF packages (what slicers prefer to STL): a zip with
//! `[Content_Types].xml`, `_rels/.rels` and `3D/3dmodel.model`, one mesh
//! object per input, `unit="millimeter"`. Meshes in memory are in metres.
//! The reader follows the package relationship to the model part, honours
//! the model's `unit` and returns every object that has a mesh.

use crate::atomic::write_atomic;
use crate::error::{IoError, read_bytes};
use f2e_geom::{TriangleMesh, Vec3};
use std::io::{Cursor, Read, Write};
use std::path::Path;

const CONTENT_TYPES: &str = r#"<?xml version="1.0" encoding="UTF-8"?>
<Types xmlns="http://schemas.openxmlformats.org/package/2006/content-types">
 <Default Extension="rels" ContentType="application/vnd.openxmlformats-package.relationships+xml"/>
 <Default Extension="model" ContentType="application/vnd.ms-package.3dmanufacturing-3dmodel+xml"/>
</Types>
"#;

const RELS: &str = r#"<?xml version="1.0" encoding="UTF-8"?>
<Relationships xmlns="http://schemas.openxmlformats.org/package/2006/relationships">
 <Relationship Target="/3D/3dmodel.model" Id="rel0" Type="http://schemas.microsoft.com/3dmanufacturing/2013/01/3dmodel"/>
</Relationships>
"#;

/// Writes named meshes (metres) as one 3MF package in millimetres.
pub fn write_3mf(path: &Path, objects: &[(&str, &TriangleMesh)]) -> Result<(), IoError> {
    let mut model = String::from(
        "<?xml version=\"1.0\" encoding=\"UTF-8\"?>\n<model unit=\"millimeter\" xml:lang=\"en-US\" xmlns=\"http://schemas.microsoft.com/3dmanufacturing/core/2015/02\">\n <resources>\n",
    );
    for (k, (name, mesh)) in objects.iter().enumerate() {
        mesh.validate()
            .map_err(|e| IoError::invalid(path, format!("object {name:?}: {e}")))?;
        model.push_str(&format!(
            "  <object id=\"{}\" name=\"{}\" type=\"model\">\n   <mesh>\n    <vertices>\n",
            k + 1,
            escape(name)
        ));
        for v in &mesh.vertices {
            let mm = v * 1000.0;
            model.push_str(&format!(
                "     <vertex x=\"{}\" y=\"{}\" z=\"{}\"/>\n",
                mm.x as f32, mm.y as f32, mm.z as f32
            ));
        }
        model.push_str("    </vertices>\n    <triangles>\n");
        for t in &mesh.triangles {
            model.push_str(&format!(
                "     <triangle v1=\"{}\" v2=\"{}\" v3=\"{}\"/>\n",
                t[0], t[1], t[2]
            ));
        }
        model.push_str("    </triangles>\n   </mesh>\n  </object>\n");
    }
    model.push_str(" </resources>\n <build>\n");
    for k in 0..objects.len() {
        model.push_str(&format!("  <item objectid=\"{}\"/>\n", k + 1));
    }
    model.push_str(" </build>\n</model>\n");
    let zip_err = |e: zip::result::ZipError| IoError::invalid(path, format!("zip: {e}"));
    let io_err = |e: std::io::Error| IoError::invalid(path, format!("zip: {e}"));
    let mut zip = zip::ZipWriter::new(Cursor::new(Vec::new()));
    let opts = zip::write::SimpleFileOptions::default()
        .compression_method(zip::CompressionMethod::Deflated);
    for (name, body) in [
        ("[Content_Types].xml", CONTENT_TYPES),
        ("_rels/.rels", RELS),
        ("3D/3dmodel.model", model.as_str()),
    ] {
        zip.start_file(name, opts).map_err(zip_err)?;
        zip.write_all(body.as_bytes()).map_err(io_err)?;
    }
    let bytes = zip.finish().map_err(zip_err)?.into_inner();
    write_atomic(path, &bytes)
}

/// Reads every mesh object of a 3MF package, in metres.
pub fn read_3mf(path: &Path) -> Result<Vec<TriangleMesh>, IoError> {
    parse_3mf(path, &read_bytes(path)?)
}

/// Parses 3MF bytes (`path` names the source in errors).
pub fn parse_3mf(path: &Path, bytes: &[u8]) -> Result<Vec<TriangleMesh>, IoError> {
    let mut zip = zip::ZipArchive::new(Cursor::new(bytes))
        .map_err(|e| IoError::malformed(path, format!("not a 3MF (zip) package: {e}")))?;
    let mut read_part = |name: &str| -> Option<String> {
        let mut f = zip.by_name(name).ok()?;
        let mut s = String::new();
        f.read_to_string(&mut s).ok()?;
        Some(s)
    };
    let model_name = read_part("_rels/.rels")
        .and_then(|rels| {
            tags(&rels)
                .filter(|t| {
                    t.name == "Relationship"
                        && t.attr("Type").is_some_and(|v| v.ends_with("/3dmodel"))
                })
                .find_map(|t| {
                    t.attr("Target")
                        .map(|s| s.trim_start_matches('/').to_string())
                })
        })
        .unwrap_or_else(|| "3D/3dmodel.model".to_string());
    let model = read_part(&model_name).ok_or_else(|| {
        IoError::malformed(path, format!("no model part {model_name:?} in the package"))
    })?;
    parse_model(path, &model)
}

fn unit_scale(unit: &str) -> Option<f64> {
    Some(match unit {
        "micron" => 1e-6,
        "millimeter" => 1e-3,
        "centimeter" => 1e-2,
        "inch" => 0.0254,
        "foot" => 0.3048,
        "meter" => 1.0,
        _ => return None,
    })
}

fn parse_model(path: &Path, xml: &str) -> Result<Vec<TriangleMesh>, IoError> {
    let bad = |m: String| IoError::malformed(path, m);
    let mut scale = 1e-3;
    let mut meshes = Vec::new();
    let mut current: Option<TriangleMesh> = None;
    for t in tags(xml) {
        let num = |k: &str| -> Result<f64, IoError> {
            t.attr(k)
                .and_then(|v| v.trim().parse::<f64>().ok())
                .filter(|v| v.is_finite())
                .ok_or_else(|| bad(format!("<{}> without a valid {k}", t.name)))
        };
        match (t.name, t.closing) {
            ("model", false) => {
                if let Some(u) = t.attr("unit") {
                    scale = unit_scale(u).ok_or_else(|| bad(format!("unknown unit {u:?}")))?;
                }
            }
            ("mesh", false) => current = Some(TriangleMesh::default()),
            ("mesh", true) => {
                if let Some(m) = current.take() {
                    let n = m.vertices.len();
                    if m.triangles.iter().flatten().any(|&i| i as usize >= n) {
                        return Err(bad(format!(
                            "object {} has a triangle index beyond its {n} vertices",
                            meshes.len() + 1
                        )));
                    }
                    meshes.push(m);
                }
            }
            ("vertex", false) => {
                let m = current
                    .as_mut()
                    .ok_or_else(|| bad("<vertex> outside a <mesh>".into()))?;
                m.vertices
                    .push(Vec3::new(num("x")?, num("y")?, num("z")?) * scale);
            }
            ("triangle", false) => {
                let m = current
                    .as_mut()
                    .ok_or_else(|| bad("<triangle> outside a <mesh>".into()))?;
                let idx = |k: &str| -> Result<u32, IoError> {
                    t.attr(k)
                        .and_then(|v| v.trim().parse::<u32>().ok())
                        .ok_or_else(|| bad(format!("<triangle> without a valid {k}")))
                };
                m.triangles.push([idx("v1")?, idx("v2")?, idx("v3")?]);
            }
            _ => {}
        }
    }
    Ok(meshes)
}

/// One XML tag: name without namespace prefix, raw attribute text.
struct Tag<'a> {
    name: &'a str,
    attrs: &'a str,
    closing: bool,
}

impl<'a> Tag<'a> {
    fn attr(&self, key: &str) -> Option<&'a str> {
        let mut rest = self.attrs;
        while let Some(eq) = rest.find('=') {
            let k = rest[..eq].trim();
            let k = k.rsplit(':').next().unwrap_or(k);
            let after = rest[eq + 1..].trim_start();
            let quote = after.chars().next()?;
            if quote != '"' && quote != '\'' {
                return None;
            }
            let end = after[1..].find(quote)?;
            let v = &after[1..1 + end];
            if k == key {
                return Some(v);
            }
            rest = &after[end + 2..];
        }
        None
    }
}

fn tags(xml: &str) -> impl Iterator<Item = Tag<'_>> {
    xml.split('<').skip(1).filter_map(|chunk| {
        let body = chunk.split('>').next()?;
        if body.starts_with('?') || body.starts_with('!') {
            return None;
        }
        let (closing, body) = match body.strip_prefix('/') {
            Some(b) => (true, b),
            None => (false, body),
        };
        let body = body.strip_suffix('/').unwrap_or(body);
        let split = body.find(|c: char| c.is_whitespace()).unwrap_or(body.len());
        let full = &body[..split];
        let name = full.rsplit(':').next().unwrap_or(full);
        Some(Tag {
            name,
            attrs: &body[split..],
            closing,
        })
    })
}

fn escape(s: &str) -> String {
    s.replace('&', "&amp;")
        .replace('<', "&lt;")
        .replace('>', "&gt;")
        .replace('"', "&quot;")
}
