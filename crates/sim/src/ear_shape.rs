//! The parametric ear and head: shape parameters per subject and the
//! closed-form pieces the mesh is built from.
//!
//! Everything here is in the **ear frame** of a right ear: origin at the centre
//! of the pinna on the head skin, x anterior (towards the face), y superior,
//! z lateral (out of the head). The left ear is the mirror image (see
//! [`crate::head_mesh`]). The surface is the union of
//! * a head ellipsoid with a relief height field `z = h(x, y)` on its lateral
//!   side: pinna mound, concha and cymba bowls, antihelix and crus ridges,
//!   scapha groove, triangular fossa, tragus and antitragus, cheek;
//! * a swept tube along the helix rim that overhangs the scapha and the back
//!   of the pinna;
//! * an S-bent ear-canal tube with the eardrum cap.

use f2e_geom::Vec3;
use rand::Rng;
use rand_distr::StandardNormal;

/// The shape parameters of one ear and head (metres, radians).
#[derive(Clone, Debug, PartialEq, serde::Serialize, serde::Deserialize)]
pub struct EarShape {
    /// Pinna length along its long axis (adult 55–70 mm).
    pub pinna_height_m: f64,
    /// Pinna width (adult 30–38 mm).
    pub pinna_width_m: f64,
    /// How far the helix rim stands off the head (12–22 mm).
    pub protrusion_m: f64,
    /// Backward lean of the pinna's long axis, rad.
    pub pinna_tilt_rad: f64,
    /// Concha bowl width (anterior-posterior, 15–20 mm).
    pub concha_width_m: f64,
    /// Concha bowl height (superior-inferior).
    pub concha_height_m: f64,
    /// Concha depth below the surrounding rim (10–15 mm).
    pub concha_depth_m: f64,
    /// Cymba depth below the surrounding rim.
    pub cymba_depth_m: f64,
    /// Antihelix ridge height.
    pub antihelix_height_m: f64,
    /// Scapha groove depth.
    pub scapha_depth_m: f64,
    /// Helix rim tube radius.
    pub helix_radius_m: f64,
    /// Tragus height above the head skin.
    pub tragus_height_m: f64,
    /// Antitragus height above the head skin.
    pub antitragus_height_m: f64,
    /// Ear canal diameter past the entrance flare (7–9 mm).
    pub canal_diameter_m: f64,
    /// Modelled canal length (≥ 10 mm; the eardrum cap closes it).
    pub canal_length_m: f64,
    /// First canal bend: sideways offset at mid-length as a fraction of the length.
    pub canal_bend: f64,
    /// Head half-length (front-back), m.
    pub head_half_length_m: f64,
    /// Head half-height, m.
    pub head_half_height_m: f64,
    /// Head half-width (ear to ear), m.
    pub head_half_width_m: f64,
    /// Cheekbone bump height, m.
    pub cheek_height_m: f64,
}

impl EarShape {
    /// The adult mean ear.
    pub fn mean() -> Self {
        Self {
            pinna_height_m: 0.062,
            pinna_width_m: 0.034,
            protrusion_m: 0.017,
            pinna_tilt_rad: 0.25,
            concha_width_m: 0.0175,
            concha_height_m: 0.019,
            concha_depth_m: 0.0125,
            cymba_depth_m: 0.007,
            antihelix_height_m: 0.004,
            scapha_depth_m: 0.004,
            helix_radius_m: 0.0034,
            tragus_height_m: 0.008,
            antitragus_height_m: 0.009,
            canal_diameter_m: 0.008,
            canal_length_m: 0.016,
            canal_bend: 0.18,
            head_half_length_m: 0.095,
            head_half_height_m: 0.115,
            head_half_width_m: 0.075,
            cheek_height_m: 0.004,
        }
    }

    /// Scales every parameter by `exp(N(0, rel))`, independently, clamped to
    /// the adult ranges that matter (canal 7–9 mm, concha 15–20 mm wide,
    /// 10–15 mm deep).
    pub fn varied(&self, rel: f64, rng: &mut impl Rng) -> Self {
        let rel = if rel.is_finite() { rel.max(0.0) } else { 0.0 };
        let mut f = |v: f64| {
            let z: f64 = rng.sample(StandardNormal);
            v * (rel * z).exp()
        };
        let mut s = Self {
            pinna_height_m: f(self.pinna_height_m),
            pinna_width_m: f(self.pinna_width_m),
            protrusion_m: f(self.protrusion_m),
            pinna_tilt_rad: f(self.pinna_tilt_rad),
            concha_width_m: f(self.concha_width_m),
            concha_height_m: f(self.concha_height_m),
            concha_depth_m: f(self.concha_depth_m),
            cymba_depth_m: f(self.cymba_depth_m),
            antihelix_height_m: f(self.antihelix_height_m),
            scapha_depth_m: f(self.scapha_depth_m),
            helix_radius_m: f(self.helix_radius_m),
            tragus_height_m: f(self.tragus_height_m),
            antitragus_height_m: f(self.antitragus_height_m),
            canal_diameter_m: f(self.canal_diameter_m),
            canal_length_m: f(self.canal_length_m),
            canal_bend: f(self.canal_bend),
            head_half_length_m: f(self.head_half_length_m),
            head_half_height_m: f(self.head_half_height_m),
            head_half_width_m: f(self.head_half_width_m),
            cheek_height_m: f(self.cheek_height_m),
        };
        s.pinna_height_m = s.pinna_height_m.clamp(0.055, 0.070);
        s.pinna_width_m = s.pinna_width_m.clamp(0.030, 0.038);
        s.protrusion_m = s.protrusion_m.clamp(0.012, 0.022);
        s.concha_width_m = s.concha_width_m.clamp(0.015, 0.020);
        s.concha_height_m = s.concha_height_m.clamp(0.016, 0.022);
        s.concha_depth_m = s.concha_depth_m.clamp(0.010, 0.015);
        s.canal_diameter_m = s.canal_diameter_m.clamp(0.007, 0.009);
        s.canal_length_m = s.canal_length_m.max(0.012);
        s
    }
}

/// Hermite smoothstep from 0 at `e0` to 1 at `e1` (works for `e0 > e1` too).
pub(crate) fn smoothstep(e0: f64, e1: f64, x: f64) -> f64 {
    let t = ((x - e0) / (e1 - e0)).clamp(0.0, 1.0);
    t * t * (3.0 - 2.0 * t)
}

/// Raise `h` towards `top` with weight `w` where `top` is higher (a smooth max).
fn raise(h: f64, top: f64, w: f64) -> f64 {
    if top > h { h + (top - h) * w } else { h }
}

/// Distance from `p` to the segment `a`–`b` in 2D, and the segment parameter.
fn segment_distance_2d(p: (f64, f64), a: (f64, f64), b: (f64, f64)) -> (f64, f64) {
    let (dx, dy) = (b.0 - a.0, b.1 - a.1);
    let len2 = dx * dx + dy * dy;
    let t = if len2 > 0.0 {
        (((p.0 - a.0) * dx + (p.1 - a.1) * dy) / len2).clamp(0.0, 1.0)
    } else {
        0.0
    };
    let (qx, qy) = (a.0 + t * dx - p.0, a.1 + t * dy - p.1);
    ((qx * qx + qy * qy).sqrt(), t)
}

/// The closed-form ear: height field, helix and canal centrelines.
#[derive(Clone, Debug)]
pub struct EarGeometry {
    /// The parameters.
    pub shape: EarShape,
    /// Head ellipsoid centre in the ear frame.
    pub head_center: Vec3,
    /// Head ellipsoid semi-axes along ear x, y, z.
    pub head_axes: Vec3,
    concha_center: (f64, f64),
    /// Canal entrance centre in the ear frame.
    pub canal_entrance: Vec3,
}

/// Pinna local coordinates `(u, v)`: u across, v along the tilted long axis.
fn pinna_uv(shape: &EarShape, x: f64, y: f64) -> (f64, f64) {
    let (s, c) = shape.pinna_tilt_rad.sin_cos();
    (x * c + y * s, -x * s + y * c)
}

fn pinna_xy(shape: &EarShape, u: f64, v: f64) -> (f64, f64) {
    let (s, c) = shape.pinna_tilt_rad.sin_cos();
    (u * c - v * s, u * s + v * c)
}

impl EarGeometry {
    /// Builds the closed-form geometry of `shape`.
    pub fn new(shape: &EarShape) -> Self {
        let axes = Vec3::new(
            shape.head_half_length_m,
            shape.head_half_height_m,
            shape.head_half_width_m,
        );
        // The ear sits a little behind and above the head centre; put the
        // centre so that the skin at the ear origin is at z = 0.
        let (cx, cy) = (0.012, 0.012);
        let inside = 1.0 - (cx / axes.x).powi(2) - (cy / axes.y).powi(2);
        let head_center = Vec3::new(cx, cy, -axes.z * inside.max(0.1).sqrt());
        let a = shape.pinna_width_m / 2.0;
        let b = shape.pinna_height_m / 2.0;
        let concha_center = (0.12 * a, -0.14 * b);
        let mut g = Self {
            shape: shape.clone(),
            head_center,
            head_axes: axes,
            concha_center,
            canal_entrance: Vec3::zeros(),
        };
        let (cu, cv) = concha_center;
        let (eu, ev) = (
            cu + 0.5 * shape.concha_width_m / 2.0,
            cv - 0.12 * shape.concha_height_m / 2.0,
        );
        let (ex, ey) = pinna_xy(shape, eu, ev);
        g.canal_entrance = Vec3::new(ex, ey, g.skin_z(ex, ey));
        g
    }

    /// z of the head ellipsoid's lateral side at `(x, y)` (ear frame), or
    /// `None` outside its silhouette.
    pub fn ellipsoid_z(&self, x: f64, y: f64) -> Option<f64> {
        let c = &self.head_center;
        let a = &self.head_axes;
        let r = 1.0 - ((x - c.x) / a.x).powi(2) - ((y - c.y) / a.y).powi(2);
        (r >= 0.0).then(|| c.z + a.z * r.sqrt())
    }

    /// The skin surface height (ellipsoid plus relief) at `(x, y)`.
    pub fn skin_z(&self, x: f64, y: f64) -> f64 {
        self.ellipsoid_z(x, y).unwrap_or(self.head_center.z) + self.relief(x, y)
    }

    /// The relief height field `h(x, y)` added along +z to the ellipsoid.
    pub fn relief(&self, x: f64, y: f64) -> f64 {
        let sh = &self.shape;
        // Cheekbone in front of the ear and the mastoid behind it.
        let mut h = sh.cheek_height_m
            * (-(((x - 0.05) / 0.016).powi(2) + ((y + 0.004) / 0.012).powi(2))).exp()
            + 0.002 * (-(((x + 0.03) / 0.012).powi(2) + ((y + 0.022) / 0.014).powi(2))).exp();
        let (u, v) = pinna_uv(sh, x, y);
        let a = sh.pinna_width_m / 2.0;
        let b = sh.pinna_height_m / 2.0;
        let a_eff = a * (1.0 + 0.12 * (v / b).clamp(-1.0, 1.0));
        let s = ((u / a_eff).powi(2) + (v / b).powi(2)).sqrt();
        if s > 1.3 {
            return h;
        }
        // Pinna mound: higher at the back, lower at the lobule.
        let p = sh.protrusion_m;
        let back = (0.72 - 0.28 * (u / a)).clamp(0.45, 1.0);
        let lobule = 1.0 - 0.35 * smoothstep(-0.35 * b, -0.75 * b, v);
        let mound_level = p * back * lobule;
        let mound = mound_level * (1.0 - smoothstep(0.9, 1.07, s));
        h += mound;
        // Scapha groove just inside the helix rim (back and top).
        let alpha = v.atan2(u);
        let along_rim = smoothstep(0.6, 1.3, alpha.rem_euclid(std::f64::consts::TAU))
            * smoothstep(4.5, 3.9, alpha.rem_euclid(std::f64::consts::TAU));
        h -= sh.scapha_depth_m * along_rim * (-((s - 0.8) / 0.07).powi(2)).exp();
        let (cu, cv) = self.concha_center;
        let rx = sh.concha_width_m / 2.0;
        let ry = sh.concha_height_m / 2.0;
        // Antihelix: a ridge on an arc around the back of the concha, with its
        // superior crus running forward over the cymba.
        let arc_q = 1.32;
        let (du, dv) = ((u - cu) / rx, (v - cv) / ry);
        let q = (du * du + dv * dv).sqrt();
        let theta = dv.atan2(du).rem_euclid(std::f64::consts::TAU);
        let on_arc = smoothstep(1.6, 2.0, theta) * smoothstep(4.75, 4.35, theta);
        let ridge_w = 0.0028 / rx.min(ry);
        let ridge_top = mound_level + sh.antihelix_height_m * 0.5;
        h = raise(
            h,
            ridge_top,
            on_arc * (-((q - arc_q) / ridge_w).powi(2)).exp(),
        );
        let crus_a = (cu - 0.9 * rx, cv + 1.25 * ry);
        let crus_b = (cu + 1.3 * rx, cv + 2.05 * ry);
        let (d_crus, _) = segment_distance_2d((u, v), crus_a, crus_b);
        h = raise(h, mound_level, (-(d_crus / 0.0025).powi(2)).exp());
        // Triangular fossa: a shallow dip above the superior crus.
        h -= 0.0025
            * (-(((u - (cu + 0.4 * rx)) / 0.004).powi(2)
                + ((v - (cv + 2.35 * ry)) / 0.003).powi(2)))
            .exp();
        // Concha bowl (deep), its floor near the head skin.
        let floor = mound_level.min(p) - sh.concha_depth_m;
        let bowl = floor + 0.3 * sh.concha_depth_m * q * q;
        let w_concha = 1.0 - smoothstep(0.7, 1.08, q);
        h = h + (bowl.min(h) - h) * w_concha;
        // Cymba above the crus of the helix.
        let (ku, kv) = (cu - 0.1 * rx, cv + 1.3 * ry);
        let kq = (((u - ku) / (0.75 * rx)).powi(2) + ((v - kv) / (0.38 * ry)).powi(2)).sqrt();
        let cymba = mound_level - sh.cymba_depth_m + 0.3 * sh.cymba_depth_m * kq * kq;
        let w_cymba = 1.0 - smoothstep(0.6, 1.05, kq);
        h = h + (cymba.min(h) - h) * w_cymba;
        // Crus of the helix between concha and cymba, from the front.
        let (d_ch, t_ch) = segment_distance_2d(
            (u, v),
            (cu + 1.2 * rx, cv + 0.98 * ry),
            (cu - 0.3 * rx, cv + 0.92 * ry),
        );
        let crus_top = mound_level * (0.55 + 0.2 * t_ch) - 0.001;
        h = raise(h, crus_top, (-(d_ch / 0.0022).powi(2)).exp());
        // Tragus: a flap in front of the canal entrance.
        let (tu, tv) = (cu + rx + 0.0022, cv - 0.15 * ry);
        let wt = (-(((u - tu) / 0.0028).powi(2) + ((v - tv) / 0.0045).powi(2))).exp();
        h = raise(h, sh.tragus_height_m, wt);
        // Antitragus at the lower back of the concha, above the lobule.
        let (au, av) = (cu - 0.55 * rx, cv - 1.05 * ry);
        let wa = (-(((u - au) / 0.0042).powi(2) + ((v - av) / 0.0028).powi(2))).exp();
        h = raise(h, sh.antitragus_height_m, wa);
        h
    }

    /// The normalised pinna outline coordinate at `(x, y)`: 1 on the outline.
    pub fn pinna_outline_s(&self, x: f64, y: f64) -> f64 {
        let sh = &self.shape;
        let (u, v) = pinna_uv(sh, x, y);
        let a = sh.pinna_width_m / 2.0;
        let b = sh.pinna_height_m / 2.0;
        let a_eff = a * (1.0 + 0.12 * (v / b).clamp(-1.0, 1.0));
        ((u / a_eff).powi(2) + (v / b).powi(2)).sqrt()
    }

    /// The helix rim centreline: points `(centre, radius)` from the front
    /// (above the crus) over the top and down the back to the lobule.
    pub fn helix_centerline(&self, samples: usize) -> Vec<(Vec3, f64)> {
        let sh = &self.shape;
        let a = sh.pinna_width_m / 2.0;
        let b = sh.pinna_height_m / 2.0;
        let (alpha0, alpha1) = (0.55_f64, 4.45_f64);
        let n = samples.max(8);
        (0..n)
            .map(|i| {
                let alpha = alpha0 + (alpha1 - alpha0) * i as f64 / (n - 1) as f64;
                let f = smoothstep(alpha0, alpha0 + 0.45, alpha)
                    * smoothstep(alpha1, alpha1 - 0.6, alpha);
                let r = sh.helix_radius_m * (0.4 + 0.6 * f);
                let (sa, ca) = alpha.sin_cos();
                let v = b * 0.93 * sa;
                let a_eff = a * (1.0 + 0.12 * (v / b).clamp(-1.0, 1.0));
                let u = a_eff * 0.93 * ca;
                let (x, y) = pinna_xy(sh, u, v);
                let base = self.ellipsoid_z(x, y).unwrap_or(0.0);
                let back = (0.72 - 0.28 * (u / a)).clamp(0.45, 1.0);
                let lobule = 1.0 - 0.35 * smoothstep(-0.35 * b, -0.75 * b, v);
                let level = sh.protrusion_m * back * lobule;
                let z = base + level + r * (-0.9 + 1.15 * f);
                (Vec3::new(x, y, z), r)
            })
            .collect()
    }

    /// The canal centreline from a little outside the entrance (`t < 0`) to the
    /// eardrum: points `(centre, radius, t)`, t = depth along the canal, m.
    pub fn canal_centerline(&self, samples: usize) -> Vec<(Vec3, f64, f64)> {
        let sh = &self.shape;
        let len = sh.canal_length_m;
        let pre = 0.004;
        let n = samples.max(8);
        let r0 = sh.canal_diameter_m / 2.0;
        (0..n)
            .map(|i| {
                let t = -pre + (len + pre) * i as f64 / (n - 1) as f64;
                (
                    self.canal_point(t),
                    r0 * (1.0 + 0.3 * (-t.max(0.0) / 0.003).exp()),
                    t,
                )
            })
            .collect()
    }

    /// The canal centreline at depth `t` (m): inwards (−z), first forwards
    /// and up, then back (an S bend).
    pub fn canal_point(&self, t: f64) -> Vec3 {
        let sh = &self.shape;
        let len = sh.canal_length_m;
        let s = t / len;
        let forward = sh.canal_bend * len * (std::f64::consts::PI * s).sin() + 0.25 * t;
        let up = 0.05 * len * (std::f64::consts::PI * s).sin();
        self.canal_entrance + Vec3::new(forward, up, -t)
    }

    /// The canal axis (unit, pointing into the head): from the entrance to
    /// the centreline point 8 mm deep.
    pub fn canal_axis(&self) -> Vec3 {
        (self.canal_point(0.008_f64.min(self.shape.canal_length_m)) - self.canal_entrance)
            .normalize()
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use rand::SeedableRng;

    #[test]
    fn concha_is_a_deep_bowl_and_pinna_stands_out() {
        let g = EarGeometry::new(&EarShape::mean());
        let sh = &g.shape;
        let (cu, cv) = g.concha_center;
        let (x, y) = pinna_xy(sh, cu, cv);
        let floor = g.relief(x, y);
        // Back of the pinna mound well above the concha floor.
        let (bx, by) = pinna_xy(sh, -0.6 * sh.pinna_width_m / 2.0, 0.0);
        let rim = g.relief(bx, by);
        assert!(
            rim - floor > 0.010 && rim - floor < 0.022,
            "rim {rim} floor {floor}"
        );
        // Far away: no relief beyond the cheek.
        assert!(g.relief(-0.06, 0.05).abs() < 1e-4);
        assert!(g.canal_axis().z < -0.7);
    }

    #[test]
    fn varied_shapes_stay_in_adult_ranges() {
        let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(3);
        for _ in 0..50 {
            let s = EarShape::mean().varied(0.2, &mut rng);
            assert!((0.007..=0.009).contains(&s.canal_diameter_m));
            assert!((0.015..=0.020).contains(&s.concha_width_m));
            assert!((0.010..=0.015).contains(&s.concha_depth_m));
        }
    }
}
