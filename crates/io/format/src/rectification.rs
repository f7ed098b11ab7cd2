//! Frames rectified as they are read, when `meta.json` gives the lens
//! distortion of the intrinsics: the depth map and the colour image are
//! resampled to the pinhole model ([`f2e_geom::RectifyMap`]), so that every
//! reader of a [`crate::Frame`] can take its `camera` at its word.
//!
//! The maps are built once per reference grid and image size, before the
//! frames are resampled (in parallel, with no lock).

use crate::meta::LensDistortionHint;
use crate::recording::{DepthMap, RgbImage};
use f2e_geom::rectify::DEFAULT_MAX_RELATIVE_DEPTH_STEP;
use f2e_geom::{LensDistortion, RectifyMap};

/// The two tables disagree when a round trip through both misses by more
/// than this, pixels.
const TABLES_DISAGREE_PX: f64 = 0.5;

/// Reference grid (bits of width and height) and image size.
type MapKey = (u64, u64, u32, u32);

/// The maps of one recording.
pub(crate) struct RectifyMaps {
    maps: Vec<(MapKey, RectifyMap, MapFacts)>,
}

/// What a map's model says at its image size, pixels: its largest
/// displacement, and how far its two tables are from each other's inverse.
#[derive(Clone, Copy)]
struct MapFacts {
    shift_px: f64,
    disagreement_px: f64,
}

fn key(reference: (f64, f64), width: u32, height: u32) -> MapKey {
    (reference.0.to_bits(), reference.1.to_bits(), width, height)
}

impl RectifyMaps {
    /// Builds the map of every `(reference grid, width, height)` the frames
    /// need: the intrinsics (and so the distortion centre) refer to the
    /// reference; the size is a depth map's or a colour image's.
    pub(crate) fn build(
        hint: &LensDistortionHint,
        needs: impl IntoIterator<Item = ((f64, f64), u32, u32)>,
    ) -> Result<Self, String> {
        let mut maps: Vec<(MapKey, RectifyMap, MapFacts)> = Vec::new();
        for (reference, width, height) in needs {
            let k = key(reference, width, height);
            if maps.iter().any(|(m, _, _)| *m == k) {
                continue;
            }
            let model = LensDistortion::new(
                hint.center_px,
                reference.0,
                reference.1,
                hint.lookup_table.clone(),
                hint.inverse_lookup_table.clone(),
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
            maps.push((k, RectifyMap::new(&scaled, width, height), facts));
        }
        Ok(Self { maps })
    }

    fn get(
        &self,
        reference: (f64, f64),
        width: u32,
        height: u32,
    ) -> Option<&(MapKey, RectifyMap, MapFacts)> {
        let k = key(reference, width, height);
        self.maps.iter().find(|(m, _, _)| *m == k)
    }

    /// Rectifies a frame's depth map and colour image in place with the
    /// maps built for them; the note says by how much the distortion moved
    /// pixels.
    pub(crate) fn rectify(
        &self,
        reference: (f64, f64),
        depth: &mut DepthMap,
        image: Option<&mut RgbImage>,
    ) -> Result<String, String> {
        let missing = || "no rectification map for this frame's size".to_string();
        let (_, map, facts) = self
            .get(reference, depth.width, depth.height)
            .ok_or_else(missing)?;
        depth.depth_m = map
            .depth(&depth.depth_m, DEFAULT_MAX_RELATIVE_DEPTH_STEP)
            .map_err(|e| e.to_string())?;
        let what = if let Some(image) = image {
            let (_, map, _) = self
                .get(reference, image.width, image.height)
                .ok_or_else(missing)?;
            image.rgb = map.rgb(&image.rgb).map_err(|e| e.to_string())?;
            "depth and colour"
        } else {
            "depth"
        };
        let mut note = format!(
            "{what} rectified with meta.json's lens distortion (up to {:.2} px at the depth map's corners)",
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
