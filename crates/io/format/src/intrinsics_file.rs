//! `intrinsic_{n}.data`: the 3x3 camera matrix as raw float32.
//!
//! Canonical: 36 bytes, column-major as iOS writes a `simd_float3x3`
//! (`fx 0 0, 0 fy 0, cx cy 1`), referred to the JPEG's pixel grid. Accepted
//! (FORMAT.md): a 48-byte raw `simd_float3x3` (three columns of four floats,
//! the fourth padding), row-major files (detected by where the `0 0 1` row
//! sits), and matrices referred to a larger reference grid (from
//! `meta.json`, else inferred from the principal point: `2 cx` is close to
//! the reference width).

use f2e_geom::PinholeCamera;

/// How the 9 values were laid out in the file.
#[derive(Clone, Copy, Debug, PartialEq, Eq, serde::Serialize)]
pub enum MatrixLayout {
    /// 36 bytes, column-major (canonical).
    ColumnMajor36,
    /// 48 bytes, column-major with a padding float after each column.
    ColumnMajor48,
    /// 36 bytes, row-major.
    RowMajor36,
    /// 48 bytes, row-major with padding.
    RowMajor48,
}

/// The intrinsics as stored, in the file's reference grid.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct RawIntrinsics {
    /// Focal length x, reference pixels.
    pub fx: f64,
    /// Focal length y, reference pixels.
    pub fy: f64,
    /// Principal point x, reference pixels.
    pub cx: f64,
    /// Principal point y, reference pixels.
    pub cy: f64,
    /// How the file laid them out.
    pub layout: MatrixLayout,
}

/// Reference grids iOS refers intrinsics to (`intrinsicMatrixReferenceDimensions`).
const KNOWN_REFERENCES: [(f64, f64); 10] = [
    (4032.0, 3024.0),
    (3088.0, 2316.0),
    (2016.0, 1512.0),
    (1920.0, 1440.0),
    (1280.0, 960.0),
    (640.0, 480.0),
    (3840.0, 2160.0),
    (1920.0, 1080.0),
    (1280.0, 720.0),
    (640.0, 360.0),
];

/// Decodes the bytes of an intrinsics file.
pub fn parse_intrinsics(bytes: &[u8]) -> Result<RawIntrinsics, String> {
    let floats: Vec<f32> = bytes
        .chunks_exact(4)
        .map(|c| f32::from_le_bytes([c[0], c[1], c[2], c[3]]))
        .collect();
    let (m, padded): ([f32; 9], bool) = match bytes.len() {
        36 => {
            let mut m = [0.0; 9];
            m.copy_from_slice(&floats);
            (m, false)
        }
        48 => {
            let mut m = [0.0; 9];
            for (i, idx) in [0, 1, 2, 4, 5, 6, 8, 9, 10].iter().enumerate() {
                m[i] = floats[*idx];
            }
            (m, true)
        }
        n => {
            return Err(format!(
                "{n} bytes; expected 36 (9 float32) or 48 (a simd_float3x3)"
            ));
        }
    };
    if m.iter().any(|v| !v.is_finite()) {
        return Err(format!("non-finite values in the matrix {m:?}"));
    }
    let near0 = |v: f32| v.abs() < 1e-6;
    // Column-major: fx 0 0 | 0 fy 0 | cx cy 1. Row-major: fx 0 cx | 0 fy cy | 0 0 1.
    let col = near0(m[1]) && near0(m[2]) && near0(m[5]) && (m[6] != 0.0 || m[7] != 0.0);
    let row = near0(m[1]) && near0(m[6]) && near0(m[7]) && (m[2] != 0.0 || m[5] != 0.0);
    let (fx, fy, cx, cy, layout) = if col {
        (
            m[0],
            m[4],
            m[6],
            m[7],
            if padded {
                MatrixLayout::ColumnMajor48
            } else {
                MatrixLayout::ColumnMajor36
            },
        )
    } else if row {
        (
            m[0],
            m[4],
            m[2],
            m[5],
            if padded {
                MatrixLayout::RowMajor48
            } else {
                MatrixLayout::RowMajor36
            },
        )
    } else {
        return Err(format!(
            "not a pinhole matrix (fx 0 cx, 0 fy cy, 0 0 1) in either order: {m:?}"
        ));
    };
    if (m[8] - 1.0).abs() > 1e-3 {
        return Err(format!(
            "the matrix's bottom-right entry is {} instead of 1",
            m[8]
        ));
    }
    if fx <= 0.0 || fy <= 0.0 || cx <= 0.0 || cy <= 0.0 {
        return Err(format!(
            "non-positive focal length or principal point: fx={fx} fy={fy} cx={cx} cy={cy}"
        ));
    }
    Ok(RawIntrinsics {
        fx: fx as f64,
        fy: fy as f64,
        cx: cx as f64,
        cy: cy as f64,
        layout,
    })
}

/// Picks the reference grid of `raw`: `meta_reference` if given, else the
/// image, depth or a known iOS grid whose width is closest to `2 cx`
/// (within 25 %), else `2 cx` itself. Returns the grid and how it was chosen.
pub fn reference_grid(
    raw: &RawIntrinsics,
    depth_size: (u32, u32),
    image_size: Option<(u32, u32)>,
    meta_reference: Option<(f64, f64)>,
) -> ((f64, f64), String) {
    if let Some(r) = meta_reference {
        return (r, "meta.json".to_string());
    }
    let aspect = depth_size.0 as f64 / depth_size.1 as f64;
    let mut candidates: Vec<((f64, f64), &str)> = Vec::new();
    if let Some((w, h)) = image_size {
        candidates.push(((w as f64, h as f64), "the image grid"));
    }
    candidates.push(((depth_size.0 as f64, depth_size.1 as f64), "the depth grid"));
    for (w, h) in KNOWN_REFERENCES {
        candidates.push(((w, h), "an iOS reference grid"));
        candidates.push(((h, w), "an iOS reference grid (portrait)"));
    }
    let score = |w: f64| (2.0 * raw.cx / w).ln().abs();
    let best = candidates
        .iter()
        .filter(|((w, h), _)| ((w / h) / aspect - 1.0).abs() < 0.02)
        .min_by(|a, b| score(a.0.0).total_cmp(&score(b.0.0)));
    match best {
        Some((r, why)) if score(r.0) < 1.25f64.ln() => {
            (*r, format!("{why}, from the principal point"))
        }
        _ => {
            let w = 2.0 * raw.cx;
            ((w, w / aspect), "2 cx (no known grid fits)".to_string())
        }
    }
}

/// The camera of a depth map of `depth_size`, from intrinsics referred to `reference`.
pub fn camera_for(
    raw: &RawIntrinsics,
    reference: (f64, f64),
    depth_size: (u32, u32),
) -> Result<PinholeCamera, String> {
    let sx = depth_size.0 as f64 / reference.0;
    let sy = depth_size.1 as f64 / reference.1;
    PinholeCamera::new(
        raw.fx * sx,
        raw.fy * sy,
        raw.cx * sx,
        raw.cy * sy,
        depth_size.0,
        depth_size.1,
    )
    .map_err(|e| {
        format!(
            "intrinsics referred to {}x{}: {e}",
            reference.0, reference.1
        )
    })
}

/// Canonical 36-byte column-major encoding of `camera`'s matrix.
pub fn encode_intrinsics(camera: &PinholeCamera) -> Vec<u8> {
    let m = [
        camera.fx, 0.0, 0.0, 0.0, camera.fy, 0.0, camera.cx, camera.cy, 1.0,
    ];
    m.iter().flat_map(|v| (*v as f32).to_le_bytes()).collect()
}

#[cfg(test)]
mod tests {
    use super::*;

    fn bytes(v: &[f32]) -> Vec<u8> {
        v.iter().flat_map(|x| x.to_le_bytes()).collect()
    }

    #[test]
    fn all_four_layouts_decode_to_the_same_values() {
        let (fx, fy, cx, cy) = (500.0f32, 501.0, 321.0, 239.0);
        let col = [fx, 0.0, 0.0, 0.0, fy, 0.0, cx, cy, 1.0];
        let row = [fx, 0.0, cx, 0.0, fy, cy, 0.0, 0.0, 1.0];
        let pad = |m: &[f32; 9]| {
            vec![
                m[0], m[1], m[2], 0.0, m[3], m[4], m[5], 0.0, m[6], m[7], m[8], 0.0,
            ]
        };
        for (b, layout) in [
            (bytes(&col), MatrixLayout::ColumnMajor36),
            (bytes(&row), MatrixLayout::RowMajor36),
            (bytes(&pad(&col)), MatrixLayout::ColumnMajor48),
            (bytes(&pad(&row)), MatrixLayout::RowMajor48),
        ] {
            let r = parse_intrinsics(&b).expect("valid");
            assert_eq!(r.layout, layout);
            assert_eq!((r.fx, r.fy, r.cx, r.cy), (500.0, 501.0, 321.0, 239.0));
        }
    }

    #[test]
    fn bad_matrices_are_rejected() {
        assert!(parse_intrinsics(&[0u8; 35]).is_err());
        assert!(
            parse_intrinsics(&bytes(&[f32::NAN, 0.0, 0.0, 0.0, 1.0, 0.0, 1.0, 1.0, 1.0])).is_err()
        );
        assert!(parse_intrinsics(&bytes(&[1.0; 9])).is_err());
        assert!(
            parse_intrinsics(&bytes(&[
                500.0, 0.0, 0.0, 0.0, 500.0, 0.0, 320.0, 240.0, 2.0
            ]))
            .is_err()
        );
    }

    #[test]
    fn reference_grid_is_found_from_the_principal_point() {
        let raw = RawIntrinsics {
            fx: 2800.0,
            fy: 2800.0,
            cx: 2010.0,
            cy: 1510.0,
            layout: MatrixLayout::ColumnMajor36,
        };
        let (r, _) = reference_grid(&raw, (640, 480), Some((640, 480)), None);
        assert_eq!(r, (4032.0, 3024.0));
        let cam = camera_for(&raw, r, (640, 480)).expect("valid");
        assert!((cam.fx - 2800.0 * 640.0 / 4032.0).abs() < 1e-9);
        let raw = RawIntrinsics {
            fx: 220.0,
            fy: 220.0,
            cx: 161.0,
            cy: 119.0,
            layout: MatrixLayout::ColumnMajor36,
        };
        let (r, _) = reference_grid(&raw, (320, 240), Some((640, 480)), None);
        assert_eq!(r, (320.0, 240.0));
    }
}
