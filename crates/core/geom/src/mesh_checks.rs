//! Mesh checks: watertight, edge-manifold, consistently oriented, self-intersection free, positive volume. (Being written.)
