//! Frames rectified as they are read, when `meta.json` gives the lens
//! distortion of the intrinsics: the depth map and the colour image are
//! resampled to the pinhole model ([`f2e_geom::RectifyMap`]), so that every
//! reader of a [`crate::Frame`] can take its `camera` at its word.

use crate::meta::LensDistortionHint;
use crate::recording::{DepthMap, RgbImage};
use f2e_geom::rectify::DEFAULT_MAX_RELATIVE_DEPTH_STEP;
use f2e_geom::{LensDistortion, RectifyMap};
use std::sync::{Arc, Mutex};

/// The two tables disagree when a round trip through both misses by more
/// than this, pixels.
const TABLES_DISAGREE_PX: f64 = 0.5;

/// The maps of one recording, built once per image size and reference
/// grid (the frames of a recording share them).
pub(crate) struct RectifyCache {
    hint: LensDistortionHint,
    maps: Mutex<Vec<(MapKey, Arc<RectifyMap>, MapFacts)>>,
}

/// Reference grid (bits of width and height) and image size.
type MapKey = (u64, u64, u32, u32);

/// What a map's model says at its image size, pixels: its largest
/// displacement, and how far its two tables are from each other's inverse.
#[derive(Clone, Copy)]
struct MapFacts {
    shift_px: f64,
    disagreement_px: f64,
}

impl RectifyCache {
    pub(crate) fn new(hint: LensDistortionHint) -> Self {
        Self {
            hint,
            maps: Mutex::new(Vec::new()),
        }
    }

    /// The map for a `width` x `height` image whose intrinsics (and so the
    /// distortion centre) refer to `reference`, and what its model says there.
    fn map(
        &self,
        reference: (f64, f64),
        width: u32,
        height: u32,
    ) -> Result<(Arc<RectifyMap>, MapFacts), String> {
        let key = (reference.0.to_bits(), reference.1.to_bits(), width, height);
        let mut maps = self.maps.lock().unwrap_or_else(|e| e.into_inner());
        if let Some((_, m, f)) = maps.iter().find(|(k, _, _)| *k == key) {
            return Ok((m.clone(), *f));
        }
        let model = LensDistortion::new(
            self.hint.center_px,
            reference.0,
            reference.1,
            self.hint.lookup_table.clone(),
            self.hint.inverse_lookup_table.clone(),
        )
        .map_err(|e| {
            format!(
                "meta.json lens distortion at the {}x{} reference: {e}",
                reference.0, reference.1
            )
        })?;
        let scaled = model.scaled_to(width, height);
        let facts = MapFacts {
            shift_px: scaled.max_displacement_px(),
            disagreement_px: scaled.round_trip_error_px(),
        };
        let map = Arc::new(RectifyMap::new(&model, width, height));
        maps.push((key, map.clone(), facts));
        Ok((map, facts))
    }

    /// Rectifies a frame's depth map and colour image in place; the note
    /// says by how much the distortion moved pixels.
    pub(crate) fn rectify(
        &self,
        reference: (f64, f64),
        depth: &mut DepthMap,
        image: Option<&mut RgbImage>,
    ) -> Result<String, String> {
        let (map, facts) = self.map(reference, depth.width, depth.height)?;
        depth.depth_m = map
            .depth(&depth.depth_m, DEFAULT_MAX_RELATIVE_DEPTH_STEP)
            .map_err(|e| e.to_string())?;
        if let Some(image) = image {
            let (map, _) = self.map(reference, image.width, image.height)?;
            image.rgb = map.rgb(&image.rgb).map_err(|e| e.to_string())?;
        }
        let mut note = format!(
            "depth and colour rectified with meta.json's lens distortion (up to {:.2} px at the depth map's corners)",
            facts.shift_px
        );
        if facts.disagreement_px > TABLES_DISAGREE_PX {
            note.push_str(&format!(
                "; its two tables are {:.2} px from being each other's inverse (another device's or size's?): rectified with lens_distortion_lookup_table",
                facts.disagreement_px
            ));
        }
        Ok(note)
    }
}
