//! Whether the phone filtered the depth: iOS's depth filter
//! (`AVCaptureDepthDataOutput.isFilteringEnabled`, on unless a capture app
//! turns it off) fills holes with depth nobody measured and smooths each
//! map with the ones before it. Nothing downstream can undo that, so the
//! reader says so: from `meta.json` when it tells, else from the depth maps
//! themselves (raw TrueDepth maps always have small holes inside the
//! surface they see; filtered ones have none).

use crate::recording::Frame;
use rayon::prelude::*;

/// A hole of at most this fraction of the image counts as small.
const SMALL_HOLE_FRACTION: f64 = 0.002;

/// Fewer frames than this say too little to infer filtering from.
const MIN_FRAMES_TO_INFER: usize = 5;

/// Frames looked at (evenly spread) to infer filtering.
const FRAMES_TO_INSPECT: usize = 20;

/// Fewer small holes a frame than this, on average, look filtered. Tuned
/// on the simulator only: its raw maps have 80-130 at 320x240 (and raise
/// no warning at 640x480 in the robustness sweep), its filtered ones 0-1;
/// real raw TrueDepth maps have holes at every depth edge (the projector's
/// shadow), which is what the rule relies on.
const MIN_HOLES_PER_RAW_FRAME: f64 = 2.0;

/// The advice that goes with either warning.
const ADVICE: &str = "iOS fills holes with depth it never measured and blends each map with the \
     ones before it, which neither the trajectory nor the ear model can undo; record with \
     AVCaptureDepthDataOutput.isFilteringEnabled = false";

/// A warning when the depth was (or looks) filtered on the phone, `None`
/// when `meta.json` says it was not or the maps have the holes raw depth has.
pub fn depth_filtering_warning(frames: &[Frame], declared: Option<bool>) -> Option<String> {
    match declared {
        Some(true) => Some(format!(
            "the depth was filtered on the phone (meta.json depth.filtered): {ADVICE}"
        )),
        Some(false) => None,
        None if frames.len() < MIN_FRAMES_TO_INFER => None,
        None => {
            let n = frames.len().min(FRAMES_TO_INSPECT);
            let holes: usize = (0..n)
                .into_par_iter()
                .map(|k| {
                    let f = &frames[k * (frames.len() - 1) / (n - 1).max(1)];
                    let (w, h) = (f.depth.width as usize, f.depth.height as usize);
                    let max_hole = ((w * h) as f64 * SMALL_HOLE_FRACTION).ceil() as usize;
                    f2e_geom::count_enclosed_holes(&f.depth.depth_m, w, h, max_hole)
                })
                .sum();
            let per_frame = holes as f64 / n as f64;
            (per_frame < MIN_HOLES_PER_RAW_FRAME).then(|| {
                format!(
                    "the depth maps have {per_frame:.1} small holes inside the surface a frame \
                     (raw TrueDepth depth has dozens): the depth looks filtered on the phone \
                     ({ADVICE}; if it was not, say \"depth\": {{\"filtered\": false}} in \
                     meta.json)"
                )
            })
        }
    }
}
