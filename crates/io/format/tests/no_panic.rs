//! Property tests: no input to a binary reader may panic.

use f2e_io::depth_file::{decode_depth, infer_depth_layout};
use f2e_io::meta::{DepthEncoding, DepthQuantity, MetaHints};
use proptest::prelude::*;
use std::path::Path;

proptest! {
    #![proptest_config(ProptestConfig { cases: 256, ..ProptestConfig::default() })]

    #[test]
    fn depth_reader_never_panics(bytes in proptest::collection::vec(any::<u8>(), 0..2000), w in 0u32..2000, h in 0u32..2000, f16 in any::<bool>()) {
        let hints = MetaHints { depth_encoding: f16.then_some(DepthEncoding::Float16), ..Default::default() };
        if let Ok((layout, _)) = infer_depth_layout(bytes.len(), Some((w, h)), &hints) {
            let d = decode_depth(&bytes, layout.encoding, DepthQuantity::DepthM, 1.5);
            prop_assert_eq!(d.len(), layout.width as usize * layout.height as usize);
        }
    }

    #[test]
    fn intrinsics_reader_never_panics(floats in proptest::collection::vec(any::<f32>(), 0..14), cut in 0usize..4) {
        let mut bytes: Vec<u8> = floats.iter().flat_map(|v| v.to_le_bytes()).collect();
        bytes.truncate(bytes.len().saturating_sub(cut));
        if let Ok(raw) = f2e_io::intrinsics_file::parse_intrinsics(&bytes) {
            let (r, _) = f2e_io::intrinsics_file::reference_grid(&raw, (640, 480), Some((640, 480)), None);
            let _ = f2e_io::intrinsics_file::camera_for(&raw, r, (640, 480));
        }
    }

    #[test]
    fn imu_reader_never_panics(bytes in proptest::collection::vec(any::<u8>(), 0..700), text in proptest::option::of(any::<bool>())) {
        let _ = f2e_io::imu_file::parse_imu_file(Path::new("IMU.data"), &bytes, text);
        let _ = f2e_io::imu_file::parse_imu_time_file(Path::new("imu_time.data"), &bytes, bytes.len() / 8);
    }

    #[test]
    fn imu_reader_never_panics_on_float_rows(vals in proptest::collection::vec(any::<f64>(), 0..60)) {
        let bytes: Vec<u8> = vals.iter().flat_map(|v| v.to_le_bytes()).collect();
        if let Ok(rows) = f2e_io::imu_file::parse_imu_file(Path::new("IMU.data"), &bytes, Some(false)) {
            let unit = f2e_io::time_unit::infer_time_unit(&rows.times, 0.01);
            for t in rows.times { let _ = t.to_ns(unit); }
        }
    }

    #[test]
    fn text_readers_never_panic(text in "[0-9eE+\\-., ;\\[\\]\nx#]{0,300}") {
        let _ = f2e_io::joints_file::parse_joints_file(Path::new("joints.txt"), &text);
        let _ = f2e_io::imu_file::parse_imu_file(Path::new("IMU.data"), text.as_bytes(), Some(true));
        let _ = f2e_io::tum::parse_tum(Path::new("t.tum"), &text);
    }

    #[test]
    fn ply_reader_never_panics(body in proptest::collection::vec(any::<u8>(), 0..400), fmt in 0usize..3, nv in 0usize..20, nf in 0usize..20) {
        let format = ["ascii", "binary_little_endian", "binary_big_endian"][fmt];
        let mut bytes = format!(
            "ply\nformat {format} 1.0\nelement vertex {nv}\nproperty float x\nproperty float y\nproperty double z\nproperty uchar red\nproperty uchar green\nproperty uchar blue\nelement face {nf}\nproperty list uchar int vertex_indices\nend_header\n"
        ).into_bytes();
        bytes.extend(body);
        let _ = f2e_io::ply::parse_ply_mesh(Path::new("m.ply"), &bytes);
    }

    #[test]
    fn ply_reader_never_panics_on_garbage(bytes in proptest::collection::vec(any::<u8>(), 0..400)) {
        let _ = f2e_io::ply::parse_ply_mesh(Path::new("m.ply"), &bytes);
    }
}

proptest! {
    #![proptest_config(ProptestConfig { cases: 256, ..ProptestConfig::default() })]

    #[test]
    fn stl_reader_never_panics(mut bytes in proptest::collection::vec(any::<u8>(), 0..400), n in 0u32..8, binary in any::<bool>()) {
        if binary && bytes.len() >= 84 {
            bytes[80..84].copy_from_slice(&n.to_le_bytes());
            bytes.truncate(84 + 50 * n as usize);
        }
        let _ = f2e_io::stl::parse_stl(Path::new("m.stl"), &bytes);
    }

    #[test]
    fn threemf_and_obj_readers_never_panic(bytes in proptest::collection::vec(any::<u8>(), 0..400), text in "[vf0-9 \\-/\n.]{0,200}") {
        let _ = f2e_io::threemf::parse_3mf(Path::new("m.3mf"), &bytes);
        let _ = f2e_io::obj::parse_obj(Path::new("m.obj"), &text);
    }
}
