//! `depth_{n}.data`: raw little-endian float32 (or float16, where
//! `meta.json` says so) depth, row-major, row 0 at the top.
//!
//! The size follows from the file length and the JPEG's aspect ratio: the
//! depth map is the JPEG's size divided by an integer factor (640x480 JPEG:
//! 640x480, 320x240, 160x120, ...), or failing that one of the TrueDepth
//! sizes of domain-facts §1.

use crate::meta::{DepthEncoding, DepthQuantity, MetaHints};

/// Depth sizes the TrueDepth camera produces (landscape; the portrait
/// transposes are accepted too).
pub const TRUEDEPTH_SIZES: [(u32, u32); 6] = [
    (640, 480),
    (640, 360),
    (320, 240),
    (320, 180),
    (160, 120),
    (160, 90),
];

/// The inferred layout of a depth file.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct DepthLayout {
    /// Width, pixels.
    pub width: u32,
    /// Height, pixels.
    pub height: u32,
    /// Value encoding.
    pub encoding: DepthEncoding,
}

/// Works out width, height and encoding of a depth file of `len` bytes next
/// to a JPEG of `image_size`. `Err` says why no size fits; the `Option` is
/// a note when the size was not the JPEG's.
pub fn infer_depth_layout(
    len: usize,
    image_size: Option<(u32, u32)>,
    hints: &MetaHints,
) -> Result<(DepthLayout, Option<String>), String> {
    let encoding = hints.depth_encoding.unwrap_or(DepthEncoding::Float32);
    let bpp = bytes_per_value(encoding);
    if len == 0 {
        return Err("the depth file is empty".into());
    }
    if let Some((w, h)) = hints.depth_size {
        let expected = w as usize * h as usize * bpp;
        if len != expected {
            return Err(format!(
                "{len} bytes, but meta.json says {w}x{h} at {bpp} bytes per pixel ({expected} bytes)"
            ));
        }
        return Ok((
            DepthLayout {
                width: w,
                height: h,
                encoding,
            },
            None,
        ));
    }
    if !len.is_multiple_of(bpp) {
        return Err(format!(
            "{len} bytes is not a whole number of {bpp}-byte values (truncated?)"
        ));
    }
    let n = len / bpp;
    if let Some((wi, hi)) = image_size {
        for k in 1..=16u32 {
            if wi % k == 0 && hi % k == 0 && (wi / k) as usize * (hi / k) as usize == n {
                let note = (k != 1).then(|| {
                    format!(
                        "depth {}x{} is the {wi}x{hi} image divided by {k}",
                        wi / k,
                        hi / k
                    )
                });
                return Ok((
                    DepthLayout {
                        width: wi / k,
                        height: hi / k,
                        encoding,
                    },
                    note,
                ));
            }
        }
    }
    let portrait = image_size.is_some_and(|(w, h)| h > w);
    for (w, h) in TRUEDEPTH_SIZES {
        let (w, h) = if portrait { (h, w) } else { (w, h) };
        for (w, h) in [(w, h), (h, w)] {
            if w as usize * h as usize == n {
                let note = format!(
                    "depth size {w}x{h} inferred from the file length; it does not match the image {}",
                    image_size.map_or("(none)".to_string(), |(a, b)| format!("{a}x{b}"))
                );
                return Ok((
                    DepthLayout {
                        width: w,
                        height: h,
                        encoding,
                    },
                    Some(note),
                ));
            }
        }
    }
    Err(format!(
        "{n} values fit no depth resolution (image {}; TrueDepth sizes 640x480, 640x360, 320x240, 320x180, 160x120)",
        image_size.map_or("unknown".to_string(), |(a, b)| format!("{a}x{b}"))
    ))
}

/// Decodes depth bytes into metres: invalid (0, negative, NaN, inf, beyond
/// `max_depth_m`) becomes NaN. `bytes` must match `layout` (checked by
/// [`infer_depth_layout`]); a short buffer yields a short map.
pub fn decode_depth(
    bytes: &[u8],
    encoding: DepthEncoding,
    quantity: DepthQuantity,
    max_depth_m: f32,
) -> Vec<f32> {
    // NaN fails both comparisons; so does +inf against a finite bound.
    let max = if max_depth_m.is_finite() {
        max_depth_m
    } else {
        f32::MAX
    };
    let valid = move |z: f32| if z > 0.0 && z <= max { z } else { f32::NAN };
    let mut out = vec![0.0f32; bytes.len() / bytes_per_value(encoding)];
    // One loop per encoding and quantity: a load, a conversion and a select
    // per value.
    match (encoding, quantity) {
        (DepthEncoding::Float32, DepthQuantity::DepthM) => {
            for (o, c) in out.iter_mut().zip(bytes.chunks_exact(4)) {
                *o = valid(f32::from_le_bytes([c[0], c[1], c[2], c[3]]));
            }
        }
        (DepthEncoding::Float32, DepthQuantity::DisparityPerM) => {
            for (o, c) in out.iter_mut().zip(bytes.chunks_exact(4)) {
                *o = valid(1.0 / f32::from_le_bytes([c[0], c[1], c[2], c[3]]));
            }
        }
        (DepthEncoding::Float16, DepthQuantity::DepthM) => {
            for (o, c) in out.iter_mut().zip(bytes.chunks_exact(2)) {
                *o = valid(f16_to_f32(u16::from_le_bytes([c[0], c[1]])));
            }
        }
        (DepthEncoding::Float16, DepthQuantity::DisparityPerM) => {
            for (o, c) in out.iter_mut().zip(bytes.chunks_exact(2)) {
                *o = valid(1.0 / f16_to_f32(u16::from_le_bytes([c[0], c[1]])));
            }
        }
    }
    out
}

/// Bytes per value of `encoding`.
fn bytes_per_value(encoding: DepthEncoding) -> usize {
    match encoding {
        DepthEncoding::Float32 => 4,
        DepthEncoding::Float16 => 2,
    }
}

/// IEEE 754 binary16 to f32.
pub fn f16_to_f32(h: u16) -> f32 {
    let sign = if h & 0x8000 != 0 { -1.0 } else { 1.0 };
    let exp = ((h >> 10) & 0x1f) as i32;
    let mant = (h & 0x3ff) as f32;
    match exp {
        0 => sign * mant * 2f32.powi(-24),
        31 => {
            if mant == 0.0 {
                sign * f32::INFINITY
            } else {
                f32::NAN
            }
        }
        e => sign * (1.0 + mant / 1024.0) * 2f32.powi(e - 15),
    }
}

/// f32 to IEEE 754 binary16 (round to nearest; for writing test variants).
pub fn f32_to_f16(v: f32) -> u16 {
    if v.is_nan() {
        return 0x7e00;
    }
    let sign = if v.is_sign_negative() { 0x8000u16 } else { 0 };
    let a = v.abs();
    if a >= 65520.0 {
        return sign | 0x7c00;
    }
    if a < 2f32.powi(-24) * 0.5 {
        return sign;
    }
    let e = a.log2().floor() as i32;
    if e < -14 {
        return sign | (a / 2f32.powi(-24)).round() as u16;
    }
    let m = ((a / 2f32.powi(e) - 1.0) * 1024.0).round() as u32;
    let (e, m) = if m == 1024 { (e + 1, 0) } else { (e, m) };
    sign | (((e + 15) as u16) << 10) | m as u16
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn sizes_from_length_and_image() {
        let h = MetaHints::default();
        let img = Some((640, 480));
        for (w, hh) in [(640, 480), (320, 240), (160, 120)] {
            let (l, _) = infer_depth_layout(w * hh * 4, img, &h).expect("fits");
            assert_eq!((l.width, l.height), (w as u32, hh as u32));
        }
        let (l, note) = infer_depth_layout(640 * 360 * 4, img, &h).expect("truedepth size");
        assert_eq!((l.width, l.height), (640, 360));
        assert!(note.is_some());
        assert!(infer_depth_layout(0, img, &h).is_err());
        assert!(infer_depth_layout(1001, img, &h).is_err());
        assert!(infer_depth_layout(4 * 1000, img, &h).is_err());
    }

    #[test]
    fn invalid_values_become_nan() {
        let vals = [0.0f32, -1.0, f32::NAN, f32::INFINITY, 0.3, 2.0];
        let bytes: Vec<u8> = vals.iter().flat_map(|v| v.to_le_bytes()).collect();
        let d = decode_depth(&bytes, DepthEncoding::Float32, DepthQuantity::DepthM, 1.5);
        assert!(d[..4].iter().all(|v| v.is_nan()));
        assert_eq!(d[4], 0.3);
        assert!(d[5].is_nan());
        let disp = decode_depth(
            &4.0f32.to_le_bytes(),
            DepthEncoding::Float32,
            DepthQuantity::DisparityPerM,
            1.5,
        );
        assert_eq!(disp[0], 0.25);
    }

    #[test]
    fn half_floats_round_trip() {
        for v in [0.0f32, 0.25, 0.3, 0.4567, 1.0, 1.5, 1e-5, 60000.0] {
            let back = f16_to_f32(f32_to_f16(v));
            assert!((back - v).abs() <= v.abs() * 1e-3 + 1e-7, "{v} -> {back}");
        }
        assert_eq!(f16_to_f32(0x3c00), 1.0);
        assert!(f16_to_f32(0x7e00).is_nan());
        assert_eq!(f16_to_f32(0x7c00), f32::INFINITY);
    }
}
