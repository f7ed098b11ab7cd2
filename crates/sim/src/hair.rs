//! Hair over the scalp above and behind the ear, as a depth camera sees it.
//!
//! **UNVERIFIED model**, off by default: nobody has measured TrueDepth on
//! hair for this project. What is known: hair is one of the
//! low-reflectivity materials TrueDepth leaves holes in (WWDC18, in
//! `domain-facts.md` §1); what it does return lies in front of the scalp by
//! the hair's thickness, and fine, partly transparent strands scatter the
//! dot pattern (the thickness, the scatter and the dropout rate here are
//! guesses). So, in a region bounded by a hairline
//! (above the top of the pinna, behind its back, in the ear frame: x
//! forward, y up, z out of the head), a pixel drops out with
//! [`HairConfig::dropout_probability`]; otherwise its depth is the hair's
//! outer surface, [`HairConfig::standoff_m`] off the scalp along its
//! normal with a smooth static variation (the same in every frame: hair is
//! a rigid layer while the head is still), plus white noise of
//! [`HairConfig::noise_m`] per pixel and frame. It exists to measure what
//! the trajectory's wide clouds (a 110 mm ball around the ear) do when much
//! of that ball is hair.

use f2e_geom::Vec3;

/// Settings of the hair layer (`[noise.hair]`).
#[derive(Clone, Debug, PartialEq, serde::Serialize, serde::Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct HairConfig {
    /// Simulate hair at all.
    pub enabled: bool,
    /// Hair covers the head above this height in the ear frame, m (the top
    /// of an adult pinna is 25-35 mm above its centre; the hairline a
    /// centimetre or two above it).
    pub hairline_above_m: f64,
    /// ... and behind this distance back from the ear's centre, above
    /// [`HairConfig::behind_from_height_m`], m.
    pub hairline_behind_m: f64,
    /// The hair behind the ear starts at this height, m (the nape's
    /// hairline is lower; the skin behind the lobule is bare).
    pub behind_from_height_m: f64,
    /// Mean thickness of the hair layer off the scalp, m.
    pub standoff_m: f64,
    /// Amplitude of its smooth variation, m.
    pub standoff_variation_m: f64,
    /// Wavelength of that variation, m.
    pub variation_wavelength_m: f64,
    /// White depth noise of a hair return, per pixel and frame, m.
    pub noise_m: f64,
    /// Probability that a hair pixel returns no depth.
    pub dropout_probability: f64,
    /// Phase seed of the static variation.
    pub seed: u64,
}

impl Default for HairConfig {
    fn default() -> Self {
        Self {
            enabled: false,
            hairline_above_m: 0.045,
            hairline_behind_m: 0.035,
            behind_from_height_m: -0.015,
            standoff_m: 0.006,
            standoff_variation_m: 0.003,
            variation_wavelength_m: 0.02,
            noise_m: 0.002,
            dropout_probability: 0.5,
            seed: 0,
        }
    }
}

impl HairConfig {
    /// Checks the ranges; the message names the fields.
    pub fn validate(&self) -> Result<(), String> {
        let finite = [
            self.hairline_above_m,
            self.hairline_behind_m,
            self.behind_from_height_m,
        ]
        .iter()
        .all(|v| v.is_finite());
        let in_range = |v: f64, lo: f64, hi: f64| v.is_finite() && (lo..=hi).contains(&v);
        if finite
            && in_range(self.standoff_m, 0.0, 0.05)
            && in_range(self.standoff_variation_m, 0.0, self.standoff_m.max(0.0))
            && in_range(self.variation_wavelength_m, 1e-3, 1.0)
            && in_range(self.noise_m, 0.0, 0.05)
            && in_range(self.dropout_probability, 0.0, 1.0)
        {
            Ok(())
        } else {
            Err("noise.hair: hairlines finite, standoff_m in [0, 0.05], \
                 standoff_variation_m in [0, standoff_m], variation_wavelength_m in \
                 [0.001, 1], noise_m in [0, 0.05], dropout_probability in [0, 1]"
                .into())
        }
    }

    /// The hair's thickness at the scalp point `p_in_ear` (ear frame, m),
    /// or `None` where there is no hair.
    pub fn standoff_at(&self, p_in_ear: &Vec3) -> Option<f64> {
        let covered = p_in_ear.y > self.hairline_above_m
            || (p_in_ear.x < -self.hairline_behind_m && p_in_ear.y > self.behind_from_height_m);
        if !(self.enabled && covered) {
            return None;
        }
        let k = std::f64::consts::TAU / self.variation_wavelength_m;
        let phase = |i: u64| {
            // SplitMix64 of (seed, i): a phase in [0, 2π).
            let mut z = self
                .seed
                .wrapping_add(i.wrapping_mul(0x9E37_79B9_7F4A_7C15))
                .wrapping_add(0x9E37_79B9_7F4A_7C15);
            z = (z ^ (z >> 30)).wrapping_mul(0xBF58_476D_1CE4_E5B9);
            z = (z ^ (z >> 27)).wrapping_mul(0x94D0_49BB_1331_11EB);
            z ^= z >> 31;
            (z >> 11) as f64 / (1u64 << 53) as f64 * std::f64::consts::TAU
        };
        let wave = ((k * p_in_ear.x + phase(0)).sin()
            + (k * p_in_ear.y + phase(1)).sin()
            + (k * p_in_ear.z + phase(2)).sin())
            / 3.0;
        Some((self.standoff_m + self.standoff_variation_m * wave).max(0.0))
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn hair_lies_above_and_behind_the_ear_only_when_enabled() {
        let on = HairConfig {
            enabled: true,
            ..HairConfig::default()
        };
        let above = Vec3::new(0.0, 0.06, 0.0);
        let behind = Vec3::new(-0.05, 0.0, 0.0);
        let pinna = Vec3::new(0.0, 0.0, 0.01);
        let lobule_back = Vec3::new(-0.05, -0.03, 0.0);
        let face = Vec3::new(0.06, 0.0, 0.0);
        for p in [above, behind] {
            let s = on.standoff_at(&p).unwrap();
            assert!((0.003..=0.009).contains(&s), "{s}");
            assert_eq!(HairConfig::default().standoff_at(&p), None);
        }
        for p in [pinna, lobule_back, face] {
            assert_eq!(on.standoff_at(&p), None);
        }
    }

    #[test]
    fn the_layer_is_static_smooth_and_varies() {
        let on = HairConfig {
            enabled: true,
            ..HairConfig::default()
        };
        let p = Vec3::new(-0.01, 0.07, 0.02);
        assert_eq!(on.standoff_at(&p), on.standoff_at(&p));
        // 0.1 mm along the scalp moves it by at most k * amplitude * 0.1 mm.
        let q = p + Vec3::new(1e-4, 0.0, 0.0);
        let slope_bound = std::f64::consts::TAU / 0.02 * 0.003 * 1e-4 * 3.0;
        let (a, b) = (on.standoff_at(&p).unwrap(), on.standoff_at(&q).unwrap());
        assert!((a - b).abs() <= slope_bound, "{a} {b}");
        let values: Vec<f64> = (0..50)
            .map(|i| {
                on.standoff_at(&Vec3::new(0.0, 0.05 + i as f64 * 1e-3, 0.0))
                    .unwrap()
            })
            .collect();
        let (lo, hi) = values
            .iter()
            .fold((f64::MAX, f64::MIN), |(l, h), &v| (l.min(v), h.max(v)));
        assert!(hi - lo > 1e-3, "{lo} {hi}");
        assert!(
            HairConfig {
                noise_m: -1.0,
                ..on.clone()
            }
            .validate()
            .is_err()
        );
        assert!(on.validate().is_ok());
    }
}
