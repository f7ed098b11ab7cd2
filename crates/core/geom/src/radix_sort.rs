//! A stable LSD radix sort of `(key, index)` pairs on the low `bits` of
//! the keys: what voxel downsampling sorts (tens of thousands of pairs
//! per depth frame, keys of a few tens of bits), in a few linear passes
//! instead of a comparison sort.

/// Bits of one digit (2048 buckets: the counts stay in L1).
const DIGIT_BITS: u32 = 11;

/// Sorts `pairs` by key, keeping the given order among equal keys, when
/// every key is below `2^bits`; larger keys sort by their low `bits` only.
/// `bits` over 64 counts as 64.
pub(crate) fn radix_sort_pairs(pairs: &mut Vec<(u64, u32)>, bits: u32) {
    let bits = bits.min(64);
    let passes = bits.div_ceil(DIGIT_BITS);
    if pairs.len() < 2 || passes == 0 {
        return;
    }
    let mut scratch = vec![(0u64, 0u32); pairs.len()];
    let mask = (1u64 << DIGIT_BITS) - 1;
    for pass in 0..passes {
        let shift = pass * DIGIT_BITS;
        let digit = |k: u64| ((k >> shift) & mask) as usize;
        let mut starts = [0usize; 1 << DIGIT_BITS];
        for &(k, _) in pairs.iter() {
            starts[digit(k)] += 1;
        }
        // A pass whose digit is the same everywhere moves nothing.
        if starts.contains(&pairs.len()) {
            continue;
        }
        let mut sum = 0;
        for s in starts.iter_mut() {
            let n = *s;
            *s = sum;
            sum += n;
        }
        for &(k, i) in pairs.iter() {
            let slot = &mut starts[digit(k)];
            scratch[*slot] = (k, i);
            *slot += 1;
        }
        std::mem::swap(pairs, &mut scratch);
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::testing::lcg;

    /// The standard library's stable sort by key is the reference, on keys
    /// of 1 to 64 bits, with many equal keys and all equal.
    #[test]
    fn equals_a_stable_sort_by_key() {
        let mut next = lcg(3);
        for bits in [1u32, 5, 11, 12, 21, 22, 33, 40, 63, 64] {
            for (n, distinct) in [(0usize, 1u64), (1, 1), (2, 2), (1000, 7), (5000, u64::MAX)] {
                let pairs: Vec<(u64, u32)> = (0..n as u32)
                    .map(|i| {
                        let raw = (next() * 2f64.powi(53)) as u64
                            ^ ((next() * 2f64.powi(53)) as u64) << 11;
                        let k = if distinct == u64::MAX {
                            raw
                        } else {
                            raw % distinct
                        };
                        let k = if bits == 64 {
                            k
                        } else {
                            k & ((1u64 << bits) - 1)
                        };
                        (k, i)
                    })
                    .collect();
                let mut expected = pairs.clone();
                expected.sort_by_key(|&(k, _)| k);
                let mut ours = pairs;
                radix_sort_pairs(&mut ours, bits);
                assert_eq!(ours, expected, "{bits} bits, {n} pairs");
            }
        }
        // A constant key: nothing moves.
        let mut same: Vec<(u64, u32)> = (0..100).map(|i| (5, 99 - i)).collect();
        let before = same.clone();
        radix_sort_pairs(&mut same, 8);
        assert_eq!(same, before);
    }
}
