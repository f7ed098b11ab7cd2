//! A small software renderer for documentation pictures: orthographic,
//! z-buffered, Lambert-shaded views of meshes into an RGB buffer. No window,
//! no GPU; the caller encodes the buffer (PNG) with f2e_io or `image`.

use f2e_geom::{TriangleMesh, Vec3};

/// An 8-bit sRGB image, rows top to bottom, `3 * width * height` bytes.
#[derive(Clone, Debug, PartialEq, Eq)]
pub struct RgbBuffer {
    /// Width, pixels.
    pub width: u32,
    /// Height, pixels.
    pub height: u32,
    /// Interleaved RGB bytes.
    pub pixels: Vec<u8>,
}

/// Background colour.
const BACKGROUND: [u8; 3] = [250, 250, 250];
/// Fraction of the tile left as margin around the meshes.
const MARGIN: f64 = 0.05;
/// Light that reaches faces turned away from the light.
const AMBIENT: f64 = 0.25;

fn linear_to_srgb(c: f32) -> f64 {
    let c = c.clamp(0.0, 1.0) as f64;
    if c <= 0.003_130_8 {
        12.92 * c
    } else {
        1.055 * c.powf(1.0 / 2.4) - 0.055
    }
}

/// Renders every mesh (with its vertex colours if it has them, else the
/// given sRGB colour) once per view direction, tiles side by side, each tile
/// `width` x `height`. A view direction points from the scene towards the
/// viewer (`Vec3::z()` = seen from +z); all views share one scale so sizes
/// compare across tiles.
pub fn render_views(
    meshes: &[(&TriangleMesh, [u8; 3])],
    width: u32,
    height: u32,
    view_dirs: &[Vec3],
) -> RgbBuffer {
    let tiles = view_dirs.len().max(1) as u32;
    let total_w = width * tiles;
    let mut pixels = Vec::with_capacity(3 * (total_w * height) as usize);
    for _ in 0..total_w * height {
        pixels.extend_from_slice(&BACKGROUND);
    }
    let mut out = RgbBuffer {
        width: total_w,
        height,
        pixels,
    };
    let points = meshes.iter().flat_map(|(m, _)| m.vertices.iter());
    let (lo, hi) = points.fold(
        (Vec3::repeat(f64::INFINITY), Vec3::repeat(f64::NEG_INFINITY)),
        |(lo, hi), p| (lo.inf(p), hi.sup(p)),
    );
    if !(lo.iter().all(|v| v.is_finite()) && hi.iter().all(|v| v.is_finite()))
        || width == 0
        || height == 0
    {
        return out;
    }
    let center = (lo + hi) / 2.0;
    let radius = ((hi - lo).norm() / 2.0).max(1e-12);
    let scale = (1.0 - 2.0 * MARGIN) * width.min(height) as f64 / (2.0 * radius);
    for (tile, dir) in view_dirs.iter().enumerate() {
        let Some(view) = dir.try_normalize(1e-12) else {
            continue;
        };
        let helper = if view.z.abs() < 0.9 {
            Vec3::z()
        } else {
            Vec3::y()
        };
        let right = helper.cross(&view).normalize();
        let up = view.cross(&right);
        let mut zbuf = vec![f64::NEG_INFINITY; (width * height) as usize];
        for (mesh, base) in meshes {
            render_mesh(
                &mut out,
                &mut zbuf,
                tile as u32 * width,
                width,
                height,
                mesh,
                *base,
                (center, right, up, view, scale),
            );
        }
    }
    out
}

type Frame = (Vec3, Vec3, Vec3, Vec3, f64);

#[allow(clippy::too_many_arguments)]
fn render_mesh(
    out: &mut RgbBuffer,
    zbuf: &mut [f64],
    x0: u32,
    width: u32,
    height: u32,
    mesh: &TriangleMesh,
    base: [u8; 3],
    (center, right, up, view, scale): Frame,
) {
    let screen: Vec<(f64, f64, f64)> = mesh
        .vertices
        .iter()
        .map(|p| {
            let d = p - center;
            (
                width as f64 / 2.0 + scale * d.dot(&right),
                height as f64 / 2.0 - scale * d.dot(&up),
                d.dot(&view),
            )
        })
        .collect();
    let color_of = |v: u32| -> [f64; 3] {
        match &mesh.colors {
            Some(c) => c[v as usize].map(linear_to_srgb),
            None => base.map(|b| b as f64 / 255.0),
        }
    };
    for (t, tri) in mesh.triangles.iter().enumerate() {
        let [a, b, c] = mesh.triangle_vertices(t);
        let Some(n) = (b - a).cross(&(c - a)).try_normalize(1e-30) else {
            continue;
        };
        // Headlight; back faces are drawn darker so the inside of a cut shows.
        let facing = n.dot(&view);
        let shade = if facing >= 0.0 {
            AMBIENT + (1.0 - AMBIENT) * facing
        } else {
            AMBIENT + 0.4 * (1.0 - AMBIENT) * -facing
        };
        let [s0, s1, s2] = tri.map(|v| screen[v as usize]);
        let [c0, c1, c2] = tri.map(color_of);
        let min_x = s0.0.min(s1.0).min(s2.0).floor().max(0.0) as i64;
        let max_x = s0.0.max(s1.0).max(s2.0).ceil().min(width as f64 - 1.0) as i64;
        let min_y = s0.1.min(s1.1).min(s2.1).floor().max(0.0) as i64;
        let max_y = s0.1.max(s1.1).max(s2.1).ceil().min(height as f64 - 1.0) as i64;
        let area = (s1.0 - s0.0) * (s2.1 - s0.1) - (s2.0 - s0.0) * (s1.1 - s0.1);
        if area.abs() < 1e-12 {
            continue;
        }
        for y in min_y..=max_y {
            for x in min_x..=max_x {
                let (px, py) = (x as f64 + 0.5, y as f64 + 0.5);
                let w0 = ((s1.0 - px) * (s2.1 - py) - (s2.0 - px) * (s1.1 - py)) / area;
                let w1 = ((s2.0 - px) * (s0.1 - py) - (s0.0 - px) * (s2.1 - py)) / area;
                let w2 = 1.0 - w0 - w1;
                if w0 < 0.0 || w1 < 0.0 || w2 < 0.0 {
                    continue;
                }
                let z = w0 * s0.2 + w1 * s1.2 + w2 * s2.2;
                let zi = (x + width as i64 * y) as usize;
                if z <= zbuf[zi] {
                    continue;
                }
                zbuf[zi] = z;
                let o = 3 * (x0 as usize + x as usize + out.width as usize * y as usize);
                for k in 0..3 {
                    let col = w0 * c0[k] + w1 * c1[k] + w2 * c2[k];
                    out.pixels[o + k] = (255.0 * (col * shade).clamp(0.0, 1.0)).round() as u8;
                }
            }
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_triangle_facing_the_viewer_is_drawn_and_occludes() {
        let near = TriangleMesh::new(
            vec![
                Vec3::new(-1.0, -1.0, 1.0),
                Vec3::new(1.0, -1.0, 1.0),
                Vec3::new(0.0, 1.0, 1.0),
            ],
            vec![[0, 1, 2]],
        );
        let far = TriangleMesh::new(
            vec![
                Vec3::new(-1.0, -1.0, 0.0),
                Vec3::new(1.0, -1.0, 0.0),
                Vec3::new(0.0, 1.0, 0.0),
            ],
            vec![[0, 1, 2]],
        );
        let img = render_views(
            &[(&far, [0, 0, 255]), (&near, [255, 0, 0])],
            64,
            48,
            &[Vec3::z(), -Vec3::z()],
        );
        assert_eq!(
            (img.width, img.height, img.pixels.len()),
            (128, 48, 3 * 128 * 48)
        );
        let px = |x: usize, y: usize| &img.pixels[3 * (x + 128 * y)..3 * (x + 128 * y) + 3];
        // From +z the red (near) triangle covers the centre at full light.
        assert_eq!(px(32, 26), &[255, 0, 0]);
        // From -z the blue one is in front (its back face: darker).
        let back = px(96, 26);
        assert!(back[2] > 50 && back[0] == 0, "{back:?}");
        assert_eq!(px(0, 0), &BACKGROUND);
    }
}
