//! Repairing wrong signs in a sampled signed-distance grid.
//!
//! The sign of a distance to an open, possibly messy mesh (a soup of trimmed
//! pieces, overlapping or gapped at the seams) comes from the closest
//! feature's pseudonormal, and near such defects it can point the wrong way
//! over a small pocket of samples. Distances are exact, so signs can be
//! checked: two 6-adjacent samples `h` apart on opposite sides of the surface
//! have `|d₁| + |d₂| ≤ h` (the segment crosses the surface). Hence all samples
//! with `|d| > far_m ≥ h/2` that are connected through such samples lie on
//! one side, unless the mesh has a hole wider than `2 far_m` that joins the
//! two sides. So within each such component a small minority (at most
//! [`MAX_MINORITY`]) is outvoted, and a component split more evenly (joined
//! through a hole) keeps every sample's own sign. Samples within `far_m` of
//! the surface keep their own sign. The same argument gives the side of
//! samples too far from the surface to have been measured (`+∞`, "beyond the
//! band"): their component's, when it has a clear majority.

/// A component's minority sign is flipped when it is at most this fraction.
pub const MAX_MINORITY: f64 = 0.1;

/// What [`repair_signs`] did.
#[derive(Clone, Debug, Default, PartialEq)]
pub struct SignRepairReport {
    /// Finite samples whose sign was flipped.
    pub flipped: usize,
    /// `+∞` samples left unresolved (their component had no clear majority):
    /// the caller must measure their side.
    pub unresolved: Vec<usize>,
}

/// Makes the sign constant over each 6-connected component of the samples
/// with `|d| > far_m` when its finite samples have a clear majority (see the
/// module docs); `+∞` samples (side unknown) join their component and become
/// `±band_m` (positive when the component has no finite sample). NaN samples
/// are skipped and do not connect. `values[x + nx * (y + ny * z)]`.
pub fn repair_signs(
    values: &mut [f32],
    dims: [usize; 3],
    far_m: f64,
    band_m: f64,
) -> SignRepairReport {
    let [nx, ny, nz] = dims;
    debug_assert_eq!(values.len(), nx * ny * nz);
    let far_m = far_m as f32;
    let far = |v: f32| !v.is_nan() && v.abs() > far_m;
    let mut label = vec![false; values.len()];
    let mut report = SignRepairReport::default();
    let mut members = Vec::new();
    let mut stack = Vec::new();
    for start in 0..values.len() {
        if label[start] || !far(values[start]) {
            continue;
        }
        label[start] = true;
        members.clear();
        stack.push(start);
        let (mut negative, mut positive) = (0usize, 0usize);
        while let Some(i) = stack.pop() {
            members.push(i);
            if values[i].is_finite() {
                if values[i] < 0.0 {
                    negative += 1;
                } else {
                    positive += 1;
                }
            }
            for j in crate::sdf_grid::face_neighbours(i, nx, ny, nz)
                .into_iter()
                .flatten()
            {
                if !label[j] && far(values[j]) {
                    label[j] = true;
                    stack.push(j);
                }
            }
        }
        let finite = negative + positive;
        let minority = negative.min(positive);
        let clear = minority as f64 <= MAX_MINORITY * finite as f64;
        let majority_negative = negative > positive;
        let fill = band_m as f32;
        for &i in &members {
            if values[i].is_infinite() {
                if clear {
                    values[i] = if majority_negative { -fill } else { fill };
                } else {
                    report.unresolved.push(i);
                }
            } else if clear && (values[i] < 0.0) != majority_negative {
                values[i] = -values[i];
                report.flipped += 1;
            }
        }
    }
    report
}

#[cfg(test)]
mod tests {
    use super::*;

    /// A plane z = 2.5 voxels through a 8³ grid, with a pocket of wrong signs
    /// deep on each side and a wrong sign right at the surface.
    #[test]
    fn pockets_of_wrong_sign_are_outvoted() {
        let n = 8;
        let h = 1.0;
        let mut v: Vec<f32> = (0..n * n * n)
            .map(|i| ((i / (n * n)) as f32 - 2.5) * h as f32)
            .collect();
        let truth = v.clone();
        let at = |x: usize, y: usize, z: usize| x + n * (y + n * z);
        for &(x, y, z) in &[(3, 3, 6), (3, 4, 6), (4, 3, 6), (5, 5, 0)] {
            v[at(x, y, z)] = -v[at(x, y, z)];
        }
        // At the surface (|d| = 0.5 h, not "far"): left alone.
        let near = at(1, 1, 2);
        v[near] = 0.4;
        // Two samples beyond the band, one deep on each side.
        v[at(0, 0, 7)] = f32::INFINITY;
        v[at(7, 7, 0)] = f32::INFINITY;
        let report = repair_signs(&mut v, [n, n, n], 0.5 * h, 9.0);
        assert!(report.unresolved.is_empty());
        let flipped = report.flipped;
        assert_eq!(v[at(0, 0, 7)], 9.0);
        assert_eq!(v[at(7, 7, 0)], -9.0);
        v[at(0, 0, 7)] = truth[at(0, 0, 7)];
        v[at(7, 7, 0)] = truth[at(7, 7, 0)];
        assert_eq!(flipped, 4);
        for i in 0..v.len() {
            if i != near {
                assert_eq!(v[i], truth[i], "sample {i}");
            }
        }
        assert_eq!(v[near], 0.4);
    }

    #[test]
    fn nan_samples_are_skipped() {
        let mut v = vec![f32::NAN, 2.0, -2.0, f32::NAN];
        assert_eq!(repair_signs(&mut v, [4, 1, 1], 0.5, 5.0).flipped, 0);
        assert!(v[0].is_nan() && v[1] == 2.0 && v[2] == -2.0);
    }
}

#[cfg(test)]
mod hole_tests {
    use super::*;

    /// Two half-spaces joined through a hole (a component split 50/50):
    /// nothing is flipped and the unknown samples are handed back.
    #[test]
    fn an_even_split_is_left_alone() {
        let mut v = vec![3.0, 3.0, f32::INFINITY, -3.0, -3.0];
        let report = repair_signs(&mut v, [5, 1, 1], 0.5, 9.0);
        assert_eq!(report.flipped, 0);
        assert_eq!(report.unresolved, vec![2]);
        assert_eq!(v, vec![3.0, 3.0, f32::INFINITY, -3.0, -3.0]);
    }
}
