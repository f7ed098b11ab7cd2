//! The phone protocol's messages and their checks (see
//! `docs/capture-protocol.md`). Pure data: the server in [`crate::server`]
//! moves them between Socket.IO and storage.

use crate::CaptureError;

/// Version string of this protocol, sent in `paired`.
pub const PROTOCOL_VERSION: &str = "fit2ear-capture/1";

/// Limits and behaviour of the server. Every field has a documented default.
#[derive(Clone, Debug, PartialEq, serde::Serialize, serde::Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct CaptureConfig {
    /// Frames a phone may have sent but not yet seen acknowledged.
    pub max_unacked_frames: usize,
    /// Largest Socket.IO message (all attachments together), bytes.
    pub max_message_bytes: u64,
    /// Largest JPEG, bytes.
    pub max_jpeg_bytes: usize,
    /// Largest depth map side, pixels.
    pub max_depth_side_px: u32,
    /// Most IMU rows in one `imu` message.
    pub max_imu_rows_per_message: usize,
    /// Largest `meta` / `meta_json` of `scan_start`, bytes.
    pub max_meta_bytes: usize,
    /// Largest `joints` text block, bytes.
    pub max_joint_text_bytes: usize,
    /// Frames per scan, at most (bounds the disk a phone can fill).
    pub max_frames_per_scan: u32,
}

impl Default for CaptureConfig {
    fn default() -> Self {
        Self {
            max_unacked_frames: 8,
            max_message_bytes: 16 * 1024 * 1024,
            max_jpeg_bytes: 8 * 1024 * 1024,
            max_depth_side_px: 4096,
            max_imu_rows_per_message: 2000,
            max_meta_bytes: 64 * 1024,
            max_joint_text_bytes: 64 * 1024,
            max_frames_per_scan: 100_000,
        }
    }
}

/// `scan_start` payload.
#[derive(Clone, Debug, serde::Deserialize)]
#[serde(deny_unknown_fields)]
pub struct ScanStart {
    /// Subject pseudonym (letters, digits, `-`).
    pub label: String,
    /// `L` or `R`.
    pub side: String,
    /// `R` (robot) or `H` (hand).
    pub capture: String,
    /// Whether the feature card is used.
    #[serde(default)]
    pub feature_card: bool,
    /// The recording's `meta.json` as text; stored verbatim on a clean stop.
    #[serde(default)]
    pub meta_json: Option<String>,
    /// The recording's `meta.json` as an object (ignored if `meta_json` is given).
    #[serde(default)]
    pub meta: Option<serde_json::Map<String, serde_json::Value>>,
}

/// Depth encodings a phone may send.
#[derive(Clone, Copy, Debug, PartialEq, Eq, serde::Deserialize, serde::Serialize)]
#[serde(rename_all = "lowercase")]
pub enum DepthEncoding {
    /// Little-endian IEEE float32, metres (`fdep`).
    Float32,
    /// Little-endian IEEE float16, metres (`hdep`).
    Float16,
}

impl DepthEncoding {
    /// Bytes per pixel.
    pub fn bytes_per_pixel(self) -> usize {
        match self {
            Self::Float32 => 4,
            Self::Float16 => 2,
        }
    }
}

/// The depth map's layout in a `frame` message.
#[derive(Clone, Copy, Debug, PartialEq, Eq, serde::Deserialize, serde::Serialize)]
#[serde(deny_unknown_fields)]
pub struct DepthLayout {
    /// Width, pixels.
    pub width: u32,
    /// Height, pixels.
    pub height: u32,
    /// Sample type.
    pub encoding: DepthEncoding,
}

/// A nanosecond timestamp sent as a JSON integer or a decimal string
/// (JavaScript numbers lose precision above 2^53).
#[derive(Clone, Copy, Debug, serde::Deserialize)]
#[serde(untagged)]
pub enum Timestamp {
    /// A JSON integer.
    Int(i64),
    /// A decimal string.
    Text(#[serde(deserialize_with = "de_i64_str")] i64),
}

fn de_i64_str<'de, D: serde::Deserializer<'de>>(d: D) -> Result<i64, D::Error> {
    let s: String = serde::Deserialize::deserialize(d)?;
    s.trim().parse().map_err(serde::de::Error::custom)
}

impl Timestamp {
    /// The value.
    pub fn ns(self) -> i64 {
        match self {
            Self::Int(v) | Self::Text(v) => v,
        }
    }
}

/// First argument of a `frame` message; the JPEG, the depth map and the
/// intrinsic matrix follow as binary attachments.
#[derive(Clone, Debug, serde::Deserialize)]
#[serde(deny_unknown_fields)]
pub struct FrameHeader {
    /// Frame index `n` of the file names.
    pub n: u32,
    /// Capture time, nanoseconds on the IMU's clock.
    pub timestamp_ns: Timestamp,
    /// Depth map layout.
    pub depth: DepthLayout,
}

/// First argument of an `imu` message; the rows follow as one attachment.
#[derive(Clone, Debug, serde::Deserialize)]
#[serde(deny_unknown_fields)]
pub struct ImuHeader {
    /// Number of 17-column rows in the attachment.
    pub rows: usize,
}

/// First argument of a `joints` message; UTF-8 lines follow as one attachment.
#[derive(Clone, Debug, serde::Deserialize)]
#[serde(deny_unknown_fields)]
pub struct JointsHeader {
    /// Number of lines in the attachment.
    pub lines: usize,
}

/// Checks a frame's attachments against its header and the limits.
pub fn check_frame(
    h: &FrameHeader,
    jpeg: &[u8],
    depth: &[u8],
    intrinsics: &[u8],
    config: &CaptureConfig,
) -> Result<(), CaptureError> {
    let bad = |m: String| Err(CaptureError::Protocol(format!("frame {}: {m}", h.n)));
    if jpeg.len() > config.max_jpeg_bytes {
        return bad(format!(
            "JPEG of {} bytes exceeds {}",
            jpeg.len(),
            config.max_jpeg_bytes
        ));
    }
    if jpeg.len() < 4 || jpeg[0] != 0xFF || jpeg[1] != 0xD8 {
        return bad("image is not a JPEG (no FF D8 start marker)".into());
    }
    let (w, hgt) = (h.depth.width, h.depth.height);
    if w == 0 || hgt == 0 || w > config.max_depth_side_px || hgt > config.max_depth_side_px {
        return bad(format!(
            "depth size {w}x{hgt} outside 1..={}",
            config.max_depth_side_px
        ));
    }
    let expected = w as usize * hgt as usize * h.depth.encoding.bytes_per_pixel();
    if depth.len() != expected {
        return bad(format!(
            "depth has {} bytes, {w}x{hgt} {:?} needs {expected}",
            depth.len(),
            h.depth.encoding
        ));
    }
    if intrinsics.len() != 36 && intrinsics.len() != 48 {
        return bad(format!(
            "intrinsics have {} bytes, expected 36 (3x3 float32) or 48 (simd_float3x3)",
            intrinsics.len()
        ));
    }
    if h.n >= config.max_frames_per_scan {
        return bad(format!(
            "index beyond the limit of {} frames",
            config.max_frames_per_scan
        ));
    }
    Ok(())
}

/// Checks an IMU block.
pub fn check_imu(h: &ImuHeader, rows: &[u8], config: &CaptureConfig) -> Result<(), CaptureError> {
    if h.rows > config.max_imu_rows_per_message {
        return Err(CaptureError::Protocol(format!(
            "imu: {} rows exceed {}",
            h.rows, config.max_imu_rows_per_message
        )));
    }
    if rows.len() != h.rows * crate::storage::IMU_ROW_BYTES {
        return Err(CaptureError::Protocol(format!(
            "imu: {} bytes for {} rows of 136 bytes",
            rows.len(),
            h.rows
        )));
    }
    Ok(())
}

/// Checks a joint text block: UTF-8, whole lines, no control characters
/// other than tab, CR and LF.
pub fn check_joint_text<'a>(
    h: &JointsHeader,
    text: &'a [u8],
    config: &CaptureConfig,
) -> Result<&'a str, CaptureError> {
    if text.len() > config.max_joint_text_bytes {
        return Err(CaptureError::Protocol(format!(
            "joints: {} bytes exceed {}",
            text.len(),
            config.max_joint_text_bytes
        )));
    }
    let s = std::str::from_utf8(text)
        .map_err(|e| CaptureError::Protocol(format!("joints: not UTF-8 ({e})")))?;
    if s.chars()
        .any(|c| c.is_control() && !matches!(c, '\n' | '\r' | '\t'))
    {
        return Err(CaptureError::Protocol(
            "joints: control characters in the text".into(),
        ));
    }
    if !s.is_empty() && !s.ends_with('\n') {
        return Err(CaptureError::Protocol(
            "joints: text must end with a newline".into(),
        ));
    }
    if s.lines().count() != h.lines {
        return Err(CaptureError::Protocol(format!(
            "joints: header says {} lines, text has {}",
            h.lines,
            s.lines().count()
        )));
    }
    Ok(s)
}

/// Checks the `meta`/`meta_json` of a `scan_start` and returns the object
/// and, when given, the verbatim text.
pub fn check_meta(
    start: &ScanStart,
    config: &CaptureConfig,
) -> Result<(serde_json::Map<String, serde_json::Value>, Option<String>), CaptureError> {
    if let Some(text) = &start.meta_json {
        if text.len() > config.max_meta_bytes {
            return Err(CaptureError::Protocol(format!(
                "meta_json of {} bytes exceeds {}",
                text.len(),
                config.max_meta_bytes
            )));
        }
        let v: serde_json::Value = serde_json::from_str(text)
            .map_err(|e| CaptureError::Protocol(format!("meta_json is not JSON: {e}")))?;
        let serde_json::Value::Object(map) = v else {
            return Err(CaptureError::Protocol(
                "meta_json is not a JSON object".into(),
            ));
        };
        return Ok((map, Some(text.clone())));
    }
    let map = start.meta.clone().unwrap_or_default();
    let size = serde_json::to_string(&map)
        .map(|s| s.len())
        .unwrap_or(usize::MAX);
    if size > config.max_meta_bytes {
        return Err(CaptureError::Protocol(format!(
            "meta of {size} bytes exceeds {}",
            config.max_meta_bytes
        )));
    }
    Ok((map, None))
}

/// The `meta.json` the server writes when the phone sent none.
pub fn default_meta(
    capture: char,
    device: Option<&str>,
) -> serde_json::Map<String, serde_json::Value> {
    let mut m = serde_json::Map::new();
    m.insert("format".into(), "fit2ear-recording/1".into());
    if let Some(d) = device {
        m.insert("device".into(), d.into());
    }
    m.insert("time_unit".into(), "ns".into());
    m.insert(
        "imu".into(),
        serde_json::json!({"acceleration_unit": "g", "encoding": "binary"}),
    );
    if capture == 'R' {
        m.insert("robot".into(), "niryo-ned".into());
    }
    m
}

#[cfg(test)]
mod tests {
    use super::*;

    fn header(w: u32, h: u32, enc: DepthEncoding) -> FrameHeader {
        FrameHeader {
            n: 0,
            timestamp_ns: Timestamp::Int(1),
            depth: DepthLayout {
                width: w,
                height: h,
                encoding: enc,
            },
        }
    }

    #[test]
    fn frame_sizes_are_checked() {
        let c = CaptureConfig::default();
        let jpeg = [0xFF, 0xD8, 0xFF, 0xD9];
        assert!(
            check_frame(
                &header(4, 2, DepthEncoding::Float32),
                &jpeg,
                &[0; 32],
                &[0; 36],
                &c
            )
            .is_ok()
        );
        assert!(
            check_frame(
                &header(4, 2, DepthEncoding::Float16),
                &jpeg,
                &[0; 16],
                &[0; 48],
                &c
            )
            .is_ok()
        );
        assert!(
            check_frame(
                &header(4, 2, DepthEncoding::Float32),
                &jpeg,
                &[0; 31],
                &[0; 36],
                &c
            )
            .is_err()
        );
        assert!(
            check_frame(
                &header(4, 2, DepthEncoding::Float32),
                &[1, 2, 3, 4],
                &[0; 32],
                &[0; 36],
                &c
            )
            .is_err()
        );
        assert!(
            check_frame(
                &header(4, 2, DepthEncoding::Float32),
                &jpeg,
                &[0; 32],
                &[0; 40],
                &c
            )
            .is_err()
        );
        assert!(
            check_frame(
                &header(0, 2, DepthEncoding::Float32),
                &jpeg,
                &[],
                &[0; 36],
                &c
            )
            .is_err()
        );
    }

    #[test]
    fn timestamps_parse_from_numbers_and_strings() {
        let a: FrameHeader = serde_json::from_str(r#"{"n":1,"timestamp_ns":"1700000000123456789","depth":{"width":1,"height":1,"encoding":"float16"}}"#).expect("parse");
        assert_eq!(a.timestamp_ns.ns(), 1_700_000_000_123_456_789);
        let b: FrameHeader = serde_json::from_str(
            r#"{"n":1,"timestamp_ns":42,"depth":{"width":1,"height":1,"encoding":"float32"}}"#,
        )
        .expect("parse");
        assert_eq!(b.timestamp_ns.ns(), 42);
        assert!(
            serde_json::from_str::<FrameHeader>(
                r#"{"n":1,"timestamp_ns":"x","depth":{"width":1,"height":1,"encoding":"float32"}}"#
            )
            .is_err()
        );
    }

    #[test]
    fn joint_text_and_imu_blocks_are_checked() {
        let c = CaptureConfig::default();
        assert!(check_joint_text(&JointsHeader { lines: 1 }, b"1 0 0 0 0 0 0\n", &c).is_ok());
        assert!(check_joint_text(&JointsHeader { lines: 1 }, b"1 0 0\x07 0 0 0 0\n", &c).is_err());
        assert!(check_joint_text(&JointsHeader { lines: 2 }, b"1 0 0 0 0 0 0\n", &c).is_err());
        assert!(check_imu(&ImuHeader { rows: 2 }, &[0; 272], &c).is_ok());
        assert!(check_imu(&ImuHeader { rows: 2 }, &[0; 271], &c).is_err());
    }
}
