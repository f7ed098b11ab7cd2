//! The subject's head moving during the scan (UNVERIFIED model).
//!
//! The paper fixes the head with a chin rest for robot scans; free-hand, the
//! user moves the phone around their own ear. Neither holds a head still:
//! breathing and postural sway move it by tenths of a millimetre on a chin
//! rest and by millimetres without one (our estimate; no measurement of
//! either is in `domain-facts.md`). The arm's joint log and the IMU measure
//! the camera in the lab, the depth frames see it relative to the head: the
//! two disagree by the head's motion.
//!
//! Model: the head turns and shifts about a pivot in the neck, below the
//! head's centre, by a smooth random motion: per axis of rotation and of
//! translation, a sum of [`COMPONENTS`] sinusoids with frequencies drawn
//! log-uniformly in [[`MIN_FREQUENCY_HZ`], `max_frequency_hz`] and random
//! phases, scaled so that over the recording the rotation angle and the
//! pivot's shift have the configured RMS. The lab frame is the head frame at
//! rest: the motion is about the rest pose, not from it (its slowest
//! components act as offsets over a 10 s scan, so `lab_from_head(0)` is not
//! the identity). Limits: the pivot assumes the simulator's own head (origin
//! at the head's centre, z up), not an external mesh; the scene's light
//! moves with the head (it stays in the scene's frame), which changes the
//! shading only by the head's small turn.

use crate::config::HeadMotionConfig;
use f2e_geom::{Se3, Vec3, Vec6};
use rand::Rng;

/// Sinusoids per axis.
const COMPONENTS: usize = 4;
/// Lowest frequency of a component, Hz (a slow drift over a 10 s scan).
pub const MIN_FREQUENCY_HZ: f64 = 0.03;
/// Samples over the recording used to scale the motion to its RMS.
const RMS_SAMPLES: usize = 512;

/// One axis: `Σ a_k sin(2π f_k t + φ_k)`.
#[derive(Clone, Debug)]
struct Axis {
    /// `(amplitude, frequency Hz, phase rad)` per component.
    terms: Vec<(f64, f64, f64)>,
}

impl Axis {
    fn draw(max_frequency_hz: f64, rng: &mut impl Rng) -> Self {
        let (lo, hi) = (
            MIN_FREQUENCY_HZ.ln(),
            max_frequency_hz.max(MIN_FREQUENCY_HZ).ln(),
        );
        let terms = (0..COMPONENTS)
            .map(|_| {
                let f = if hi > lo {
                    rng.random_range(lo..hi).exp()
                } else {
                    MIN_FREQUENCY_HZ
                };
                let phase = rng.random_range(0.0..std::f64::consts::TAU);
                // Slower components move further (sway is mostly slow).
                let amplitude = rng.random_range(0.5..1.0) * (MIN_FREQUENCY_HZ / f).sqrt();
                (amplitude, f, phase)
            })
            .collect();
        Self { terms }
    }

    fn at(&self, t: f64) -> f64 {
        self.terms
            .iter()
            .map(|(a, f, p)| a * (std::f64::consts::TAU * f * t + p).sin())
            .sum()
    }
}

/// The head's pose in the lab over a recording.
#[derive(Clone, Debug)]
pub struct HeadMotion {
    /// Rotation axes (x, y, z of the head frame), each scaled to rad.
    rotation: [Axis; 3],
    /// Translation axes, each scaled to m.
    translation: [Axis; 3],
    /// The pivot, head frame, m.
    pivot: Vec3,
}

impl HeadMotion {
    /// Draws the motion over `[0, duration_s]`; `None` when the config
    /// leaves the head still.
    pub fn new(cfg: &HeadMotionConfig, duration_s: f64, rng: &mut impl Rng) -> Option<Self> {
        if !(cfg.rotation_rms_deg > 0.0 || cfg.translation_rms_m > 0.0) {
            return None;
        }
        let mut draw = || [0, 1, 2].map(|_| Axis::draw(cfg.max_frequency_hz, rng));
        let (mut rotation, mut translation) = (draw(), draw());
        let times: Vec<f64> = (0..RMS_SAMPLES)
            .map(|i| duration_s.max(1e-3) * i as f64 / (RMS_SAMPLES - 1) as f64)
            .collect();
        for (axes, rms) in [
            (&mut rotation, cfg.rotation_rms_deg.to_radians()),
            (&mut translation, cfg.translation_rms_m),
        ] {
            let mean_sq = times
                .iter()
                .map(|&t| axes.iter().map(|a| a.at(t).powi(2)).sum::<f64>())
                .sum::<f64>()
                / times.len() as f64;
            let scale = if mean_sq > 0.0 {
                rms / mean_sq.sqrt()
            } else {
                0.0
            };
            for a in axes.iter_mut() {
                for term in &mut a.terms {
                    term.0 *= scale;
                }
            }
        }
        Some(Self {
            rotation,
            translation,
            pivot: Vec3::new(0.0, 0.0, -cfg.pivot_below_head_center_m),
        })
    }

    /// The head's pose in the lab at `t` (s): a turn about the pivot, then
    /// the pivot's shift.
    pub fn lab_from_head(&self, t: f64) -> Se3 {
        let phi = Vec3::from_fn(|k, _| self.rotation[k].at(t));
        let shift = Vec3::from_fn(|k, _| self.translation[k].at(t));
        let turn = Se3::exp(&Vec6::new(0.0, 0.0, 0.0, phi.x, phi.y, phi.z));
        Se3::from_translation(self.pivot + shift) * turn * Se3::from_translation(-self.pivot)
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use rand::SeedableRng;

    fn config() -> HeadMotionConfig {
        HeadMotionConfig {
            rotation_rms_deg: 0.5,
            translation_rms_m: 1e-3,
            max_frequency_hz: 0.4,
            pivot_below_head_center_m: 0.12,
        }
    }

    #[test]
    fn still_by_default() {
        let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(1);
        assert!(HeadMotion::new(&HeadMotionConfig::default(), 10.0, &mut rng).is_none());
    }

    #[test]
    fn moves_by_the_configured_rms_smoothly() {
        let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(3);
        let m = HeadMotion::new(&config(), 10.0, &mut rng).unwrap();
        let n = 1001;
        let (mut rot_sq, mut shift_sq, mut max_step) = (0.0, 0.0, 0.0f64);
        let mut last = m.lab_from_head(0.0);
        for i in 0..n {
            let t = 10.0 * i as f64 / (n - 1) as f64;
            let p = m.lab_from_head(t);
            rot_sq += p.rotation_angle().powi(2);
            // The pivot's shift: where the pivot went.
            shift_sq += (p.transform_point(&m.pivot) - m.pivot).norm_squared();
            max_step = max_step.max((p.translation - last.translation).norm());
            last = p;
        }
        let rot_rms_deg = (rot_sq / n as f64).sqrt().to_degrees();
        let shift_rms_m = (shift_sq / n as f64).sqrt();
        assert!((rot_rms_deg - 0.5).abs() < 0.02, "{rot_rms_deg}");
        assert!((shift_rms_m - 1e-3).abs() < 5e-5, "{shift_rms_m}");
        // Smooth: at most about 0.1 mm per 10 ms step.
        assert!(max_step < 1e-4, "{max_step}");
        // Deterministic.
        let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(3);
        let again = HeadMotion::new(&config(), 10.0, &mut rng).unwrap();
        assert_eq!(again.lab_from_head(4.2), m.lab_from_head(4.2));
    }
}
