//! Monte Carlo: the simulated depth noise on a fronto-parallel plane matches
//! the model σ_z = k·z², with the model's spatial correlation.
//! `cargo test -p f2e_sim --release --test noise_statistics -- --nocapture` prints the figures.

use f2e_geom::{PinholeCamera, Se3, TriangleMesh, Vec3};
use f2e_io::Side;
use f2e_sim::depth_noise::sense_depth;
use f2e_sim::raycast::cast_image;
use f2e_sim::{DepthNoiseConfig, Scene};
use rand::SeedableRng;

fn plane_scene(z: f64) -> Scene {
    let v = vec![
        Vec3::new(-2.0, -2.0, z),
        Vec3::new(2.0, -2.0, z),
        Vec3::new(2.0, 2.0, z),
        Vec3::new(-2.0, 2.0, z),
    ];
    let mesh = TriangleMesh::new(v, vec![[0, 2, 1], [0, 3, 2]]);
    Scene::from_mesh(
        mesh,
        Side::Right,
        Vec3::new(0.0, 0.0, z),
        -Vec3::z(),
        [0.5, 0.4, 0.3],
    )
}

struct Stats {
    sigma_m: f64,
    rho1: f64,
    rho4: f64,
    valid: f64,
}

fn measure(z: f64, cfg: &DepthNoiseConfig, frames: u64) -> Stats {
    let scene = plane_scene(z);
    let camera = PinholeCamera::new(437.0, 437.0, 320.0, 240.0, 640, 480).expect("camera");
    let pose = Se3::identity();
    let rays = cast_image(&scene, &camera, &pose, 2.0);
    let (w, h) = (640usize, 480usize);
    let (mut s1, mut s2, mut n) = (0.0, 0.0, 0.0);
    let (mut c1, mut n1, mut c4, mut n4) = (0.0, 0.0, 0.0, 0.0);
    let mut residuals = Vec::new();
    let mut valid = 0usize;
    for f in 0..frames {
        let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(100 + f);
        let d = sense_depth(&rays, &scene, &pose, cfg, 0.0, &mut rng);
        let r: Vec<f64> = d
            .iter()
            .map(|v| {
                if v.is_finite() {
                    *v as f64 - z
                } else {
                    f64::NAN
                }
            })
            .collect();
        for v in r.iter().filter(|v| v.is_finite()) {
            s1 += v;
            s2 += v * v;
            n += 1.0;
            valid += 1;
        }
        residuals.push(r);
    }
    let mean = s1 / n;
    let var = s2 / n - mean * mean;
    for r in &residuals {
        for row in 0..h {
            for col in 0..w - 4 {
                let a = r[row * w + col];
                let (b1, b4) = (r[row * w + col + 1], r[row * w + col + 4]);
                if a.is_finite() && b1.is_finite() {
                    c1 += (a - mean) * (b1 - mean);
                    n1 += 1.0;
                }
                if a.is_finite() && b4.is_finite() {
                    c4 += (a - mean) * (b4 - mean);
                    n4 += 1.0;
                }
            }
        }
    }
    Stats {
        sigma_m: var.sqrt(),
        rho1: c1 / n1 / var,
        rho4: c4 / n4 / var,
        valid: valid as f64 / (frames as f64 * (w * h) as f64),
    }
}

#[test]
fn depth_noise_matches_the_model() {
    let mut cfg = DepthNoiseConfig {
        quantize_float16: false,
        ..DepthNoiseConfig::default()
    };
    cfg.projector_shadows = false;
    let corr = cfg.correlated_fraction;
    let s = cfg.correlation_kernel_sigma_px;
    let want1 = corr * (-1.0 / (4.0 * s * s)).exp();
    let want4 = corr * (-16.0 / (4.0 * s * s)).exp();
    for z in [0.2, 0.25, 0.4] {
        let st = measure(z, &cfg, 6);
        let want = cfg.sigma_z_per_m2 * z * z;
        eprintln!(
            "z {z:.2} m: sigma {:.4} mm (model {:.4} mm, ratio {:.3}), rho(1 px) {:.3} (model {want1:.3}), rho(4 px) {:.3} (model {want4:.3}), valid {:.4}",
            st.sigma_m * 1e3,
            want * 1e3,
            st.sigma_m / want,
            st.rho1,
            st.rho4,
            st.valid
        );
        assert!(
            (st.sigma_m / want - 1.0).abs() < 0.05,
            "z {z}: sigma {} vs {want}",
            st.sigma_m
        );
        assert!(
            (st.rho1 - want1).abs() < 0.03,
            "rho1 {} vs {want1}",
            st.rho1
        );
        assert!(
            (st.rho4 - want4).abs() < 0.05,
            "rho4 {} vs {want4}",
            st.rho4
        );
        // Random dropouts only (no edges, no grazing on a frontal plane).
        assert!(
            (st.valid - (1.0 - cfg.random_dropout_probability)).abs() < 0.01,
            "valid {}",
            st.valid
        );
    }
    // float16 quantisation adds step²/12 of variance (step 2^-12 m at 0.25-0.5 m).
    let q = DepthNoiseConfig {
        quantize_float16: true,
        ..cfg
    };
    let st = measure(0.3, &q, 3);
    let step = 2f64.powi(-12);
    let want = ((q.sigma_z_per_m2 * 0.09).powi(2) + step * step / 12.0).sqrt();
    eprintln!(
        "quantised z 0.30 m: sigma {:.4} mm (model {:.4} mm)",
        st.sigma_m * 1e3,
        want * 1e3
    );
    assert!((st.sigma_m / want - 1.0).abs() < 0.06);
}
