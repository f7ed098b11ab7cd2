//! One subject: the shape parameters drawn from the seed, the left/right
//! differences, the skin tone, and the scene built from them.

use crate::config::SimConfig;
use crate::ear_shape::EarShape;
use crate::scene::Scene;
use f2e_io::Side;
use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;

/// A stable 64-bit seed from a label (FNV-1a).
pub fn label_seed(label: &str) -> u64 {
    let mut h: u64 = 0xcbf2_9ce4_8422_2325;
    for b in label.bytes() {
        h ^= b as u64;
        h = h.wrapping_mul(0x0000_0100_0000_01b3);
    }
    h
}

/// Derives an independent seed for a named purpose.
pub fn derive_seed(seed: u64, purpose: &str, index: u64) -> u64 {
    label_seed(purpose)
        ^ seed.wrapping_mul(0x9E37_79B9_7F4A_7C15)
        ^ index.wrapping_mul(0xC2B2_AE3D_27D4_EB4F)
}

/// The subject's seed: `subject_seed`, or one derived from the label.
pub fn subject_seed(cfg: &SimConfig) -> u64 {
    cfg.subject_seed.unwrap_or_else(|| label_seed(&cfg.subject))
}

/// The shape of the configured ear: the subject's shape, then the side's small differences.
pub fn ear_shape(cfg: &SimConfig) -> EarShape {
    let mut rng = ChaCha8Rng::seed_from_u64(derive_seed(subject_seed(cfg), "shape", 0));
    let subject = EarShape::mean().varied(cfg.shape.subject_variation, &mut rng);
    let side_index = match cfg.side {
        Side::Left => 1,
        Side::Right => 2,
    };
    let mut side_rng =
        ChaCha8Rng::seed_from_u64(derive_seed(subject_seed(cfg), "side", side_index));
    subject.varied(cfg.shape.left_right_variation, &mut side_rng)
}

/// The subject's skin tone (linear RGB), from light to dark.
pub fn skin_tone(cfg: &SimConfig) -> [f64; 3] {
    let mut rng = ChaCha8Rng::seed_from_u64(derive_seed(subject_seed(cfg), "skin", 0));
    let t: f64 = rng.random();
    let light = [0.62, 0.42, 0.33];
    let dark = [0.16, 0.09, 0.06];
    [0, 1, 2].map(|k| light[k] + (dark[k] - light[k]) * t * t)
}

/// Builds the scene of the configured subject, side and card.
pub fn build_scene(cfg: &SimConfig) -> Scene {
    Scene::build(
        &ear_shape(cfg),
        cfg.side,
        cfg.feature_card,
        cfg.shape.ear_edge_m,
        cfg.shape.head_edge_m,
        skin_tone(cfg),
    )
}
