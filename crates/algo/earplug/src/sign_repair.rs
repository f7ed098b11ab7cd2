//! Repairing wrong signs in a sampled signed-distance grid.
//!
//! The sign of a distance to an open, possibly messy mesh (a soup of trimmed
//! pieces, overlapping or gapped at the seams) comes from the closest
//! feature's pseudonormal, and near such defects it can point the wrong way
//! over a small pocket of samples. Distances are exact, so signs can be
//! checked: two 6-adjacent samples `h` apart on opposite sides of the surface
//! have `|d₁| + |d₂| ≤ h` (the segment crosses the surface). Hence all samples
//! with `|d| > h/2` that are connected through such samples lie on one side:
//! within each such component the majority sign wins. Samples within `h/2`
//! of the surface keep their own sign. The same argument gives the side of
//! samples too far from the surface to have been measured (`+∞`, "beyond
//! the band"): their component's.

/// Makes the sign constant over each 6-connected component of the samples
/// with `|d| > voxel/2`, taking the component's majority over its finite
/// samples; `+∞` samples (side unknown) join their component and become
/// `±band_m`, positive when their component has no finite sample. NaN
/// samples are skipped and do not connect. `values[x + nx * (y + ny * z)]`.
/// Returns how many finite samples changed sign.
pub fn repair_signs(values: &mut [f32], dims: [usize; 3], voxel_size_m: f64, band_m: f64) -> usize {
    let [nx, ny, nz] = dims;
    debug_assert_eq!(values.len(), nx * ny * nz);
    let half = (0.5 * voxel_size_m) as f32;
    let far = |v: f32| !v.is_nan() && v.abs() > half;
    let mut label = vec![u32::MAX; values.len()];
    let mut flipped = 0;
    let mut members = Vec::new();
    let mut stack = Vec::new();
    for start in 0..values.len() {
        if label[start] != u32::MAX || !far(values[start]) {
            continue;
        }
        label[start] = start as u32;
        members.clear();
        stack.push(start);
        let mut balance: i64 = 0;
        while let Some(i) = stack.pop() {
            members.push(i);
            if values[i].is_finite() {
                balance += if values[i] < 0.0 { -1 } else { 1 };
            }
            let (x, y, z) = (i % nx, (i / nx) % ny, i / (nx * ny));
            let neighbours = [
                (x > 0).then(|| i - 1),
                (x + 1 < nx).then(|| i + 1),
                (y > 0).then(|| i - nx),
                (y + 1 < ny).then(|| i + nx),
                (z > 0).then(|| i - nx * ny),
                (z + 1 < nz).then(|| i + nx * ny),
            ];
            for j in neighbours.into_iter().flatten() {
                if label[j] == u32::MAX && far(values[j]) {
                    label[j] = start as u32;
                    stack.push(j);
                }
            }
        }
        let negative = balance < 0;
        let fill = band_m as f32;
        for &i in &members {
            if values[i].is_infinite() {
                values[i] = if negative { -fill } else { fill };
            } else if balance != 0 && (values[i] < 0.0) != negative {
                // Ties keep every finite sample's own sign.
                values[i] = -values[i];
                flipped += 1;
            }
        }
    }
    flipped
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
        let flipped = repair_signs(&mut v, [n, n, n], h, 9.0);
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
        assert_eq!(repair_signs(&mut v, [4, 1, 1], 1.0, 5.0), 0);
        assert!(v[0].is_nan() && v[1] == 2.0 && v[2] == -2.0);
    }
}
