//! `x.floor() as i64` without a call: the voxel key of every point of every
//! frame (downsampling, the TSDF's blocks) goes through it. On baseline
//! x86-64 (no SSE4.1 rounding instruction) `f64::floor` is a library call,
//! a tenth of voxel downsampling's time.

/// `x.floor() as i64` for every `x`, the same saturating conversion
/// included (NaN → 0, beyond the range → `i64::MIN` / `i64::MAX`): the
/// conversion truncates towards zero, so a negative non-integer is one
/// above its floor.
#[inline]
pub fn floor_to_i64(x: f64) -> i64 {
    let t = x as i64;
    // Exact: |t| < 2^53 unless x is already an integer (then t == x), and
    // at the saturated ends the comparison cannot push t past the range.
    t.saturating_sub(i64::from((t as f64) > x))
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::testing::lcg;

    #[test]
    fn agrees_with_floor_then_cast_everywhere() {
        let special = [
            0.0,
            -0.0,
            0.5,
            -0.5,
            1.0,
            -1.0,
            -1e-300,
            f64::MIN_POSITIVE,
            -f64::MIN_POSITIVE,
            4503599627370495.5,
            -4503599627370495.5,
            9007199254740993.0,
            9.223372036854775e18,
            -9.223372036854775e18,
            9.223372036854776e18,
            -9.223372036854776e18,
            -9.223372036854778e18,
            f64::MAX,
            f64::MIN,
            f64::INFINITY,
            f64::NEG_INFINITY,
            f64::NAN,
        ];
        for x in special {
            assert_eq!(floor_to_i64(x), x.floor() as i64, "{x:e}");
        }
        // Coordinates over voxel edges (the use), and arbitrary bit patterns.
        let mut next = lcg(3);
        for k in 0..200_000u64 {
            let x = (next() - 0.5) * 2.0 / 1e-3;
            assert_eq!(floor_to_i64(x), x.floor() as i64, "{x:e}");
            let bits = f64::from_bits(k.wrapping_mul(0x9E37_79B9_7F4A_7C15) ^ (k << 7));
            assert_eq!(floor_to_i64(bits), bits.floor() as i64, "{bits:e}");
        }
    }
}
