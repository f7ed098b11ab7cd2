//! How well the IMU-to-frames time offset can be recovered from rotations
//! alone: the simulator's true camera poses (optionally with per-frame rotation
//! noise like registration's) against its gyro, through
//! `f2e_fusion::calibrate::imu_time_offset`.
//!
//! ```text
//! cargo run --release -p f2e_fusion --example time_offset_check -- [--capture hand|robot] [--seeds 5] [--noise-deg 0.2] [--sim-offset-ms 0]
//! ```
#![allow(clippy::unwrap_used, clippy::expect_used)]

use f2e_geom::{Se3, So3, Vec3};
use f2e_imu::ImuMeasurement;
use f2e_sim::{SimConfig, simulate_in_memory};
use rand::{Rng, SeedableRng};

#[path = "common/args.rs"]
mod args;
use args::arg;

fn main() {
    let args: Vec<String> = std::env::args().skip(1).collect();
    let capture = arg(&args, "--capture", "hand".to_string());
    let seeds: u64 = arg(&args, "--seeds", 5);
    let noise_deg: f64 = arg(&args, "--noise-deg", 0.0);
    let sim_offset_ms: f64 = arg(&args, "--sim-offset-ms", 0.0);
    let recording: String = arg(&args, "--recording", String::new());
    if !recording.is_empty() {
        // A recording on disk against trajectories in TUM files.
        let opts = f2e_io::ReadOptions {
            load_images: false,
            ..Default::default()
        };
        let rec = f2e_io::read_recording(std::path::Path::new(&recording), &opts).expect("read");
        let imu: Vec<ImuMeasurement> = rec
            .imu
            .iter()
            .map(|s| ImuMeasurement::new(s.timestamp_ns, s.accel_mps2, s.gyro_radps))
            .collect();
        let times: Vec<i64> = rec.frames.iter().map(|f| f.timestamp_ns).collect();
        for tum in args.iter().skip_while(|a| *a != "--tum").skip(1) {
            let poses: Vec<Se3> = f2e_io::read_tum(std::path::Path::new(tum))
                .expect("tum")
                .into_iter()
                .map(|(_, p)| p)
                .collect();
            let e = f2e_fusion::calibrate::imu_time_offset(&imu, &times, &poses, 0.2);
            println!("{tum}: {:?}", e.map(|e| -e.offset_ns as f64 * 1e-6));
        }
        return;
    }
    for seed in 1..=seeds {
        let mut sim = if capture == "hand" {
            SimConfig::hand_default(seed)
        } else {
            SimConfig::robot_default(seed)
        };
        // A tiny camera: only timestamps and true poses are used.
        sim.camera.width = 80;
        sim.camera.height = 60;
        sim.imu.time_offset_ns = (sim_offset_ms * 1e6) as i64;
        let (rec, gt) = simulate_in_memory(&sim).expect("simulation");
        let imu: Vec<ImuMeasurement> = rec
            .imu
            .iter()
            .map(|s| ImuMeasurement::new(s.timestamp_ns, s.accel_mps2, s.gyro_radps))
            .collect();
        let times: Vec<i64> = rec.frames.iter().map(|f| f.timestamp_ns).collect();
        let mut rng = rand::rngs::StdRng::seed_from_u64(seed);
        let poses: Vec<Se3> = gt
            .world_from_camera
            .iter()
            .map(|(_, p)| {
                let axis = Vec3::new(
                    rng.random::<f64>() - 0.5,
                    rng.random::<f64>() - 0.5,
                    rng.random::<f64>() - 0.5,
                );
                let axis = axis.normalize() * noise_deg.to_radians();
                Se3::new(p.rotation * So3::exp(&axis), p.translation)
            })
            .collect();
        let est = f2e_fusion::calibrate::imu_time_offset(&imu, &times, &poses, 0.2);
        match est {
            Some(e) => println!(
                "seed {seed}: estimated {:+.2} ms (truth {:+.2} ms), correlation {:.3}",
                -e.offset_ns as f64 * 1e-6,
                sim_offset_ms,
                e.correlation
            ),
            None => println!("seed {seed}: no estimate"),
        }
    }
}
