//! The sparse block storage of a TSDF.

use super::config::{BLOCK_VOXELS, TsdfConfig, TsdfDerived};
use crate::error::SurfaceError;
use crate::fast_hash::IntMap;

/// One 8³ block: normalised TSDF in [-1, 1] (units of the truncation),
/// accumulated weight and sRGB colour per voxel, x fastest.
#[derive(Clone)]
pub(crate) struct Block {
    /// Block coordinates (voxel coordinates / 8).
    pub coords: [i32; 3],
    /// Normalised signed distance, positive in front of the surface.
    pub tsdf: Box<[f32; BLOCK_VOXELS]>,
    /// Accumulated weight; 0 = never observed.
    pub weight: Box<[f32; BLOCK_VOXELS]>,
    /// Weighted mean sRGB colour.
    pub color: Box<[[u8; 3]; BLOCK_VOXELS]>,
}

impl Block {
    fn new(coords: [i32; 3]) -> Self {
        Self {
            coords,
            tsdf: Box::new([1.0; BLOCK_VOXELS]),
            weight: Box::new([0.0; BLOCK_VOXELS]),
            color: Box::new([[0; 3]; BLOCK_VOXELS]),
        }
    }
}

/// Packs block coordinates into one hash key.
pub(crate) fn block_key(c: [i32; 3]) -> u64 {
    let p = |v: i32| (v as u32 as u64) & 0x1F_FFFF;
    (p(c[0]) << 42) | (p(c[1]) << 21) | p(c[2])
}

/// Block coordinates are limited to ±2^19 so that voxel coordinates fit the
/// marching-cubes edge keys.
pub(crate) const MAX_BLOCK_COORD: i64 = (1 << 16) - 2;

/// A sparse TSDF volume in the world frame: a hash map from block
/// coordinates to 8³-voxel blocks. Voxel `(i, j, k)` samples the point
/// `voxel_size_m * (i, j, k)`.
pub struct TsdfVolume {
    pub(crate) config: TsdfConfig,
    pub(crate) derived: TsdfDerived,
    pub(crate) blocks: Vec<Block>,
    pub(crate) index: IntMap<u64, u32>,
    pub(crate) frames_integrated: usize,
    pub(crate) has_color: bool,
    /// Readings outside this ball (centre in the world, radius m) allocate
    /// nothing; see [`TsdfVolume::restrict_to_ball`].
    pub(crate) region: Option<(f2e_geom::Vec3, f64)>,
}

impl std::fmt::Debug for TsdfVolume {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.debug_struct("TsdfVolume")
            .field("config", &self.config)
            .field("blocks", &self.blocks.len())
            .field("frames_integrated", &self.frames_integrated)
            .finish()
    }
}

impl TsdfVolume {
    /// An empty volume; fails on an invalid configuration.
    pub fn new(config: &TsdfConfig) -> Result<Self, SurfaceError> {
        let derived = config.derived()?;
        Ok(Self {
            config: config.clone(),
            derived,
            blocks: Vec::new(),
            index: IntMap::default(),
            frames_integrated: 0,
            has_color: false,
            region: None,
        })
    }

    /// From now on, only readings within `radius_m` of `center_in_world`
    /// allocate blocks: the surface is fused inside that ball (plus the
    /// blocks its edge touches) and the rest of each frame costs nothing. For
    /// an ear scan, the ball around the ear the cameras converge on.
    pub fn restrict_to_ball(
        &mut self,
        center_in_world: f2e_geom::Vec3,
        radius_m: f64,
    ) -> Result<(), SurfaceError> {
        if !(center_in_world.iter().all(|v| v.is_finite())
            && radius_m.is_finite()
            && radius_m > 0.0)
        {
            return Err(SurfaceError::InvalidConfig(format!(
                "region ball at {center_in_world:?} with radius {radius_m} m: need a finite centre and a positive radius"
            )));
        }
        self.region = Some((center_in_world, radius_m));
        Ok(())
    }

    /// The configuration in use.
    pub fn config(&self) -> &TsdfConfig {
        &self.config
    }

    /// The derived values in use (truncation, block size).
    pub fn derived(&self) -> &TsdfDerived {
        &self.derived
    }

    /// Number of allocated blocks.
    pub fn block_count(&self) -> usize {
        self.blocks.len()
    }

    /// Number of frames integrated so far.
    pub fn frames_integrated(&self) -> usize {
        self.frames_integrated
    }

    /// Approximate heap memory held by the volume, bytes.
    pub fn memory_bytes(&self) -> usize {
        let per_block = std::mem::size_of::<Block>() + BLOCK_VOXELS * (4 + 4 + 3);
        let index = self.index.capacity() * (std::mem::size_of::<(u64, u32)>() + 1);
        self.blocks.capacity() * std::mem::size_of::<Block>()
            + self.blocks.len() * (per_block - std::mem::size_of::<Block>())
            + index
    }

    /// The block index for `coords`, allocating it if needed.
    pub(crate) fn block_or_insert(&mut self, coords: [i32; 3]) -> u32 {
        let next = self.blocks.len() as u32;
        let id = *self.index.entry(block_key(coords)).or_insert(next);
        if id == next {
            self.blocks.push(Block::new(coords));
        }
        id
    }

    /// The block at `coords`, if allocated.
    pub(crate) fn block(&self, coords: [i32; 3]) -> Option<&Block> {
        self.index
            .get(&block_key(coords))
            .map(|&i| &self.blocks[i as usize])
    }
}
