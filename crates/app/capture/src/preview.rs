//! A greyscale PNG of the latest depth frame, for the web page's live view:
//! near is bright, invalid (0, NaN, inf) is black.

use crate::protocol::DepthEncoding;

/// The raw depth bytes of the latest frame of a scan.
#[derive(Clone, Debug)]
pub struct DepthPreview {
    /// Frame index.
    pub n: u32,
    /// Width, pixels.
    pub width: u32,
    /// Height, pixels.
    pub height: u32,
    /// Encoding of `bytes`.
    pub encoding: DepthEncoding,
    /// Little-endian samples, metres.
    pub bytes: bytes::Bytes,
}

/// Decodes an IEEE 754 half-precision value.
pub fn f16_to_f32(h: u16) -> f32 {
    let sign = if h & 0x8000 != 0 { -1.0f32 } else { 1.0 };
    let exp = ((h >> 10) & 0x1F) as i32;
    let frac = (h & 0x3FF) as f32;
    match exp {
        0 => sign * frac * 2f32.powi(-24),
        31 => {
            if frac == 0.0 {
                sign * f32::INFINITY
            } else {
                f32::NAN
            }
        }
        e => sign * (1.0 + frac / 1024.0) * 2f32.powi(e - 15),
    }
}

impl DepthPreview {
    /// Depths in metres.
    pub fn depths_m(&self) -> Vec<f32> {
        match self.encoding {
            DepthEncoding::Float32 => self
                .bytes
                .chunks_exact(4)
                .map(|c| f32::from_le_bytes([c[0], c[1], c[2], c[3]]))
                .collect(),
            DepthEncoding::Float16 => self
                .bytes
                .chunks_exact(2)
                .map(|c| f16_to_f32(u16::from_le_bytes([c[0], c[1]])))
                .collect(),
        }
    }

    /// The PNG, scaled between the 2nd and 98th percentile of valid depths.
    pub fn to_png(&self) -> Result<Vec<u8>, image::ImageError> {
        let d = self.depths_m();
        let mut valid: Vec<f32> = d
            .iter()
            .copied()
            .filter(|v| v.is_finite() && *v > 0.0)
            .collect();
        valid.sort_by(f32::total_cmp);
        let (lo, hi) = if valid.is_empty() {
            (0.0, 1.0)
        } else {
            (
                valid[valid.len() * 2 / 100],
                valid[(valid.len() * 98 / 100).min(valid.len() - 1)],
            )
        };
        let span = (hi - lo).max(1e-6);
        let grey: Vec<u8> = d
            .iter()
            .map(|v| {
                if v.is_finite() && *v > 0.0 {
                    (255.0 - 235.0 * ((v - lo) / span).clamp(0.0, 1.0)) as u8
                } else {
                    0
                }
            })
            .collect();
        let img = image::GrayImage::from_raw(self.width, self.height, grey).ok_or_else(|| {
            image::ImageError::Parameter(image::error::ParameterError::from_kind(
                image::error::ParameterErrorKind::DimensionMismatch,
            ))
        })?;
        let mut out = std::io::Cursor::new(Vec::new());
        img.write_to(&mut out, image::ImageFormat::Png)?;
        Ok(out.into_inner())
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn half_floats_decode_like_the_standard() {
        assert_eq!(f16_to_f32(0x3C00), 1.0);
        assert_eq!(f16_to_f32(0xC000), -2.0);
        assert_eq!(f16_to_f32(0x3555), 0.333_251_95);
        assert_eq!(f16_to_f32(0x0001), 2f32.powi(-24));
        assert!(f16_to_f32(0x7E00).is_nan());
        assert_eq!(f16_to_f32(0x7C00), f32::INFINITY);
    }

    #[test]
    fn png_has_the_depth_size() {
        let depths: Vec<u8> = [0.3f32, 0.0, f32::NAN, 0.35, 0.4, 0.31]
            .iter()
            .flat_map(|v| v.to_le_bytes())
            .collect();
        let p = DepthPreview {
            n: 0,
            width: 3,
            height: 2,
            encoding: DepthEncoding::Float32,
            bytes: depths.into(),
        };
        let png = p.to_png().expect("png");
        let img = image::load_from_memory(&png).expect("decode").to_luma8();
        assert_eq!(img.dimensions(), (3, 2));
        assert_eq!(img.get_pixel(1, 0)[0], 0);
        assert!(img.get_pixel(0, 0)[0] > img.get_pixel(1, 1)[0]);
    }
}
