//! `IMU.data` (17 columns a row) and `imu_time.data`, and the conversion
//! between CoreMotion rows and [`ImuSample`]s.
//!
//! Columns: 0 timestamp, 1-3 acceleration including gravity (g, with the
//! sign of gravity, as CoreMotion), 4-6 rotation rate (rad/s), 7-9 magnetic
//! field (µT), 10-13 attitude quaternion x y z w, 14-16 user acceleration
//! (g). Canonical: binary, 17 float64 per row, column 0 holding the int64
//! nanosecond timestamp's bits. Accepted: column 0 as a float64 number,
//! text rows (whitespace, comma or semicolon separated), acceleration in
//! m/s² (detected by the mean magnitude), degrees/s where `meta.json` says
//! so, and `imu_time.data` (int64 per row) overriding column 0.

use crate::error::IoError;
use crate::meta::AccelUnit;
use crate::recording::ImuSample;
use crate::text_table::{TextNumber, parse_number_rows};
use crate::time_unit::{RawTime, decode_time_slots};
use f2e_geom::Vec3;
use std::path::Path;

/// Standard gravity g0 (m/s²) used to convert CoreMotion's g.
pub const STANDARD_GRAVITY_MPS2: f64 = 9.80665;

/// Bytes per binary row: 17 float64.
pub const IMU_ROW_BYTES: usize = 17 * 8;

/// Rows of an IMU file before unit conversion.
#[derive(Clone, Debug, Default, PartialEq)]
pub struct RawImuRows {
    /// Column 0 of each row (or `imu_time.data`).
    pub times: Vec<RawTime>,
    /// Columns 1..=16 of each row.
    pub values: Vec<[f64; 16]>,
    /// Whether the file was text.
    pub text: bool,
    /// Whether binary column 0 held a float64 number rather than int64 bits.
    pub float_time_column: bool,
}

/// Decodes `IMU.data`; `text` forces the encoding (else: text if every byte
/// is printable ASCII).
pub fn parse_imu_file(
    path: &Path,
    bytes: &[u8],
    text: Option<bool>,
) -> Result<RawImuRows, IoError> {
    let is_text = text.unwrap_or_else(|| {
        !bytes.is_empty()
            && bytes
                .iter()
                .all(|b| b.is_ascii_graphic() || b.is_ascii_whitespace())
    });
    if is_text {
        return parse_text(path, bytes);
    }
    if !bytes.len().is_multiple_of(IMU_ROW_BYTES) {
        return Err(IoError::malformed(
            path,
            format!(
                "{} bytes is not a whole number of 136-byte rows (17 float64); {} bytes left over",
                bytes.len(),
                bytes.len() % IMU_ROW_BYTES
            ),
        ));
    }
    let mut slots = Vec::with_capacity(bytes.len() / IMU_ROW_BYTES);
    let mut values = Vec::with_capacity(slots.capacity());
    for (r, row) in bytes.chunks_exact(IMU_ROW_BYTES).enumerate() {
        let mut slot = [0u8; 8];
        slot.copy_from_slice(&row[..8]);
        slots.push(slot);
        let mut v = [0.0; 16];
        for (c, x) in v.iter_mut().enumerate() {
            let o = 8 * (c + 1);
            let mut b = [0u8; 8];
            b.copy_from_slice(&row[o..o + 8]);
            *x = f64::from_le_bytes(b);
        }
        check_finite(path, r, &v)?;
        values.push(v);
    }
    let (times, float_time_column) = decode_time_slots(&slots);
    Ok(RawImuRows {
        times,
        values,
        text: false,
        float_time_column,
    })
}

fn parse_text(path: &Path, bytes: &[u8]) -> Result<RawImuRows, IoError> {
    let text = std::str::from_utf8(bytes)
        .map_err(|e| IoError::malformed(path, format!("not UTF-8 text: {e}")))?;
    let rows = parse_number_rows(path, text, 17)?;
    let mut out = RawImuRows {
        text: true,
        ..Default::default()
    };
    for (line, row) in rows {
        out.times.push(match row[0] {
            TextNumber::Int(i) => RawTime::Int(i),
            TextNumber::Float(f) => RawTime::Float(f),
        });
        let mut v = [0.0; 16];
        for (c, x) in v.iter_mut().enumerate() {
            *x = row[c + 1].as_f64();
        }
        check_finite(path, line - 1, &v)?;
        out.values.push(v);
    }
    Ok(out)
}

fn check_finite(path: &Path, row: usize, v: &[f64; 16]) -> Result<(), IoError> {
    if let Some(c) = v.iter().position(|x| !x.is_finite()) {
        return Err(IoError::malformed(
            path,
            format!("row {}: column {} is not finite", row + 1, c + 1),
        ));
    }
    Ok(())
}

/// Decodes `imu_time.data` (int64 per row) and checks it has `rows` entries.
pub fn parse_imu_time_file(
    path: &Path,
    bytes: &[u8],
    rows: usize,
) -> Result<Vec<RawTime>, IoError> {
    if bytes.len() != rows * 8 {
        return Err(IoError::malformed(
            path,
            format!(
                "{} bytes, expected {} (one int64 for each of the {rows} IMU rows)",
                bytes.len(),
                rows * 8
            ),
        ));
    }
    let slots: Vec<[u8; 8]> = bytes
        .chunks_exact(8)
        .map(|c| {
            let mut s = [0u8; 8];
            s.copy_from_slice(c);
            s
        })
        .collect();
    Ok(decode_time_slots(&slots).0)
}

/// Infers the acceleration unit from the mean magnitude of columns 1-3
/// (about 1 in g, about 9.8 in m/s²).
pub fn infer_accel_unit(values: &[[f64; 16]]) -> AccelUnit {
    if values.is_empty() {
        return AccelUnit::G;
    }
    let mean = values
        .iter()
        .map(|v| Vec3::new(v[0], v[1], v[2]))
        .sum::<Vec3>()
        / values.len() as f64;
    let mean_norm = values
        .iter()
        .map(|v| Vec3::new(v[0], v[1], v[2]).norm())
        .sum::<f64>()
        / values.len() as f64;
    // The mean vector is gravity when the phone moves little; the mean norm
    // guards against a phone that turned over during the scan.
    if mean.norm().max(mean_norm) > 3.0 {
        AccelUnit::MetresPerSecondSquared
    } else {
        AccelUnit::G
    }
}

/// Converts columns 1..=16 (CoreMotion conventions) to an [`ImuSample`].
pub fn sample_from_columns(
    timestamp_ns: i64,
    v: &[f64; 16],
    accel: AccelUnit,
    gyro_in_degrees: bool,
) -> ImuSample {
    let accel_scale = match accel {
        AccelUnit::G => STANDARD_GRAVITY_MPS2,
        AccelUnit::MetresPerSecondSquared => 1.0,
    };
    let gyro_scale = if gyro_in_degrees {
        std::f64::consts::PI / 180.0
    } else {
        1.0
    };
    ImuSample {
        timestamp_ns,
        accel_mps2: -accel_scale * Vec3::new(v[0], v[1], v[2]),
        gyro_radps: gyro_scale * Vec3::new(v[3], v[4], v[5]),
        magnetic_ut: Vec3::new(v[6], v[7], v[8]),
        attitude_xyzw: [v[9], v[10], v[11], v[12]],
        user_accel_mps2: -accel_scale * Vec3::new(v[13], v[14], v[15]),
    }
}

/// The canonical binary row of a sample: column 0 the int64 ns bits,
/// accelerations in g with the sign of gravity (CoreMotion).
pub fn imu_sample_to_row(s: &ImuSample) -> [f64; 17] {
    let g = STANDARD_GRAVITY_MPS2;
    let a = -s.accel_mps2 / g;
    let u = -s.user_accel_mps2 / g;
    let q = s.attitude_xyzw;
    [
        f64::from_bits(s.timestamp_ns as u64),
        a.x,
        a.y,
        a.z,
        s.gyro_radps.x,
        s.gyro_radps.y,
        s.gyro_radps.z,
        s.magnetic_ut.x,
        s.magnetic_ut.y,
        s.magnetic_ut.z,
        q[0],
        q[1],
        q[2],
        q[3],
        u.x,
        u.y,
        u.z,
    ]
}

/// The sample of a canonical binary row (inverse of [`imu_sample_to_row`]).
pub fn imu_row_to_sample(row: &[f64; 17]) -> ImuSample {
    let mut v = [0.0; 16];
    v.copy_from_slice(&row[1..]);
    sample_from_columns(row[0].to_bits() as i64, &v, AccelUnit::G, false)
}

/// Little-endian bytes of canonical rows.
pub fn encode_imu_rows(rows: &[[f64; 17]]) -> Vec<u8> {
    rows.iter()
        .flat_map(|r| r.iter().flat_map(|v| v.to_le_bytes()))
        .collect()
}

#[cfg(test)]
mod tests {
    use super::*;

    fn sample(t: i64) -> ImuSample {
        ImuSample {
            timestamp_ns: t,
            accel_mps2: Vec3::new(0.1, -0.2, 9.81),
            gyro_radps: Vec3::new(0.01, 0.02, -0.03),
            magnetic_ut: Vec3::new(20.0, -5.0, 40.0),
            attitude_xyzw: [0.0, 0.0, 0.6, 0.8],
            user_accel_mps2: Vec3::new(0.1, -0.2, 0.0),
        }
    }

    #[test]
    fn row_round_trip_and_coremotion_sign() {
        let s = sample(1_700_000_000_123_456_789);
        let row = imu_sample_to_row(&s);
        // Phone screen up at rest: CoreMotion reads about (0, 0, -1) g.
        assert!((row[3] + 9.81 / STANDARD_GRAVITY_MPS2).abs() < 1e-12);
        let back = imu_row_to_sample(&row);
        assert_eq!(back.timestamp_ns, s.timestamp_ns);
        assert!((back.accel_mps2 - s.accel_mps2).norm() < 1e-12);
        assert!((back.user_accel_mps2 - s.user_accel_mps2).norm() < 1e-12);
        assert_eq!(back.attitude_xyzw, s.attitude_xyzw);
    }

    #[test]
    fn binary_and_text_decode_alike() {
        let p = Path::new("IMU.data");
        let rows: Vec<[f64; 17]> = (0..5)
            .map(|i| imu_sample_to_row(&sample(1_000_000 + i * 10_000_000)))
            .collect();
        let bin = parse_imu_file(p, &encode_imu_rows(&rows), None).expect("binary");
        assert!(!bin.text && !bin.float_time_column);
        let text: String = rows
            .iter()
            .map(|r| {
                let mut cols = vec![(r[0].to_bits() as i64).to_string()];
                cols.extend(r[1..].iter().map(|v| v.to_string()));
                cols.join(", ") + "\n"
            })
            .collect();
        let txt = parse_imu_file(p, text.as_bytes(), None).expect("text");
        assert!(txt.text);
        assert_eq!(txt.times, bin.times);
        assert_eq!(txt.values, bin.values);
        assert!(parse_imu_file(p, &[0u8; 137], None).is_err());
        assert!(parse_imu_file(p, b"1 2 3\n", None).is_err());
    }

    #[test]
    fn accel_unit_by_magnitude() {
        let g = [[
            0.0, 0.0, -1.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 1.0, 0.0, 0.0, 0.0,
        ]];
        assert_eq!(infer_accel_unit(&g), AccelUnit::G);
        let mut m = g;
        m[0][2] = -9.8;
        assert_eq!(infer_accel_unit(&m), AccelUnit::MetresPerSecondSquared);
    }
}
