//! Reader speed: writes a canonical recording of N 640x480 frames (JPEG +
//! float32 depth) with 100 Hz IMU into a temp folder, then times
//! `read_recording` with and without JPEG decoding (best of 3).
//!
//! `cargo run --release -p f2e_io --example read_speed -- [frames]`

use f2e_geom::{PinholeCamera, Vec3};
use f2e_io::{DepthMap, Frame, ImuSample, ReadOptions, RecordingWriter, RgbImage, read_recording};
use std::time::Instant;

fn main() -> Result<(), Box<dyn std::error::Error>> {
    let frames: u32 = std::env::args().nth(1).map_or(Ok(100), |s| s.parse())?;
    let dir = std::env::temp_dir().join(format!("f2e_read_speed_{}", std::process::id()));
    let _ = std::fs::remove_dir_all(&dir);
    let mut w = RecordingWriter::create(&dir)?;
    let camera = PinholeCamera::new(500.0, 500.0, 320.0, 240.0, 640, 480)?;
    for n in 0..frames {
        let mut rgb = Vec::with_capacity(640 * 480 * 3);
        for r in 0..480u32 {
            for c in 0..640u32 {
                rgb.extend([(c / 3) as u8, (r / 2) as u8, ((c + r + n) % 256) as u8]);
            }
        }
        let depth_m = (0..640 * 480)
            .map(|i| 0.2 + (i % 640) as f32 * 1e-4)
            .collect();
        let frame = Frame {
            index: n,
            timestamp_ns: n as i64 * 100_000_000,
            camera,
            depth: DepthMap {
                width: 640,
                height: 480,
                depth_m,
            },
            image: Some(RgbImage {
                width: 640,
                height: 480,
                rgb,
            }),
        };
        w.write_frame(&frame, 90)?;
    }
    let imu: Vec<ImuSample> = (0..frames as i64 * 10)
        .map(|i| ImuSample {
            timestamp_ns: i * 10_000_000,
            accel_mps2: Vec3::new(0.0, 0.0, 9.81),
            gyro_radps: Vec3::zeros(),
            magnetic_ut: Vec3::zeros(),
            attitude_xyzw: [0.0, 0.0, 0.0, 1.0],
            user_accel_mps2: Vec3::zeros(),
        })
        .collect();
    w.append_imu(&imu)?;
    w.finish(&serde_json::Value::Null)?;
    for load_images in [true, false] {
        let options = ReadOptions {
            load_images,
            ..ReadOptions::default()
        };
        let mut best = f64::INFINITY;
        for _ in 0..3 {
            let t = Instant::now();
            let rec = read_recording(&dir, &options)?;
            best = best.min(t.elapsed().as_secs_f64());
            assert_eq!(rec.frames.len(), frames as usize);
        }
        println!(
            "read_recording {frames} frames 640x480, load_images={load_images}: {:.3} s (best of 3, {} threads)",
            best,
            rayon::current_num_threads()
        );
    }
    std::fs::remove_dir_all(&dir)?;
    Ok(())
}
