//! A fast hasher for the edge maps (`(u32, u32)` vertex-index keys) of the
//! BVH's pseudonormals and boundary flags and of the orientation repair.
//!
//! The std hasher (SipHash) resists adversarial keys, which mesh indices are
//! not, and was most of the cost of building a BVH over a large ear model.
//! Nothing depends on the maps' iteration order, so results do not change.

use std::collections::HashMap;
use std::hash::{BuildHasherDefault, Hasher};

/// A `HashMap` keyed by vertex-index pairs with [`EdgeHasher`].
pub(crate) type EdgeMap<V> = HashMap<(u32, u32), V, BuildHasherDefault<EdgeHasher>>;

/// An empty [`EdgeMap`] with room for `n` edges.
pub(crate) fn edge_map<V>(n: usize) -> EdgeMap<V> {
    HashMap::with_capacity_and_hasher(n, BuildHasherDefault::default())
}

/// Multiply-rotate hashing of integer words (the rustc "Fx" scheme).
#[derive(Clone, Copy, Debug, Default)]
pub(crate) struct EdgeHasher {
    hash: u64,
}

const SEED: u64 = 0x51_7c_c1_b7_27_22_0a_95;

impl EdgeHasher {
    fn add(&mut self, word: u64) {
        self.hash = (self.hash.rotate_left(5) ^ word).wrapping_mul(SEED);
    }
}

impl Hasher for EdgeHasher {
    fn write(&mut self, bytes: &[u8]) {
        for chunk in bytes.chunks(8) {
            let mut word = [0u8; 8];
            word[..chunk.len()].copy_from_slice(chunk);
            self.add(u64::from_le_bytes(word));
        }
    }

    fn write_u32(&mut self, i: u32) {
        self.add(u64::from(i));
    }

    fn finish(&self) -> u64 {
        self.hash
    }
}
