//! The canonical layout: write with the writer, read back, compare.

mod common;

use common::*;
use f2e_io::{
    ReadOptions, RecordingWriter, TimeUnit, read_recording, read_recording_with_report,
    write_recording,
};

#[test]
fn canonical_recording_round_trips() {
    let dir = tempfile::tempdir().expect("tempdir");
    let path = dir.path().join("S01_L_R_F");
    let want = recording(5, 10.0, 640, 480, true);
    write_recording(&path, &want).expect("write");
    let (got, report) = read_recording_with_report(&path, &ReadOptions::default()).expect("read");
    assert_same_recording(&got, &want);
    assert_eq!(report.frame_time_unit, Some(TimeUnit::Ns));
    assert_eq!(report.imu_time_unit, Some(TimeUnit::Ns));
    assert_eq!(report.accel_unit.as_deref(), Some("g"));
    let name = got.name.expect("name parsed");
    assert!(name.feature_card);
    assert!(got.warnings.is_empty(), "{:?}", got.warnings);
}

#[test]
fn smaller_depth_and_30_hz_round_trip() {
    let dir = tempfile::tempdir().expect("tempdir");
    let path = dir.path().join("rec");
    let want = recording(4, 30.0, 320, 240, false);
    write_recording(&path, &want).expect("write");
    let got = read_recording(&path, &ReadOptions::default()).expect("read");
    assert_same_recording(&got, &want);
}

#[test]
fn writer_stores_raw_bytes_unchanged_and_refuses_non_empty_folders() {
    let dir = tempfile::tempdir().expect("tempdir");
    let path = dir.path().join("raw");
    let src = dir.path().join("src");
    let rec = recording(2, 10.0, 640, 480, false);
    write_recording(&src, &rec).expect("write src");
    let mut w = RecordingWriter::create(&path).expect("create");
    for n in 0..2 {
        let f = |name: String| std::fs::read(src.join(name)).expect("read src");
        w.write_frame_files(
            n,
            &f(format!("image_{n}.jpeg")),
            &f(format!("depth_{n}.data")),
            &f(format!("intrinsic_{n}.data")),
            &f(format!("time_{n}.data")),
        )
        .expect("write raw");
    }
    w.append_imu(&rec.imu[..7]).expect("imu part 1");
    w.append_imu(&rec.imu[7..]).expect("imu part 2");
    w.finish(&serde_json::json!({"format": "fit2ear-recording/1", "device": "iPhone X"}))
        .expect("finish");
    for name in [
        "image_1.jpeg",
        "depth_0.data",
        "intrinsic_1.data",
        "time_0.data",
        "IMU.data",
    ] {
        assert_eq!(
            std::fs::read(src.join(name)).expect("a"),
            std::fs::read(path.join(name)).expect("b"),
            "{name}"
        );
    }
    let got = read_recording(
        &path,
        &ReadOptions {
            load_images: false,
            ..Default::default()
        },
    )
    .expect("read");
    assert_eq!(got.meta.device.as_deref(), Some("iPhone X"));
    assert!(got.frames[0].image.is_none());
    assert!(matches!(
        RecordingWriter::create(&path),
        Err(f2e_io::IoError::DestinationNotEmpty { .. })
    ));
}
