//! Malformed input: a clear error naming the file and what is wrong, never a
//! panic. A damaged frame is skipped with a warning that says so, as a frame
//! with a missing file is; a recording none of whose frames decodes is an
//! error.

mod common;

use common::*;
use f2e_io::{IoError, ReadOptions, read_recording, write_recording};
use std::fs;
use std::path::{Path, PathBuf};

fn canonical(frames: u32) -> (tempfile::TempDir, PathBuf) {
    let tmp = tempfile::tempdir().expect("tempdir");
    let dir = tmp.path().join("S01_L_H");
    write_recording(&dir, &recording(frames, 10.0, 320, 240, false)).expect("write");
    (tmp, dir)
}

/// Reads `dir`, expects an error whose text contains every needle.
fn expect_error(dir: &Path, needles: &[&str]) -> IoError {
    let err = read_recording(dir, &ReadOptions::default()).expect_err("must fail");
    let text = err.to_string();
    for n in needles {
        assert!(text.contains(n), "error {text:?} does not mention {n:?}");
    }
    err
}

/// Reads `dir` (frames 0 and 1), expects frame `skipped` alone to be left
/// out, with a warning naming it whose text contains every needle.
fn expect_skipped(dir: &Path, skipped: u32, needles: &[&str]) {
    let rec = read_recording(dir, &ReadOptions::default()).expect("the other frame reads");
    let kept: Vec<u32> = rec.frames.iter().map(|f| f.index).collect();
    assert_eq!(kept, vec![1 - skipped], "{:?}", rec.warnings);
    let w = rec
        .warnings
        .iter()
        .find(|w| w.starts_with(&format!("frame {skipped} skipped")))
        .unwrap_or_else(|| panic!("no warning for frame {skipped}: {:?}", rec.warnings));
    for n in needles {
        assert!(w.contains(n), "warning {w:?} does not mention {n:?}");
    }
}

#[test]
fn truncated_empty_and_unfitting_depth_files() {
    let (_t, dir) = canonical(2);
    let p = dir.join("depth_1.data");
    let b = fs::read(&p).expect("read");
    fs::write(&p, &b[..b.len() - 3]).expect("truncate");
    expect_skipped(&dir, 1, &["depth_1.data", "truncated"]);
    fs::write(&p, []).expect("empty");
    expect_skipped(&dir, 1, &["depth_1.data", "empty"]);
    fs::write(&p, vec![0u8; 4 * 1000]).expect("odd size");
    expect_skipped(&dir, 1, &["depth_1.data", "fit no depth resolution"]);
    // With every frame damaged the recording is an error, the first frame's.
    fs::write(dir.join("depth_0.data"), []).expect("empty");
    expect_error(&dir, &["depth_0.data", "empty"]);
}

#[test]
fn nan_and_inf_intrinsics_and_wrong_sizes() {
    let (_t, dir) = canonical(2);
    let p = dir.join("intrinsic_0.data");
    let mut m: Vec<f32> = fs::read(&p)
        .expect("read")
        .chunks_exact(4)
        .map(|c| f32::from_le_bytes([c[0], c[1], c[2], c[3]]))
        .collect();
    m[0] = f32::NAN;
    fs::write(
        &p,
        m.iter().flat_map(|v| v.to_le_bytes()).collect::<Vec<u8>>(),
    )
    .expect("write");
    expect_skipped(&dir, 0, &["intrinsic_0.data", "non-finite"]);
    m[0] = f32::INFINITY;
    fs::write(
        &p,
        m.iter().flat_map(|v| v.to_le_bytes()).collect::<Vec<u8>>(),
    )
    .expect("write");
    expect_skipped(&dir, 0, &["intrinsic_0.data", "non-finite"]);
    fs::write(&p, [0u8; 40]).expect("write");
    expect_skipped(&dir, 0, &["intrinsic_0.data", "40 bytes"]);
    fs::write(dir.join("intrinsic_1.data"), [0u8; 40]).expect("write");
    expect_error(&dir, &["intrinsic_0.data", "40 bytes"]);
}

#[test]
fn imu_rows_of_the_wrong_width() {
    let (_t, dir) = canonical(1);
    let p = dir.join("IMU.data");
    let mut b = fs::read(&p).expect("read");
    b.extend([0u8; 8]);
    fs::write(&p, &b).expect("write");
    expect_error(&dir, &["IMU.data", "136-byte rows"]);
    fs::write(
        &p,
        "1 2 3 4 5 6 7 8 9 10 11 12 13 14 15 16 17\n2 2 3 4 5 6 7 8 9 10 11 12 13 14 15 16\n",
    )
    .expect("write");
    expect_error(&dir, &["IMU.data", "line 2", "16 values"]);
}

#[test]
fn non_monotonic_and_duplicate_timestamps() {
    let (_t, dir) = canonical(3);
    // IMU: swap two rows.
    let p = dir.join("IMU.data");
    let mut b = fs::read(&p).expect("read");
    let (a, rest) = b.split_at_mut(136);
    a.swap_with_slice(&mut rest[..136]);
    fs::write(&p, &b).expect("write");
    expect_error(&dir, &["IMU.data", "row 2", "not after"]);
    let (_t, dir) = canonical(3);
    fs::copy(dir.join("time_0.data"), dir.join("time_2.data")).expect("copy");
    expect_error(&dir, &["time_", "duplicate timestamp"]);
    let (_t, dir) = canonical(1);
    fs::write(dir.join("joints.txt"), "200 0 0 0 0 0 0\n100 0 0 0 0 0 0\n").expect("write");
    expect_error(&dir, &["joints.txt", "not after"]);
}

#[test]
fn missing_folder_not_a_recording_and_bad_meta() {
    let tmp = tempfile::tempdir().expect("tempdir");
    let missing = tmp.path().join("nope");
    let err = expect_error(&missing, &["nope"]);
    assert!(matches!(err, IoError::Io { .. }));
    fs::write(tmp.path().join("readme.txt"), "hello").expect("write");
    let err = expect_error(tmp.path(), &["not a recording"]);
    assert!(matches!(err, IoError::NotARecording { .. }));
    let err = expect_error(&tmp.path().join("readme.txt"), &["not a folder"]);
    assert!(matches!(err, IoError::NotARecording { .. }));
    let (_t, dir) = canonical(1);
    fs::write(dir.join("meta.json"), "{ not json").expect("write");
    expect_error(&dir, &["meta.json", "invalid JSON"]);
    fs::write(dir.join("meta.json"), r#"{"time_unit": "fortnights"}"#).expect("write");
    expect_error(&dir, &["meta.json", "fortnights"]);
}

#[test]
fn unreadable_jpegs_and_short_time_files() {
    let (_t, dir) = canonical(2);
    fs::write(dir.join("image_1.jpeg"), b"\xff\xd8 not really a jpeg").expect("write");
    expect_skipped(&dir, 1, &["image_1.jpeg", "unreadable JPEG"]);
    // Without decoding the images, the header is still read (for the size).
    let header_only = ReadOptions {
        load_images: false,
        ..Default::default()
    };
    let rec = read_recording(&dir, &header_only).expect("frame 0 reads");
    assert_eq!(rec.frames.len(), 1);
    assert!(
        rec.warnings.iter().any(|w| w.contains("image_1.jpeg")),
        "{:?}",
        rec.warnings
    );
    let (_t, dir) = canonical(1);
    fs::write(dir.join("time_0.data"), [1u8, 2, 3]).expect("write");
    expect_error(&dir, &["time_0.data", "3 bytes"]);
}

#[test]
fn bad_lens_distortion_in_meta_json() {
    let (_t, dir) = canonical(2);
    let meta = |intrinsics: &str| {
        fs::write(
            dir.join("meta.json"),
            format!(r#"{{"intrinsics": {intrinsics}}}"#),
        )
        .expect("write")
    };
    meta(r#"{"lens_distortion_center": [160, 120]}"#);
    expect_error(&dir, &["meta.json", "needs both"]);
    meta(r#"{"lens_distortion_center": [160, 120], "lens_distortion_lookup_table": [0, "x"]}"#);
    expect_error(
        &dir,
        &[
            "meta.json",
            "lens_distortion_lookup_table",
            "finite numbers",
        ],
    );
    meta(r#"{"lens_distortion_center": [160], "lens_distortion_lookup_table": [0, 0.01]}"#);
    expect_error(&dir, &["meta.json", "[x, y]"]);
    meta(r#"{"lens_distortion_center": [160, 120], "lens_distortion_lookup_table": [0.01]}"#);
    expect_error(&dir, &["meta.json", "at least 2"]);
    // Checked against the frame's reference size: every frame fails alike.
    meta(
        r#"{"lens_distortion_center": [160, 120], "lens_distortion_lookup_table": [0, 0, -0.6, -0.7]}"#,
    );
    expect_error(&dir, &["folds over"]);
    meta(r#"{"lens_distortion_center": [900, 120], "lens_distortion_lookup_table": [0, 0.01]}"#);
    expect_error(&dir, &["lens distortion", "outside"]);
    // Apple's own names are read too; a zero distortion changes no pixel.
    meta(
        r#"{"lensDistortionCenter": {"x": 160, "y": 120}, "lensDistortionLookupTable": [0, 0, 0]}"#,
    );
    let (rec, report) =
        f2e_io::read_recording_with_report(&dir, &ReadOptions::default()).expect("reads");
    assert!(
        report.notes.iter().any(|n| n.contains("rectified")),
        "{:?}",
        report.notes
    );
    assert!(rec.meta.rectified);
    // Two tables that are not each other's inverse: read, and said.
    meta(
        r#"{"lens_distortion_center": [322, 238], "lens_distortion_lookup_table": [0, -0.02, -0.08], "inverse_lens_distortion_lookup_table": [0, 0, 0]}"#,
    );
    let (_, report) =
        f2e_io::read_recording_with_report(&dir, &ReadOptions::default()).expect("reads");
    assert!(
        report
            .notes
            .iter()
            .any(|n| n.contains("each other's inverse")),
        "{:?}",
        report.notes
    );
    // Written back, the frames are pinhole: the tables are left out, so a
    // reader does not rectify them twice.
    meta(
        r#"{"lens_distortion_center": [322, 238], "lens_distortion_lookup_table": [0, -0.02, -0.08]}"#,
    );
    let bent = read_recording(&dir, &ReadOptions::default()).expect("reads");
    let again = dir.with_file_name("S01_L_H_again");
    write_recording(&again, &bent).expect("write");
    let written: serde_json::Value =
        serde_json::from_str(&fs::read_to_string(again.join("meta.json")).expect("meta"))
            .expect("json");
    assert!(
        written["intrinsics"]
            .get("lens_distortion_center")
            .is_none(),
        "{written}"
    );
    let reread = read_recording(&again, &ReadOptions::default()).expect("reads");
    assert!(!reread.meta.rectified);
    assert_eq!(
        reread.frames[0].depth.depth_m.len(),
        bent.frames[0].depth.depth_m.len()
    );
    let same = reread.frames[0]
        .depth
        .depth_m
        .iter()
        .zip(&bent.frames[0].depth.depth_m)
        .all(|(x, y)| x == y || (x.is_nan() && y.is_nan()));
    assert!(same, "rectified twice");
    fs::remove_file(dir.join("meta.json")).expect("remove");
    let unrectified = read_recording(&dir, &ReadOptions::default()).expect("reads");
    for (a, b) in rec.frames.iter().zip(&unrectified.frames) {
        let same = a
            .depth
            .depth_m
            .iter()
            .zip(&b.depth.depth_m)
            .all(|(x, y)| x == y || (x.is_nan() && y.is_nan()));
        assert!(same, "frame {}", a.index);
        assert_eq!(a.image, b.image);
    }
}

#[test]
fn depth_filtered_in_meta_json_must_be_a_boolean() {
    let (_t, dir) = canonical(2);
    let meta = |depth: &str| {
        fs::write(dir.join("meta.json"), format!(r#"{{"depth": {depth}}}"#)).expect("write")
    };
    meta(r#"{"filtered": "yes"}"#);
    expect_error(&dir, &["meta.json", "depth.filtered", "true or false"]);
    meta(r#"{"isDepthDataFiltered": 1}"#);
    expect_error(&dir, &["meta.json", "depth.isDepthDataFiltered"]);
    meta(r#"{"isDepthDataFiltered": true}"#);
    let rec = f2e_io::read_recording(&dir, &ReadOptions::default()).expect("reads");
    assert_eq!(rec.meta.depth_filtered, Some(true));
    assert!(
        rec.warnings
            .iter()
            .any(|w| w.contains("filtered on the phone"))
    );
}
