//! `groundtruth/` of simulated recordings: `trajectory.tum` (camera-to-world
//! poses, t in seconds), `surface.ply` (binary PLY, metres: the subject's
//! skin), `card.ply` (the feature card, when there is one: it hides skin from
//! the cameras but is not part of the ear) and `truth.json` (IMU biases,
//! clock offset, extrinsics).

use crate::atomic::write_atomic;
use crate::error::{IoError, read_text};
use crate::ply::{read_ply_mesh, write_ply_mesh};
use crate::tum::{read_tum, write_tum};
use f2e_geom::{Se3, TriangleMesh};
use std::path::Path;

/// The ground truth a simulator writes beside a recording.
#[derive(Clone, Debug, PartialEq)]
pub struct GroundTruth {
    /// Camera poses `(t_s, world_from_camera)`.
    pub world_from_camera: Vec<(f64, Se3)>,
    /// The true surface (skin), if written.
    pub surface: Option<TriangleMesh>,
    /// Other true geometry in the scene that is not the subject (the feature
    /// card): it occludes, it is not to be reconstructed.
    pub occluders: Option<TriangleMesh>,
    /// `truth.json` (or `Null` if absent).
    pub truth: serde_json::Value,
}

/// Reads `groundtruth/` of a recording; `None` if the folder does not exist.
pub fn read_groundtruth(recording_dir: &Path) -> Result<Option<GroundTruth>, IoError> {
    let gt = recording_dir.join("groundtruth");
    if !gt.is_dir() {
        return Ok(None);
    }
    let traj = gt.join("trajectory.tum");
    let world_from_camera = read_tum(&traj)?;
    let surf = gt.join("surface.ply");
    let surface = if surf.exists() {
        Some(read_ply_mesh(&surf)?)
    } else {
        None
    };
    let card = gt.join("card.ply");
    let occluders = if card.exists() {
        Some(read_ply_mesh(&card)?)
    } else {
        None
    };
    let truth_path = gt.join("truth.json");
    let truth = if truth_path.exists() {
        serde_json::from_str(&read_text(&truth_path)?)
            .map_err(|e| IoError::malformed(&truth_path, format!("invalid JSON: {e}")))?
    } else {
        serde_json::Value::Null
    };
    Ok(Some(GroundTruth {
        world_from_camera,
        surface,
        occluders,
        truth,
    }))
}

/// Writes `groundtruth/` (created if needed), each file atomically;
/// `card` becomes `card.ply`.
pub fn write_groundtruth(
    recording_dir: &Path,
    world_from_camera: &[(f64, Se3)],
    surface: &TriangleMesh,
    card: Option<&TriangleMesh>,
    truth: &serde_json::Value,
) -> Result<(), IoError> {
    let gt = recording_dir.join("groundtruth");
    std::fs::create_dir_all(&gt).map_err(|e| IoError::io(&gt, e))?;
    write_tum(&gt.join("trajectory.tum"), world_from_camera)?;
    write_ply_mesh(&gt.join("surface.ply"), surface, true)?;
    if let Some(card) = card {
        write_ply_mesh(&gt.join("card.ply"), card, true)?;
    }
    let path = gt.join("truth.json");
    let text =
        serde_json::to_string_pretty(truth).map_err(|e| IoError::invalid(&path, e.to_string()))?;
    write_atomic(&path, text.as_bytes())
}
