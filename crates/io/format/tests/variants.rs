//! Every variant FORMAT.md marks *accept*: write the canonical form, rewrite
//! it into the variant with a helper, read it back and compare with the
//! in-memory original.

mod common;

use common::*;
use f2e_io::{
    ReadOptions, Recording, TimeUnit, read_recording, read_recording_with_report, write_recording,
};
use std::fs;
use std::path::{Path, PathBuf};

struct Fixture {
    _tmp: tempfile::TempDir,
    dir: PathBuf,
    want: Recording,
}

fn fixture(frames: u32, rate_hz: f64, dw: u32, dh: u32, robot: bool) -> Fixture {
    let tmp = tempfile::tempdir().expect("tempdir");
    let dir = tmp.path().join("S07_R_R");
    let want = recording(frames, rate_hz, dw, dh, robot);
    write_recording(&dir, &want).expect("write");
    Fixture {
        _tmp: tmp,
        dir,
        want,
    }
}

fn frame_files(dir: &Path, prefix: &str) -> Vec<(u32, PathBuf)> {
    let mut v: Vec<(u32, PathBuf)> = fs::read_dir(dir)
        .expect("ls")
        .flatten()
        .filter_map(|e| {
            let name = e.file_name().to_string_lossy().into_owned();
            let rest = name.strip_prefix(prefix)?.strip_prefix('_')?;
            let n = rest.split('.').next()?.parse().ok()?;
            Some((n, e.path()))
        })
        .collect();
    v.sort();
    v
}

fn rewrite(dir: &Path, prefix: &str, f: impl Fn(u32, Vec<u8>) -> Vec<u8>) {
    for (n, p) in frame_files(dir, prefix) {
        let bytes = fs::read(&p).expect("read");
        fs::write(&p, f(n, bytes)).expect("write");
    }
}

fn f32s(bytes: &[u8]) -> Vec<f32> {
    bytes
        .chunks_exact(4)
        .map(|c| f32::from_le_bytes([c[0], c[1], c[2], c[3]]))
        .collect()
}

fn bytes_of(v: &[f32]) -> Vec<u8> {
    v.iter().flat_map(|x| x.to_le_bytes()).collect()
}

fn read(dir: &Path) -> Recording {
    read_recording(dir, &ReadOptions::default()).expect("read variant")
}

fn imu_rows(dir: &Path) -> Vec<[f64; 17]> {
    let b = fs::read(dir.join("IMU.data")).expect("imu");
    b.chunks_exact(136)
        .map(|r| {
            let mut row = [0.0; 17];
            for (i, x) in row.iter_mut().enumerate() {
                *x = f64::from_le_bytes(r[8 * i..8 * i + 8].try_into().expect("8"));
            }
            row
        })
        .collect()
}

#[test]
fn zero_padding_gaps_and_any_start_are_accepted_and_ordered_by_time() {
    let fx = fixture(4, 10.0, 640, 480, false);
    // Rename n -> 0(3n+5) with padding, and give the names an order opposite to time.
    let mut want = fx.want.clone();
    for kind in ["image", "depth", "intrinsic", "time"] {
        for (n, p) in frame_files(&fx.dir, kind) {
            let ext = if kind == "image" { "jpeg" } else { "data" };
            let new_n = 20 - 3 * n;
            fs::rename(&p, fx.dir.join(format!("{kind}_{new_n:03}.{ext}"))).expect("rename");
        }
    }
    for f in &mut want.frames {
        f.index = 20 - 3 * f.index;
    }
    let got = read(&fx.dir);
    assert_same_recording(&got, &want);
}

#[test]
fn a_frame_missing_a_file_is_skipped_with_a_warning_naming_it() {
    let fx = fixture(3, 10.0, 640, 480, false);
    fs::remove_file(fx.dir.join("intrinsic_1.data")).expect("rm");
    let (got, report) = read_recording_with_report(&fx.dir, &ReadOptions::default()).expect("read");
    assert_eq!(got.frames.len(), 2);
    assert_eq!(report.skipped_frames, vec![1]);
    assert!(
        got.warnings.iter().any(|w| w.contains("intrinsic_1.data")),
        "{:?}",
        got.warnings
    );
}

#[test]
fn float16_depth_where_meta_says_so() {
    let fx = fixture(2, 10.0, 320, 240, false);
    rewrite(&fx.dir, "depth", |_, b| {
        f32s(&b)
            .iter()
            .flat_map(|v| f2e_io::depth_file::f32_to_f16(*v).to_le_bytes())
            .collect()
    });
    fs::write(
        fx.dir.join("meta.json"),
        r#"{"depth": {"encoding": "float16"}}"#,
    )
    .expect("meta");
    let got = read(&fx.dir);
    for (g, w) in got.frames.iter().zip(&fx.want.frames) {
        assert_eq!((g.depth.width, g.depth.height), (320, 240));
        for (a, b) in g.depth.depth_m.iter().zip(&w.depth.depth_m) {
            assert!(
                (a.is_nan() && b.is_nan()) || (a - b).abs() < 3e-4,
                "{a} {b}"
            );
        }
    }
}

#[test]
fn disparity_depth_where_meta_says_so() {
    let fx = fixture(2, 10.0, 160, 120, false);
    rewrite(&fx.dir, "depth", |_, b| {
        bytes_of(&f32s(&b).iter().map(|v| 1.0 / v).collect::<Vec<_>>())
    });
    fs::write(
        fx.dir.join("meta.json"),
        r#"{"depth": {"unit": "disparity"}}"#,
    )
    .expect("meta");
    let got = read(&fx.dir);
    for (a, b) in got.frames[1]
        .depth
        .depth_m
        .iter()
        .zip(&fx.want.frames[1].depth.depth_m)
    {
        assert!((a.is_nan() && b.is_nan()) || (a - b).abs() < 1e-6);
    }
}

#[test]
fn intrinsics_48_byte_row_major_and_reference_grids() {
    // 48-byte padded simd_float3x3.
    let fx = fixture(2, 10.0, 320, 240, false);
    rewrite(&fx.dir, "intrinsic", |_, b| {
        let m = f32s(&b);
        bytes_of(&[
            m[0], m[1], m[2], 0.0, m[3], m[4], m[5], 0.0, m[6], m[7], m[8], 0.0,
        ])
    });
    assert_same_recording(&read(&fx.dir), &fx.want);
    // Row-major.
    let fx = fixture(2, 10.0, 640, 480, false);
    rewrite(&fx.dir, "intrinsic", |_, b| {
        let m = f32s(&b);
        bytes_of(&[m[0], m[3], m[6], m[1], m[4], m[7], m[2], m[5], m[8]])
    });
    assert_same_recording(&read(&fx.dir), &fx.want);
    // Referred to 4032x3024, inferred from the principal point.
    let fx = fixture(2, 10.0, 640, 480, false);
    let s = 4032.0 / 640.0;
    rewrite(&fx.dir, "intrinsic", |_, b| {
        bytes_of(
            &f32s(&b)
                .iter()
                .enumerate()
                .map(|(i, v)| if i == 8 || *v == 0.0 { *v } else { v * s })
                .collect::<Vec<_>>(),
        )
    });
    let (got, report) = read_recording_with_report(&fx.dir, &ReadOptions::default()).expect("read");
    assert_same_recording(&got, &fx.want);
    assert_eq!(report.intrinsics_reference, Some((4032.0, 3024.0)));
    assert!(
        report.notes.iter().any(|n| n.contains("4032x3024")),
        "{:?}",
        report.notes
    );
    // Referred to 3088x2316, given by meta.json.
    let fx = fixture(2, 10.0, 320, 240, false);
    let s = 3088.0 / 640.0;
    rewrite(&fx.dir, "intrinsic", |_, b| {
        bytes_of(
            &f32s(&b)
                .iter()
                .enumerate()
                .map(|(i, v)| if i == 8 || *v == 0.0 { *v } else { v * s })
                .collect::<Vec<_>>(),
        )
    });
    fs::write(
        fx.dir.join("meta.json"),
        r#"{"intrinsics": {"reference_width": 3088, "reference_height": 2316}}"#,
    )
    .expect("meta");
    assert_same_recording(&read(&fx.dir), &fx.want);
}

fn assert_times_close(got: &Recording, want: &Recording, tol_ns: i64) {
    for (g, w) in got.frames.iter().zip(&want.frames) {
        assert!(
            (g.timestamp_ns - w.timestamp_ns).abs() <= tol_ns,
            "{} vs {}",
            g.timestamp_ns,
            w.timestamp_ns
        );
    }
    for (g, w) in got.imu.iter().zip(&want.imu) {
        assert!(
            (g.timestamp_ns - w.timestamp_ns).abs() <= tol_ns,
            "imu {} vs {}",
            g.timestamp_ns,
            w.timestamp_ns
        );
    }
}

#[test]
fn frame_time_units_are_inferred_at_10_and_30_hz_or_taken_from_meta() {
    for rate in [10.0, 30.0] {
        for unit in [TimeUnit::Ms, TimeUnit::Us] {
            let fx = fixture(5, rate, 160, 120, false);
            let div = unit.ns_per_unit();
            rewrite(&fx.dir, "time", |_, b| {
                (i64::from_le_bytes(b.try_into().expect("8")) / div)
                    .to_le_bytes()
                    .to_vec()
            });
            let (got, report) =
                read_recording_with_report(&fx.dir, &ReadOptions::default()).expect("read");
            assert_eq!(report.frame_time_unit, Some(unit), "{rate} Hz");
            assert_times_close(&got, &fx.want, div);
        }
        // Seconds as float64, as CoreMotion gives them.
        let fx = fixture(5, rate, 160, 120, false);
        rewrite(&fx.dir, "time", |_, b| {
            (i64::from_le_bytes(b.try_into().expect("8")) as f64 * 1e-9)
                .to_le_bytes()
                .to_vec()
        });
        let (got, report) =
            read_recording_with_report(&fx.dir, &ReadOptions::default()).expect("read");
        assert_eq!(report.frame_time_unit, Some(TimeUnit::S));
        assert!(report.frame_time_float);
        assert_times_close(&got, &fx.want, 1_000);
    }
    // A single frame in ms: classified by magnitude, or by meta.json.
    let fx = fixture(1, 10.0, 160, 120, false);
    rewrite(&fx.dir, "time", |_, b| {
        (i64::from_le_bytes(b.try_into().expect("8")) / 1_000_000)
            .to_le_bytes()
            .to_vec()
    });
    assert_eq!(
        read_recording_with_report(&fx.dir, &ReadOptions::default())
            .expect("read")
            .1
            .frame_time_unit,
        Some(TimeUnit::Ms)
    );
    fs::write(fx.dir.join("meta.json"), r#"{"time_unit": "us"}"#).expect("meta");
    assert_eq!(
        read_recording_with_report(&fx.dir, &ReadOptions::default())
            .expect("read")
            .1
            .frame_time_unit,
        Some(TimeUnit::Us)
    );
}

#[test]
fn imu_text_float_time_column_and_mps2() {
    for sep in [" ", ", ", ";", "\t"] {
        let fx = fixture(2, 10.0, 160, 120, false);
        let rows = imu_rows(&fx.dir);
        let mut text = String::from("timestamp ax ay az gx gy gz mx my mz qx qy qz qw ux uy uz\n");
        for r in &rows {
            let mut cols = vec![(r[0].to_bits() as i64).to_string()];
            cols.extend(r[1..].iter().map(|v| v.to_string()));
            text.push_str(&cols.join(sep));
            text.push('\n');
        }
        fs::write(fx.dir.join("IMU.data"), text).expect("write");
        let (got, report) =
            read_recording_with_report(&fx.dir, &ReadOptions::default()).expect("read");
        assert_eq!(report.imu_encoding.as_deref(), Some("text"));
        assert_same_recording(&got, &fx.want);
    }
    // Column 0 as float64 seconds, accelerations in m/s^2.
    let fx = fixture(2, 10.0, 160, 120, false);
    let rows: Vec<f64> = imu_rows(&fx.dir)
        .iter()
        .flat_map(|r| {
            let mut r = *r;
            r[0] = r[0].to_bits() as i64 as f64 * 1e-9;
            for c in [1, 2, 3, 14, 15, 16] {
                r[c] *= f2e_io::STANDARD_GRAVITY_MPS2;
            }
            r
        })
        .collect();
    fs::write(
        fx.dir.join("IMU.data"),
        rows.iter()
            .flat_map(|v| v.to_le_bytes())
            .collect::<Vec<u8>>(),
    )
    .expect("write");
    let (got, report) = read_recording_with_report(&fx.dir, &ReadOptions::default()).expect("read");
    assert_eq!(report.imu_time_source.as_deref(), Some("float64 column 0"));
    assert_eq!(report.accel_unit.as_deref(), Some("m/s^2"));
    assert_eq!(report.imu_time_unit, Some(TimeUnit::S));
    assert_times_close(&got, &fx.want, 1_000);
    for (g, w) in got.imu.iter().zip(&fx.want.imu) {
        assert!((g.accel_mps2 - w.accel_mps2).norm() < 1e-9);
    }
}

#[test]
fn imu_time_file_overrides_column_0_and_degrees_per_second_from_meta() {
    let fx = fixture(2, 10.0, 160, 120, false);
    let rows = imu_rows(&fx.dir);
    let times: Vec<u8> = rows
        .iter()
        .flat_map(|r| (r[0].to_bits() as i64 / 1000).to_le_bytes())
        .collect();
    let garbage: Vec<f64> = rows
        .iter()
        .enumerate()
        .flat_map(|(i, r)| {
            let mut r = *r;
            r[0] = i as f64; // overridden by imu_time.data
            for v in &mut r[4..7] {
                *v = v.to_degrees();
            }
            r
        })
        .collect();
    fs::write(
        fx.dir.join("IMU.data"),
        garbage
            .iter()
            .flat_map(|v| v.to_le_bytes())
            .collect::<Vec<u8>>(),
    )
    .expect("imu");
    fs::write(fx.dir.join("imu_time.data"), times).expect("times");
    fs::write(
        fx.dir.join("meta.json"),
        r#"{"imu": {"rotation_unit": "deg/s"}}"#,
    )
    .expect("meta");
    let (got, report) = read_recording_with_report(&fx.dir, &ReadOptions::default()).expect("read");
    assert_eq!(report.imu_time_source.as_deref(), Some("imu_time.data"));
    assert_eq!(report.imu_time_unit, Some(TimeUnit::Us));
    assert_same_recording(&got, &fx.want);
}

#[test]
fn joints_separators_brackets_header_and_ms() {
    let fx = fixture(3, 10.0, 160, 120, true);
    let joints = fx.want.joints.clone().expect("robot");
    let mut text = String::from("time,j1,j2,j3,j4,j5,j6\n");
    for (i, j) in joints.iter().enumerate() {
        let q: Vec<String> = j.joints_rad.iter().map(|v| format!("{v:?}")).collect();
        let sep = [", ", "; ", " "][i % 3];
        text.push_str(&format!(
            "{}{sep}[{}]\n",
            j.timestamp_ns / 1_000_000,
            q.join(sep)
        ));
    }
    fs::write(fx.dir.join("joints.txt"), text).expect("joints");
    let (got, report) = read_recording_with_report(&fx.dir, &ReadOptions::default()).expect("read");
    assert_eq!(report.joints_time_unit, Some(TimeUnit::Ms));
    assert_eq!(got.joints, Some(joints));
}

#[test]
fn landscape_depth_under_a_portrait_jpeg_is_detected_from_the_principal_point() {
    let fx = fixture(2, 10.0, 640, 480, false);
    for n in 0..2 {
        let portrait = image(480, 640, n);
        let p = fx.dir.join(format!("image_{n}.jpeg"));
        fs::write(
            &p,
            f2e_io::recording_writer::encode_jpeg(&p, &portrait, 90).expect("jpeg"),
        )
        .expect("write");
    }
    let (got, report) = read_recording_with_report(&fx.dir, &ReadOptions::default()).expect("read");
    assert_eq!(report.image_size, Some((480, 640)));
    for (g, w) in got.frames.iter().zip(&fx.want.frames) {
        assert!(same_depth(&g.depth, &w.depth));
        assert!(
            (g.camera.cx - w.camera.cx).abs() < 1e-4 && (g.camera.fx - w.camera.fx).abs() < 1e-4
        );
    }
    assert!(
        report.notes.iter().any(|n| n.contains("other orientation")),
        "{:?}",
        report.notes
    );
}
