//! `meta.json`: everything the paper leaves implicit. Every key is optional;
//! unknown keys are kept in [`RecordingMeta::raw`] and ignored. The keys that
//! override the reader's inference are gathered in [`MetaHints`].

use crate::error::IoError;
use crate::recording::RecordingMeta;
use crate::time_unit::TimeUnit;
use serde_json::Value;
use std::path::Path;

/// How depth values are stored.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum DepthEncoding {
    /// Little-endian float32 (canonical).
    Float32,
    /// Little-endian float16.
    Float16,
}

/// What depth values mean.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum DepthQuantity {
    /// z-depth in metres (canonical).
    DepthM,
    /// Disparity in 1/m (`depth = 1 / disparity`).
    DisparityPerM,
}

/// Unit of the acceleration columns of `IMU.data`.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum AccelUnit {
    /// Standard gravities (CoreMotion, canonical).
    G,
    /// m/s².
    MetresPerSecondSquared,
}

impl AccelUnit {
    /// The name used in reports and `meta.json` (`g`, `m/s^2`).
    pub fn name(self) -> &'static str {
        match self {
            AccelUnit::G => "g",
            AccelUnit::MetresPerSecondSquared => "m/s^2",
        }
    }
}

/// The overrides `meta.json` may give; `None` means "infer".
#[derive(Clone, Debug, Default, PartialEq)]
pub struct MetaHints {
    /// `depth.width`, `depth.height`.
    pub depth_size: Option<(u32, u32)>,
    /// `depth.encoding` (`float32`, `float16`).
    pub depth_encoding: Option<DepthEncoding>,
    /// `depth.unit` (`m` or `disparity`), or a disparity `encoding`.
    pub depth_quantity: Option<DepthQuantity>,
    /// `intrinsics.reference_width`, `intrinsics.reference_height`.
    pub intrinsics_reference: Option<(f64, f64)>,
    /// `time_unit` of the frame timestamps (also the default for IMU and joints).
    pub time_unit: Option<TimeUnit>,
    /// `imu.time_unit`.
    pub imu_time_unit: Option<TimeUnit>,
    /// `joints.time_unit`.
    pub joints_time_unit: Option<TimeUnit>,
    /// `imu.acceleration_unit` (`g`, `m/s^2`).
    pub accel_unit: Option<AccelUnit>,
    /// `imu.rotation_unit` is degrees per second.
    pub gyro_in_degrees: bool,
    /// `imu.encoding` is `text`.
    pub imu_text: Option<bool>,
    /// The lens distortion of `intrinsics` (Apple's lookup tables), at the
    /// intrinsics' reference size.
    pub lens_distortion: Option<LensDistortionHint>,
}

/// `intrinsics.lens_distortion_center` (`[x, y]` or `{"x", "y"}`, pixels at
/// the intrinsics' reference size), `intrinsics.lens_distortion_lookup_table`
/// and, optionally, `intrinsics.inverse_lens_distortion_lookup_table`
/// (arrays of magnifications): `AVCameraCalibrationData`'s
/// `lensDistortionCenter`, `lensDistortionLookupTable` and
/// `inverseLensDistortionLookupTable`, under those names too.
#[derive(Clone, Debug, PartialEq)]
pub struct LensDistortionHint {
    /// Distortion centre, pixels at the reference size.
    pub center_px: [f64; 2],
    /// Rectilinear to distorted magnifications.
    pub lookup_table: Vec<f64>,
    /// Distorted to rectilinear magnifications, if given (else computed).
    pub inverse_lookup_table: Option<Vec<f64>>,
}

/// Reads `meta.json` if present: the metadata and the overrides.
pub fn read_meta(path: &Path) -> Result<(RecordingMeta, MetaHints), IoError> {
    if !path.exists() {
        return Ok((RecordingMeta::default(), MetaHints::default()));
    }
    let text = crate::error::read_text(path)?;
    let raw: Value = serde_json::from_str(&text)
        .map_err(|e| IoError::malformed(path, format!("invalid JSON: {e}")))?;
    if !raw.is_object() {
        return Err(IoError::malformed(
            path,
            "the top level must be a JSON object",
        ));
    }
    let meta = RecordingMeta {
        device: str_at(&raw, &["device"]).map(str::to_string),
        imu_from_camera: matrix_at(path, &raw, &["extrinsics", "imu_from_camera"])?,
        flange_from_camera: matrix_at(path, &raw, &["extrinsics", "flange_from_camera"])?,
        robot: str_at(&raw, &["robot"]).map(str::to_string),
        incomplete: raw
            .get("incomplete")
            .and_then(Value::as_bool)
            .unwrap_or(false),
        rectified: false,
        depth_filtered: depth_filtered(path, &raw)?,
        raw: raw.clone(),
    };
    let hints = hints_from(path, &raw)?;
    Ok((meta, hints))
}

/// Keys that say whether the phone filtered the depth: ours and Apple's
/// (`AVDepthData.isDepthDataFiltered`), under `depth`.
pub const DEPTH_FILTERED_KEYS: [&str; 3] =
    ["filtered", "is_depth_data_filtered", "isDepthDataFiltered"];

fn depth_filtered(path: &Path, raw: &Value) -> Result<Option<bool>, IoError> {
    for key in DEPTH_FILTERED_KEYS {
        if let Some(v) = raw.get("depth").and_then(|d| d.get(key)) {
            return v.as_bool().map(Some).ok_or_else(|| {
                IoError::malformed(path, format!("depth.{key} must be true or false, not {v}"))
            });
        }
    }
    Ok(None)
}

fn hints_from(path: &Path, raw: &Value) -> Result<MetaHints, IoError> {
    let mut h = MetaHints::default();
    let w = raw.pointer("/depth/width").and_then(Value::as_u64);
    let hgt = raw.pointer("/depth/height").and_then(Value::as_u64);
    if let (Some(w), Some(hg)) = (w, hgt) {
        if w == 0 || hg == 0 || w > 65536 || hg > 65536 {
            return Err(IoError::malformed(
                path,
                format!("depth size {w}x{hg} is not usable"),
            ));
        }
        h.depth_size = Some((w as u32, hg as u32));
    }
    if let Some(enc) = str_at(raw, &["depth", "encoding"]) {
        let (e, q) = match enc.to_ascii_lowercase().as_str() {
            "float32" | "fdep" => (DepthEncoding::Float32, None),
            "float16" | "hdep" => (DepthEncoding::Float16, None),
            "fdis" => (DepthEncoding::Float32, Some(DepthQuantity::DisparityPerM)),
            "hdis" => (DepthEncoding::Float16, Some(DepthQuantity::DisparityPerM)),
            other => {
                return Err(IoError::malformed(
                    path,
                    format!("unknown depth.encoding {other:?}"),
                ));
            }
        };
        h.depth_encoding = Some(e);
        h.depth_quantity = q;
    }
    if let Some(unit) = str_at(raw, &["depth", "unit"]) {
        h.depth_quantity = Some(match unit.to_ascii_lowercase().as_str() {
            "m" | "metre" | "meter" | "metres" | "meters" => DepthQuantity::DepthM,
            "disparity" | "1/m" => DepthQuantity::DisparityPerM,
            other => {
                return Err(IoError::malformed(
                    path,
                    format!("unknown depth.unit {other:?}"),
                ));
            }
        });
    }
    let rw = raw
        .pointer("/intrinsics/reference_width")
        .and_then(Value::as_f64);
    let rh = raw
        .pointer("/intrinsics/reference_height")
        .and_then(Value::as_f64);
    if let (Some(rw), Some(rh)) = (rw, rh) {
        if !(rw > 0.0 && rh > 0.0 && rw.is_finite() && rh.is_finite()) {
            return Err(IoError::malformed(
                path,
                "intrinsics reference size must be positive",
            ));
        }
        h.intrinsics_reference = Some((rw, rh));
    }
    h.time_unit = unit_at(path, raw, &["time_unit"])?;
    h.imu_time_unit = unit_at(path, raw, &["imu", "time_unit"])?;
    h.joints_time_unit = unit_at(path, raw, &["joints", "time_unit"])?;
    if let Some(a) = str_at(raw, &["imu", "acceleration_unit"]) {
        h.accel_unit = Some(match a.to_ascii_lowercase().replace(' ', "").as_str() {
            "g" => AccelUnit::G,
            "m/s^2" | "m/s2" | "mps2" | "m/s²" => AccelUnit::MetresPerSecondSquared,
            other => {
                return Err(IoError::malformed(
                    path,
                    format!("unknown imu.acceleration_unit {other:?}"),
                ));
            }
        });
    }
    if let Some(r) = str_at(raw, &["imu", "rotation_unit"]) {
        h.gyro_in_degrees = match r.to_ascii_lowercase().as_str() {
            "rad/s" => false,
            "deg/s" | "degree/s" | "degrees/s" => true,
            other => {
                return Err(IoError::malformed(
                    path,
                    format!("unknown imu.rotation_unit {other:?}"),
                ));
            }
        };
    }
    h.lens_distortion = lens_distortion_at(path, raw)?;
    if let Some(e) = str_at(raw, &["imu", "encoding"]) {
        h.imu_text = Some(match e.to_ascii_lowercase().as_str() {
            "binary" => false,
            "text" => true,
            other => {
                return Err(IoError::malformed(
                    path,
                    format!("unknown imu.encoding {other:?}"),
                ));
            }
        });
    }
    Ok(h)
}

/// Every name [`lens_distortion_at`] reads under `intrinsics`.
pub(crate) const LENS_DISTORTION_KEYS: [&str; 6] = [
    "lens_distortion_center",
    "lensDistortionCenter",
    "lens_distortion_lookup_table",
    "lensDistortionLookupTable",
    "inverse_lens_distortion_lookup_table",
    "inverseLensDistortionLookupTable",
];

/// The lens distortion keys of `intrinsics` (snake case or Apple's names):
/// none, or a centre and a lookup table of at least 2 finite numbers each
/// (the model's own checks follow when the reference size is known).
fn lens_distortion_at(path: &Path, raw: &Value) -> Result<Option<LensDistortionHint>, IoError> {
    let Some(intr) = raw.get("intrinsics") else {
        return Ok(None);
    };
    // The value under the snake-case name or Apple's, of pair `k`.
    let get = |k: usize| {
        intr.get(LENS_DISTORTION_KEYS[2 * k])
            .or_else(|| intr.get(LENS_DISTORTION_KEYS[2 * k + 1]))
            .filter(|v| !v.is_null())
    };
    let (center, table, inverse) = (get(0), get(1), get(2));
    let numbers = |v: &Value, what: &str| -> Result<Vec<f64>, IoError> {
        let bad = || {
            IoError::malformed(
                path,
                format!("intrinsics.{what} must be an array of finite numbers"),
            )
        };
        v.as_array()
            .ok_or_else(bad)?
            .iter()
            .map(|x| x.as_f64().filter(|x| x.is_finite()).ok_or_else(bad))
            .collect()
    };
    let (center, table) = match (center, table) {
        (None, None) if inverse.is_none() => return Ok(None),
        (Some(c), Some(t)) => (c, t),
        _ => {
            return Err(IoError::malformed(
                path,
                "intrinsics: a lens distortion needs both lens_distortion_center and lens_distortion_lookup_table",
            ));
        }
    };
    let center_px = match center.as_object() {
        Some(o) => [o.get("x"), o.get("y")].map(|c| c.and_then(Value::as_f64)),
        None => {
            let c = numbers(center, "lens_distortion_center")?;
            if c.len() == 2 {
                [Some(c[0]), Some(c[1])]
            } else {
                [None, None]
            }
        }
    };
    let [Some(cx), Some(cy)] = center_px else {
        return Err(IoError::malformed(
            path,
            "intrinsics.lens_distortion_center must be [x, y] or {\"x\": .., \"y\": ..}",
        ));
    };
    let lookup_table = numbers(table, "lens_distortion_lookup_table")?;
    let inverse_lookup_table = inverse
        .map(|v| numbers(v, "inverse_lens_distortion_lookup_table"))
        .transpose()?;
    for (t, what) in [
        (Some(&lookup_table), "lens_distortion_lookup_table"),
        (
            inverse_lookup_table.as_ref(),
            "inverse_lens_distortion_lookup_table",
        ),
    ] {
        if t.is_some_and(|t| t.len() < 2) {
            return Err(IoError::malformed(
                path,
                format!("intrinsics.{what} needs at least 2 values"),
            ));
        }
    }
    Ok(Some(LensDistortionHint {
        center_px: [cx, cy],
        lookup_table,
        inverse_lookup_table,
    }))
}

fn str_at<'a>(raw: &'a Value, keys: &[&str]) -> Option<&'a str> {
    let mut v = raw;
    for k in keys {
        v = v.get(k)?;
    }
    v.as_str()
}

fn unit_at(path: &Path, raw: &Value, keys: &[&str]) -> Result<Option<TimeUnit>, IoError> {
    match str_at(raw, keys) {
        None => Ok(None),
        Some(s) => TimeUnit::parse(s).map(Some).ok_or_else(|| {
            IoError::malformed(
                path,
                format!("unknown {} {s:?} (use s, ms, us or ns)", keys.join(".")),
            )
        }),
    }
}

fn matrix_at(path: &Path, raw: &Value, keys: &[&str]) -> Result<Option<[[f64; 4]; 4]>, IoError> {
    let mut v = raw;
    for k in keys {
        match v.get(k) {
            Some(x) => v = x,
            None => return Ok(None),
        }
    }
    if v.is_null() {
        return Ok(None);
    }
    let bad = || {
        IoError::malformed(
            path,
            format!("{} must be a 4x4 array of finite numbers", keys.join(".")),
        )
    };
    let rows = v.as_array().ok_or_else(bad)?;
    if rows.len() != 4 {
        return Err(bad());
    }
    let mut m = [[0.0; 4]; 4];
    for (r, row) in rows.iter().enumerate() {
        let row = row.as_array().ok_or_else(bad)?;
        if row.len() != 4 {
            return Err(bad());
        }
        for (c, x) in row.iter().enumerate() {
            m[r][c] = x.as_f64().filter(|x| x.is_finite()).ok_or_else(bad)?;
        }
    }
    Ok(Some(m))
}
