//! `report.html`: a self-contained page (no network, no external files) with
//! the trajectory plot, residual plots, per-stage timings, metrics and a
//! WebGL viewer of the ear model and the earplug.

mod svg;

use f2e_geom::{TriangleMesh, Vec3};
pub use svg::{Series, bar_chart, histogram, line_plot};

/// A mesh shown in the viewer.
pub struct ViewerMesh<'a> {
    /// Name shown beside its checkbox.
    pub name: &'a str,
    /// RGB in [0, 1].
    pub color: [f32; 3],
    /// Opacity in (0, 1].
    pub alpha: f32,
    /// The mesh, metres.
    pub mesh: &'a TriangleMesh,
}

/// Everything the page shows.
#[derive(Default)]
pub struct ReportData<'a> {
    /// Page title.
    pub title: String,
    /// Key facts shown first (label, value).
    pub facts: Vec<(String, String)>,
    /// Metrics against ground truth, if any (label, value).
    pub metrics: Vec<(String, String)>,
    /// The self-calibration's estimates, with their one-sigma uncertainties
    /// where the graph gives them (label, value).
    pub calibration: Vec<(String, String)>,
    /// Per-stage wall times (stage, seconds).
    pub stage_seconds: Vec<(String, f64)>,
    /// Estimated camera positions (world, metres).
    pub trajectory: Vec<Vec3>,
    /// True camera positions aligned to the estimate, if known.
    pub trajectory_truth: Option<Vec<Vec3>>,
    /// Per factor type after optimisation: (type, RMS whitened residual).
    pub residuals: Vec<(String, f64)>,
    /// Per-edge whitened residual norms, if the solver reports them (histograms).
    pub residual_samples: Vec<(String, Vec<f64>)>,
    /// Meshes for the 3D viewer.
    pub meshes: Vec<ViewerMesh<'a>>,
    /// Warnings collected on the way.
    pub warnings: Vec<String>,
    /// The summary as pretty JSON, shown folded at the end.
    pub summary_json: String,
}

const VIEWER_JS: &str = include_str!("report/viewer.js");
const STYLE: &str = "body{font-family:system-ui,sans-serif;margin:2em auto;max-width:1100px;color:#222}\
table{border-collapse:collapse;margin:0.5em 0}td,th{border:1px solid #ccc;padding:3px 9px;text-align:left}\
th{background:#f0f0f3}.row{display:flex;flex-wrap:wrap;gap:12px}canvas{width:100%;height:520px;border:1px solid #ccc}\
.warn{color:#a0522d}pre{background:#f6f6f8;padding:8px;overflow:auto;max-height:400px}";

/// Renders the page.
pub fn render_html(data: &ReportData<'_>) -> String {
    let mut h = String::with_capacity(1 << 20);
    h += "<!DOCTYPE html><html lang=\"en\"><head><meta charset=\"utf-8\"><title>";
    h += &escape(&data.title);
    h += "</title><style>";
    h += STYLE;
    h += "</style></head><body><h1>";
    h += &escape(&data.title);
    h += "</h1>";
    h += &table("Summary", &data.facts);
    if !data.metrics.is_empty() {
        h += &table("Against ground truth", &data.metrics);
    }
    if !data.calibration.is_empty() {
        h += &table("Calibration (estimated)", &data.calibration);
    }
    if !data.meshes.is_empty() {
        h += "<h2>Ear model and earplug</h2><div id=\"f2e-viewer-controls\"></div><canvas id=\"f2e-viewer\"></canvas>";
        h += "<p>Drag to orbit, scroll to zoom, double-click to reset.</p>";
    }
    h += "<h2>Trajectory</h2><div class=\"row\">";
    for (a, b, name) in [
        (0usize, 2usize, "top view (x, z)"),
        (0, 1, "front view (x, y)"),
    ] {
        let mut series = vec![Series {
            label: "estimate".into(),
            color: "#1f77b4".into(),
            points: data
                .trajectory
                .iter()
                .map(|p| (p[a] * 1e3, p[b] * 1e3))
                .collect(),
        }];
        if let Some(t) = &data.trajectory_truth {
            series.push(Series {
                label: "truth".into(),
                color: "#d62728".into(),
                points: t.iter().map(|p| (p[a] * 1e3, p[b] * 1e3)).collect(),
            });
        }
        h += &line_plot(
            &series,
            &format!("camera positions, {name}"),
            "mm",
            "mm",
            520,
            360,
            true,
        );
    }
    h += "</div><h2>Residuals after optimisation</h2>";
    if !data.residuals.is_empty() {
        h += &bar_chart(
            &data.residuals,
            "RMS whitened residual per factor type",
            700,
            40 + 26 * data.residuals.len() as u32,
        );
    }
    h += "<div class=\"row\">";
    for (kind, values) in &data.residual_samples {
        h += &histogram(values, &format!("{kind} (whitened)"), 340, 240);
    }
    h += "</div><h2>Time per stage</h2>";
    h += &bar_chart(
        &data.stage_seconds,
        "wall time (s)",
        700,
        40 + 26 * data.stage_seconds.len() as u32,
    );
    if !data.warnings.is_empty() {
        h += "<h2>Warnings</h2><ul>";
        for w in &data.warnings {
            h += &format!("<li class=\"warn\">{}</li>", escape(w));
        }
        h += "</ul>";
    }
    h += "<details><summary>summary.json</summary><pre>";
    h += &escape(&data.summary_json);
    h += "</pre></details>";
    if !data.meshes.is_empty() {
        h += "<script type=\"application/json\" id=\"f2e-meshes\">";
        h += &meshes_json(&data.meshes);
        h += "</script><script>";
        h += VIEWER_JS;
        h += "</script>";
    }
    h += "</body></html>\n";
    h
}

fn table(title: &str, rows: &[(String, String)]) -> String {
    let mut s = format!("<h2>{}</h2><table>", escape(title));
    for (k, v) in rows {
        s += &format!("<tr><th>{}</th><td>{}</td></tr>", escape(k), escape(v));
    }
    s + "</table>"
}

fn meshes_json(meshes: &[ViewerMesh<'_>]) -> String {
    let items: Vec<serde_json::Value> = meshes
        .iter()
        .map(|m| {
            let mut pos = Vec::with_capacity(m.mesh.vertices.len() * 12);
            for v in &m.mesh.vertices {
                for k in 0..3 {
                    pos.extend_from_slice(&(v[k] as f32).to_le_bytes());
                }
            }
            let mut idx = Vec::with_capacity(m.mesh.triangles.len() * 12);
            for t in &m.mesh.triangles {
                for i in t {
                    idx.extend_from_slice(&i.to_le_bytes());
                }
            }
            serde_json::json!({
                "name": m.name, "color": m.color, "alpha": m.alpha,
                "positions": base64(&pos), "indices": base64(&idx),
            })
        })
        .collect();
    // `</` cannot appear in base64 or our names after escaping, so the JSON is safe inside <script>.
    serde_json::Value::Array(items)
        .to_string()
        .replace("</", "<\\/")
}

/// HTML-escapes text.
pub fn escape(s: &str) -> String {
    s.replace('&', "&amp;")
        .replace('<', "&lt;")
        .replace('>', "&gt;")
        .replace('"', "&quot;")
}

/// Standard base64 with padding.
pub fn base64(bytes: &[u8]) -> String {
    const A: &[u8; 64] = b"ABCDEFGHIJKLMNOPQRSTUVWXYZabcdefghijklmnopqrstuvwxyz0123456789+/";
    let mut out = String::with_capacity(bytes.len().div_ceil(3) * 4);
    for chunk in bytes.chunks(3) {
        let b = [
            chunk[0],
            *chunk.get(1).unwrap_or(&0),
            *chunk.get(2).unwrap_or(&0),
        ];
        let n = ((b[0] as u32) << 16) | ((b[1] as u32) << 8) | b[2] as u32;
        out.push(A[(n >> 18) as usize & 63] as char);
        out.push(A[(n >> 12) as usize & 63] as char);
        out.push(if chunk.len() > 1 {
            A[(n >> 6) as usize & 63] as char
        } else {
            '='
        });
        out.push(if chunk.len() > 2 {
            A[n as usize & 63] as char
        } else {
            '='
        });
    }
    out
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn base64_matches_rfc4648_vectors() {
        for (input, expected) in [
            ("", ""),
            ("f", "Zg=="),
            ("fo", "Zm8="),
            ("foo", "Zm9v"),
            ("foob", "Zm9vYg=="),
            ("fooba", "Zm9vYmE="),
            ("foobar", "Zm9vYmFy"),
        ] {
            assert_eq!(base64(input.as_bytes()), expected);
        }
    }

    #[test]
    fn page_is_self_contained_and_escaped() {
        let mesh = TriangleMesh::new(vec![Vec3::zeros(), Vec3::x(), Vec3::y()], vec![[0, 1, 2]]);
        let data = ReportData {
            title: "scan <1>".into(),
            facts: vec![("frames".into(), "100".into())],
            trajectory: vec![Vec3::zeros(), Vec3::new(0.01, 0.0, 0.02)],
            residuals: vec![("imu".into(), 0.4)],
            residual_samples: vec![("imu".into(), vec![0.1, 0.5, 1.0])],
            stage_seconds: vec![("read".into(), 0.5)],
            meshes: vec![ViewerMesh {
                name: "ear",
                color: [0.8, 0.6, 0.5],
                alpha: 1.0,
                mesh: &mesh,
            }],
            ..Default::default()
        };
        let html = render_html(&data);
        // Nothing is fetched: no URL but the SVG namespace, no external scripts or images.
        let without_ns = html.replace("http://www.w3.org/2000/svg", "");
        assert!(html.contains("scan &lt;1&gt;"));
        assert!(
            !without_ns.contains("http://")
                && !without_ns.contains("https://")
                && !html.contains("src=\"")
        );
        assert!(html.contains("f2e-meshes") && html.contains("<svg"));
    }
}
