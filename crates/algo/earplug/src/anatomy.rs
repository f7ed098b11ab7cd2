//! Finding the concha bowl and the canal entrance on an ear model.
//!
//! The ear model is an open surface with normals from skin into air. Steps:
//! 1. a rough frame: the hint, or the area-weighted centroid and mean normal;
//! 2. the deepest point (along -outward) near the centre is inside the canal
//!    when the outward is right; as it is rough, the deepest points under
//!    the outward tilted by 15 and 30 degrees in 8 azimuths are tried too,
//!    and the most canal-like track (a narrow tube running into the head
//!    whose start lies deepest, near the centre) wins, the more tube-like
//!    of equally deep ones; of the tracks that reach its canal, a
//!    circle-refined one is measured, the more tube-like, then the one seeded
//!    closest to the rough outward (oblique slices misplace the entrance);
//! 3. the canal: 1 mm slices along the track, outward from the deepest
//!    point, each re-centred on its centroid; while a slice is a narrow ring
//!    it is canal; the first slice that widens is the entrance (the canal
//!    aperture); then circles fitted to slices across the canal give its
//!    centreline (axis and entrance across it) and radius, as a scan often
//!    sees only one wall and the centroids lean towards it; a track whose
//!    concha would come out deeper than a concha is stopped at a bend of a
//!    canal seen past it, and is tracked on from there to the aperture;
//! 4. the concha: the rim height in 24 directions around the entrance (the
//!    highest skin in each sector); a low quantile of those heights is the
//!    faceplate level, and the skin below it connected to the canal (along
//!    the mesh or across gaps under 0.8 mm, so a model in pieces has the
//!    bowl a connected one has) is the bowl, whose centroid at faceplate
//!    level is the concha centre;
//! 5. the entrance is moved along the axis to the aperture plane, where the
//!    wall leaves the canal's cylinder ([`crate::aperture`]).
//!
//! This follows the "align to a canal-axis frame, keep the concha and the canal
//! to the first bend, trim with an aperture plane" recipe of earmould design
//! (see `domain-facts.md` §5).

use f2e_geom::{KdTree, NearestNeighbors, TriangleMesh, Vec3};

use crate::aperture::at_aperture;
use crate::error::EarplugError;

/// A rough placement of the ear, e.g. from the capture set-up.
#[derive(Clone, Copy, Debug, PartialEq, serde::Serialize, serde::Deserialize)]
pub struct EarHint {
    /// Roughly the centre of the ear (within ~10 mm), m.
    pub ear_center: Vec3,
    /// Roughly the direction out of the head through the ear (unit).
    pub outward: Vec3,
}

/// The landmarks the earplug is built from (all in the ear mesh's frame).
#[derive(Clone, Copy, Debug, PartialEq, serde::Serialize, serde::Deserialize)]
pub struct EarAnatomy {
    /// Centre of the canal aperture (where the canal meets the concha), m.
    pub canal_entrance: Vec3,
    /// Unit canal direction, into the head.
    pub canal_axis: Vec3,
    /// Mean radius of the canal as scanned, m.
    pub canal_radius_m: f64,
    /// How far past the entrance the scan saw the canal, m.
    pub canal_seen_depth_m: f64,
    /// Centre of the concha opening, on the faceplate plane, m.
    pub concha_center: Vec3,
    /// Radius of the concha bowl around `concha_center` (90th percentile), m.
    pub concha_radius_m: f64,
    /// Unit direction out of the head (faceplate normal).
    pub outward: Vec3,
    /// Height of the concha rim (the faceplate level) above the canal
    /// entrance, m. More than [`MAX_CONCHA_DEPTH_M`] means every canal track
    /// found started deep in the canal: the plug would reach too deep.
    #[serde(default)]
    pub concha_depth_m: f64,
}

impl EarAnatomy {
    /// Whether the concha came out deeper than a concha is
    /// ([`MAX_CONCHA_DEPTH_M`]): the entrance may lie deep in the canal.
    pub fn concha_too_deep(&self) -> bool {
        self.concha_depth_m > MAX_CONCHA_DEPTH_M
    }
}

/// Radius around the centre searched for the ear, m.
const SEARCH_RADIUS_M: f64 = 30e-3;
/// Lateral radius around the centre searched for the canal, m.
const CANAL_SEARCH_M: f64 = 15e-3;
/// Slice thickness along the canal, m.
const SLICE_M: f64 = 1e-3;
/// Points farther than this from the axis do not belong to a canal slice, m.
const CANAL_MAX_RADIUS_M: f64 = 8e-3;
/// A slice wider than this factor times the canal radius is the entrance.
const ENTRANCE_WIDENING: f64 = 1.45;
/// Bends a canal track is followed past.
const MAX_BENDS: usize = 2;
/// ... whose axis turns by at most this much there, degrees.
const MAX_BEND_TURN_DEG: f64 = 55.0;
/// A canal tracked on past where a track stopped is the same canal when
/// its radius is within this factor of the track's.
const BEND_RADIUS_RATIO: f64 = 1.35;
/// ... and it runs on as a tube for this long at least, m.
const MIN_BEND_RUN_M: f64 = 3e-3;
/// Slices skipped at the deep end (the canal's closing cap or ragged boundary).
const SKIP_DEEP_SLICES: usize = 2;
/// The canal axis runs from the entrance to the centreline this deep.
const AXIS_DEPTH_M: f64 = 8e-3;
/// Quantile of the per-direction rim heights used as the faceplate level.
const RIM_QUANTILE: f64 = 0.35;
/// Lowest faceplate level above the entrance, m.
const MIN_CONCHA_DEPTH_M: f64 = 2.5e-3;
/// Highest faceplate level above the entrance: a concha is 10-15 mm deep
/// (the simulator's range), and the detected entrance sits about 2 mm deep
/// in the canal. A canal track that stops past a bend, deep in the canal,
/// puts the faceplate higher (17.4 and 21.8 mm on the two such of 112
/// reconstructed simulated ears, at most 14.3 mm on the others); the track
/// is followed on past the bend, else the next track is preferred, m.
pub const MAX_CONCHA_DEPTH_M: f64 = 16e-3;
/// Skin pieces closer than this join the concha bowl: the seams of a surface
/// soup and small cracks (the simulator's true surface has gaps up to 0.65 mm
/// between its trimmed pieces), but not the two sides of a fold, m.
const BOWL_BRIDGE_M: f64 = 0.8e-3;
/// Largest accepted concha radius, m.
const MAX_CONCHA_RADIUS_M: f64 = 14e-3;
/// Tilts of the multi-start outward candidates from the rough outward, degrees.
const SEED_TILTS_DEG: [f64; 2] = [15.0, 30.0];
/// Azimuths per tilt of the multi-start outward candidates.
const SEED_AZIMUTHS: usize = 8;
/// Median canal radii outside this range are not a canal (adult canals are
/// 5-10 mm across, ~8 mm at the first bend, `domain-facts.md` §5), m.
const CANAL_MIN_RADIUS_M: f64 = 1.2e-3;
/// See [`CANAL_MIN_RADIUS_M`].
const CANAL_PLAUSIBLE_RADIUS_M: f64 = 7e-3;
/// Tracks whose slabs hold skin in fewer of the azimuth sectors than this
/// share (median) are creases, sheets or grooves, not a tube (6 of 8
/// sectors: on reconstructed simulated ears the grooves beside the pinna
/// cover 5 of 8 around their centroid track, the canals 6 to 8).
const CANAL_MIN_RING_COVERAGE: f64 = 0.7;
/// A tube tracked longer than this is a groove (behind the pinna, along
/// the helix), not the canal: the whole adult canal is about 25 mm
/// (`domain-facts.md` §5; the complete canal of S08 L's simulated ear
/// tracks 18.6-22.9 mm, a groove beside it 39-41 mm), m.
const CANAL_MAX_SEEN_DEPTH_M: f64 = 32e-3;
/// Empty slabs a canal track bridges (a gap in the scanned canal wall).
const GAP_SLABS: usize = 2;
/// Tracks whose scores differ by less than this are equally deep: the more
/// tube-like wins, then the one seeded closest to the rough outward, m.
const SCORE_TIE_M: f64 = 0.5e-3;
/// Tracks whose entrances are closer than this found the same canal, m.
const SAME_CANAL_M: f64 = 5e-3;
/// Score gained per metre of tube seen, up to [`CANAL_SCORE_SEEN_CAP_M`].
const SEEN_CREDIT: f64 = 0.5;
/// Tube seen beyond this earns no more score: a scan sees a few mm of
/// canal, and a track that runs on for 15-30 mm has left the canal through
/// the concha or follows a groove, m.
const CANAL_SCORE_SEEN_CAP_M: f64 = 8e-3;
/// Score lost per metre of entrance distance from the centre, across the outward.
const OFF_CENTRE_PENALTY: f64 = 0.05;
/// A track whose axis leans further than this from the rough inward
/// direction runs along the side of the head (a groove, or out of the canal
/// through the concha), not into it. On 96 reconstructed simulated ear
/// models the tracks in the canal leaned 8-41 degrees from the rough inward
/// (the canal's own lean plus the rough outward's 4-11 degree error), the
/// wrong tracks a median of 46 and up to 86; a rough outward 25 degrees off
/// adds its error to the canal's lean.
const CANAL_MAX_INWARD_ANGLE_DEG: f64 = 65.0;

/// One canal track of the multi-start search: a narrow tube followed from
/// the deepest point under one seed outward until it widens.
#[derive(Clone, Copy, Debug, PartialEq, serde::Serialize)]
pub struct CanalCandidate {
    /// Where the tube widens into the concha, m.
    pub entrance: Vec3,
    /// Unit direction into the head.
    pub axis: Vec3,
    /// Median slab radius, m.
    pub radius_m: f64,
    /// Tracked length past the entrance, m.
    pub seen_depth_m: f64,
    /// Median share of azimuth sectors holding skin around the track.
    pub ring_coverage: f64,
    /// The entrance and axis come from circles fitted to the canal's
    /// cross-sections (`refine_canal`), not from the centroid track.
    pub refined: bool,
    /// How canal-like (larger is better; `-inf` when it cannot be a canal).
    pub score: f64,
    /// Seed: 0 is the rough outward, larger ranks are tilted further.
    pub seed_rank: usize,
    /// The deepest vertex the track started from.
    pub deepest_vertex: usize,
}

/// The multi-start canal search's outcome.
#[derive(Clone, Debug, PartialEq, serde::Serialize)]
pub struct CanalSearch {
    /// Every track, best first (the winner's canal measured by a refined,
    /// tube-like track seeded close to the rough outward; see
    /// `search_canal`), implausible ones (score `-inf`) last.
    pub candidates: Vec<CanalCandidate>,
    /// The rough ear centre the search was made around, m.
    pub center: Vec3,
    /// The rough outward direction (unit).
    pub outward: Vec3,
}

/// Every canal track of the multi-start search on `ear`. Errors only when
/// no track could be started at all.
pub fn canal_candidates(
    ear: &TriangleMesh,
    hint: Option<&EarHint>,
) -> Result<CanalSearch, EarplugError> {
    search_canal(ear, hint).map(|(search, _)| search)
}

/// [`canal_candidates`], and the skin points near the centre it searched.
fn search_canal(
    ear: &TriangleMesh,
    hint: Option<&EarHint>,
) -> Result<(CanalSearch, Vec<Vec3>), EarplugError> {
    ear.validate()
        .map_err(|e| EarplugError::InvalidMesh(e.to_string()))?;
    if ear.triangles.is_empty() {
        return Err(EarplugError::InvalidMesh(
            "the ear mesh has no triangles".into(),
        ));
    }
    let (center, outward) = rough_frame(ear, hint)?;
    let near: Vec<usize> = (0..ear.vertices.len())
        .filter(|&i| (ear.vertices[i] - center).norm() < SEARCH_RADIUS_M)
        .collect();
    let points: Vec<Vec3> = near.iter().map(|&i| ear.vertices[i]).collect();
    // Multi-start: the deepest point under the rough outward is in the canal
    // only if the outward is close; under a tilted one it may be a crevice or
    // the canal's far wall. Each candidate outward gives a deepest point and a
    // canal track; the most canal-like track wins.
    let mut tracks: Vec<CanalCandidate> = Vec::new();
    let mut tried = Vec::new();
    let mut first_error = None;
    for (rank, seed_outward) in seed_directions(&outward).into_iter().enumerate() {
        let height = |p: &Vec3| (p - center).dot(&seed_outward);
        let lateral = |p: &Vec3| ((p - center) - seed_outward * height(p)).norm();
        let Some(deepest) = near
            .iter()
            .copied()
            .filter(|&i| lateral(&ear.vertices[i]) < CANAL_SEARCH_M)
            .min_by(|&a, &b| height(&ear.vertices[a]).total_cmp(&height(&ear.vertices[b])))
        else {
            continue;
        };
        if tried.contains(&deepest) {
            continue;
        }
        tried.push(deepest);
        match fit_canal(&points, &ear.vertices[deepest], &seed_outward) {
            Ok(canal) => tracks.push(CanalCandidate {
                entrance: canal.entrance,
                axis: canal.axis,
                radius_m: canal.radius_m,
                seen_depth_m: canal.seen_depth_m,
                ring_coverage: canal.ring_coverage,
                refined: canal.refined,
                score: canal_score(&canal, &ear.vertices[deepest], &center, &outward),
                seed_rank: rank,
                deepest_vertex: deepest,
            }),
            Err(e) => {
                first_error.get_or_insert(e);
            }
        }
    }
    if tried.is_empty() {
        return Err(EarplugError::AnatomyNotFound(
            "no surface near the ear centre".into(),
        ));
    }
    if tracks.is_empty() {
        return Err(first_error.unwrap_or_else(|| {
            EarplugError::AnatomyNotFound("no canal-like track near the ear centre".into())
        }));
    }
    tracks.sort_by(|a, b| b.score.total_cmp(&a.score));
    // Equally deep starts (the same canal end, reached under two seeds) may
    // be followed out in different ways: trust the more tube-like track
    // (skin in more of the sectors around it), then the less tilted seed.
    // On 96 reconstructed simulated ears, the least tilted seed alone chose
    // a track along a groove or out through the concha wall on 3 (22-32 mm
    // of "canal" seen, 6 of 8 sectors, leaning 51-62 degrees from the rough
    // inward) where an equally deep one in the canal was 7-8 of 8.
    if let Some(top) = tracks.first().map(|t| t.score).filter(|s| s.is_finite())
        && let Some(k) = (0..tracks.len())
            .filter(|&k| tracks[k].score >= top - SCORE_TIE_M)
            .min_by_key(|&k| (-sectors_with_skin(&tracks[k]), tracks[k].seed_rank))
    {
        let chosen = tracks.remove(k);
        tracks.insert(0, chosen);
    }
    // Of the tracks that found the winner's canal, one whose cross-sections
    // gave circles measures it, the more tube-like first, then the one
    // seeded closest to the rough outward (slices across a tilted seed cut
    // the canal obliquely and misplace where it widens). A centroid track
    // runs along the wall the scan saw (a half ring's centroid lies 2-3 mm
    // towards it) and its axis leans with it: 40 degrees off on one
    // reconstructed simulated ear, whose circle refinement turned it by
    // more than it may ([`REFINE_MAX_TURN_DEG`]) while two other seeds'
    // tracks of the same canal, refined, were 4-7 degrees off. On 96
    // reconstructed simulated ears (no hint), 81 chose a track within 3 mm
    // and 20 degrees of the true canal; 72 with the least tilted refined
    // seed first, 68 with the least tilted seed alone (true surfaces:
    // unchanged by the tube-likeness).
    if let Some(winner) = tracks
        .first()
        .filter(|t| t.score.is_finite())
        .map(|t| t.entrance)
        && let Some(best) = (0..tracks.len())
            .filter(|&k| {
                tracks[k].score.is_finite() && (tracks[k].entrance - winner).norm() < SAME_CANAL_M
            })
            .min_by_key(|&k| {
                (
                    !tracks[k].refined,
                    -sectors_with_skin(&tracks[k]),
                    tracks[k].seed_rank,
                )
            })
    {
        let chosen = tracks.remove(best);
        tracks.insert(0, chosen);
    }
    Ok((
        CanalSearch {
            candidates: tracks,
            center,
            outward,
        },
        points,
    ))
}

/// Finds the canal entrance and axis and the concha of `ear` (metres, normals
/// skin to air). Without a hint the centroid and mean normal stand in.
pub fn detect_anatomy(
    ear: &TriangleMesh,
    hint: Option<&EarHint>,
) -> Result<EarAnatomy, EarplugError> {
    let (
        CanalSearch {
            candidates,
            center: search_center,
            outward,
        },
        points,
    ) = search_canal(ear, hint)?;
    let anatomy_of = |canal: &CanalCandidate| {
        fit_concha(ear, canal, &outward, canal.deepest_vertex).map(|(center, radius, face_h)| {
            EarAnatomy {
                canal_entrance: canal.entrance,
                canal_axis: canal.axis,
                canal_radius_m: canal.radius_m,
                canal_seen_depth_m: canal.seen_depth_m,
                concha_center: center,
                concha_radius_m: radius,
                outward,
                concha_depth_m: face_h,
            }
        })
    };
    // The best track whose concha is no deeper than a concha can be; failing
    // that, the best whose concha fits at all.
    let mut concha_error = None;
    let mut too_deep = None;
    for inner in candidates.iter().filter(|t| t.score.is_finite()) {
        tracing::debug!(?inner, "canal track");
        // A track from a canal seen past its first bend may stop there,
        // where slabs across the inner canal cut the outer one obliquely:
        // the concha rim then lies deeper above it than a concha is. Tracked
        // on from there along its axis, a canal of the same width that goes
        // on opens into the concha at the aperture. (Not tried on every
        // track: from the aperture of a reconstructed ear, the same test
        // follows the concha wall as a tube on 15 of 32.)
        let mut canal = *inner;
        let mut result = anatomy_of(&canal);
        for _ in 0..MAX_BENDS {
            if !result.as_ref().is_ok_and(EarAnatomy::concha_too_deep) {
                break;
            }
            let Some(outer) = outer_canal(&points, &canal, &search_center, &outward) else {
                break;
            };
            let Ok(anatomy) = anatomy_of(&outer) else {
                break;
            };
            tracing::debug!(
                bend_mm = ?(canal.entrance * 1e3).as_slice(),
                "the canal track stopped at a bend: tracked on to the aperture"
            );
            canal = outer;
            result = Ok(anatomy);
        }
        match result {
            Ok(anatomy) if !anatomy.concha_too_deep() => return Ok(at_aperture(&points, &anatomy)),
            Ok(anatomy) => {
                too_deep.get_or_insert((anatomy, anatomy.concha_depth_m));
            }
            Err(e) => {
                concha_error.get_or_insert(e);
            }
        }
    }
    if let Some((anatomy, face_h)) = too_deep {
        tracing::warn!(
            face_mm = face_h * 1e3,
            "every canal track puts the concha rim deeper than a concha is: the canal entrance may lie deep in the canal"
        );
        return Ok(at_aperture(&points, &anatomy));
    }
    Err(concha_error.unwrap_or_else(|| {
        EarplugError::AnatomyNotFound("no canal-like track near the ear centre".into())
    }))
}

/// The canal outward of where `inner` stopped, tracked on from there along
/// its axis, when it is the same canal: a tube as wide (within
/// [`BEND_RADIUS_RATIO`]) seen for [`MIN_BEND_RUN_M`] or more. `None` at
/// the aperture, where the slabs open into the concha. The score and the
/// deepest vertex stay the inner track's.
fn outer_canal(
    points: &[Vec3],
    inner: &CanalCandidate,
    center: &Vec3,
    outward: &Vec3,
) -> Option<CanalCandidate> {
    let canal = fit_canal(points, &inner.entrance, &-inner.axis).ok()?;
    let ratio = canal.radius_m / inner.radius_m;
    let run = canal.seen_depth_m - SKIP_DEEP_SLICES as f64 * SLICE_M;
    let turn_deg = canal
        .axis
        .dot(&inner.axis)
        .clamp(-1.0, 1.0)
        .acos()
        .to_degrees();
    let plausible = canal_score(&canal, &inner.entrance, center, outward).is_finite()
        && turn_deg <= MAX_BEND_TURN_DEG
        && (1.0 / BEND_RADIUS_RATIO..=BEND_RADIUS_RATIO).contains(&ratio)
        && run >= MIN_BEND_RUN_M;
    plausible.then_some(CanalCandidate {
        entrance: canal.entrance,
        axis: canal.axis,
        radius_m: canal.radius_m,
        seen_depth_m: canal.seen_depth_m,
        ring_coverage: canal.ring_coverage,
        refined: canal.refined,
        ..*inner
    })
}

/// How many of the [`RING_SECTORS`] around a track hold skin (median over its slabs).
fn sectors_with_skin(track: &CanalCandidate) -> i64 {
    (track.ring_coverage * RING_SECTORS as f64).round() as i64
}

/// The rough outward and the directions tilted from it by [`SEED_TILTS_DEG`]
/// in [`SEED_AZIMUTHS`] azimuths: where the deepest point under each is
/// sought.
fn seed_directions(outward: &Vec3) -> Vec<Vec3> {
    let (e1, e2) = orthonormal_pair(outward);
    let mut dirs = vec![*outward];
    for tilt_deg in SEED_TILTS_DEG {
        let (s, c) = tilt_deg.to_radians().sin_cos();
        for k in 0..SEED_AZIMUTHS {
            let (sa, ca) = (k as f64 * std::f64::consts::TAU / SEED_AZIMUTHS as f64).sin_cos();
            dirs.push(*outward * c + (e1 * ca + e2 * sa) * s);
        }
    }
    dirs
}

/// How canal-like a track is (larger is better; not finite when it cannot
/// be a canal): how deep below the rough centre, along the rough outward,
/// the track starts, plus a credit for the tube seen (capped), less a small
/// penalty for the entrance's distance from the centre across the outward.
/// The canal is the deepest cavity of the ear seen from outside. Scoring by
/// the length of tube seen alone (capped at 12 mm) put the plug more than
/// 6 mm or 30 degrees off the canal on 24 of 96 reconstructed simulated ear
/// models; this score on 1 of them (on none with the concha-depth
/// preference of [`detect_anatomy`], [`MAX_CONCHA_DEPTH_M`]). On 144 true
/// ear surfaces with hints up to 25 degrees and 8 mm off, 13 miss 3 mm and
/// 20 degrees (11 before)
/// (`anatomy_batch` example of `f2e_pipeline`, `anatomy_robustness` here;
/// the weights were chosen on those same sets).
fn canal_score(canal: &Canal, tip: &Vec3, center: &Vec3, outward: &Vec3) -> f64 {
    let inward_deg = (-canal.axis.dot(outward))
        .clamp(-1.0, 1.0)
        .acos()
        .to_degrees();
    if !(CANAL_MIN_RADIUS_M..=CANAL_PLAUSIBLE_RADIUS_M).contains(&canal.radius_m)
        || canal.ring_coverage < CANAL_MIN_RING_COVERAGE
        || canal.seen_depth_m > CANAL_MAX_SEEN_DEPTH_M
        || inward_deg > CANAL_MAX_INWARD_ANGLE_DEG
    {
        return f64::NEG_INFINITY;
    }
    let rel = canal.entrance - center;
    let off_axis = (rel - outward * rel.dot(outward)).norm();
    -(tip - center).dot(outward) + SEEN_CREDIT * canal.seen_depth_m.min(CANAL_SCORE_SEEN_CAP_M)
        - OFF_CENTRE_PENALTY * off_axis
}

fn rough_frame(ear: &TriangleMesh, hint: Option<&EarHint>) -> Result<(Vec3, Vec3), EarplugError> {
    if let Some(h) = hint {
        let n = h.outward.norm();
        if !(n.is_finite() && n > 0.0 && h.ear_center.iter().all(|x| x.is_finite())) {
            return Err(EarplugError::InvalidConfig(
                "ear hint must be finite with a non-zero outward".into(),
            ));
        }
        return Ok((h.ear_center, h.outward / n));
    }
    let mut area_sum = 0.0;
    let mut centroid = Vec3::zeros();
    let mut normal = Vec3::zeros();
    for t in 0..ear.triangles.len() {
        let [a, b, c] = ear.triangle_vertices(t);
        let n2 = (b - a).cross(&(c - a));
        let area = 0.5 * n2.norm();
        area_sum += area;
        centroid += (a + b + c) / 3.0 * area;
        normal += n2;
    }
    if area_sum <= 0.0 || normal.norm() <= 0.0 {
        return Err(EarplugError::AnatomyNotFound(
            "the ear mesh has no area or no net normal".into(),
        ));
    }
    Ok((centroid / area_sum, normal.normalize()))
}

struct Canal {
    entrance: Vec3,
    axis: Vec3,
    radius_m: f64,
    seen_depth_m: f64,
    /// Median over the canal slabs of the share of [`RING_SECTORS`] azimuth
    /// sectors around the track that hold skin: near 1 for a tube, at most
    /// about a half for a crease or a sheet.
    ring_coverage: f64,
    /// See [`CanalCandidate::refined`].
    refined: bool,
}

/// One slab across the canal: centroid and radius statistics.
struct Slab {
    centroid: Vec3,
    median_radius_m: f64,
    p80_radius_m: f64,
    /// Share of the [`RING_SECTORS`] azimuth sectors around the slab centre
    /// that hold points.
    coverage: f64,
}

/// Azimuth sectors of the ring-coverage test of a canal slab.
const RING_SECTORS: usize = 8;

/// Which of the [`RING_SECTORS`] azimuth sectors the in-plane offset `(x, y)` lies in.
fn ring_sector(x: f64, y: f64) -> usize {
    azimuth_sector(x, y, RING_SECTORS)
}

/// Which of `sectors` equal azimuth sectors the in-plane offset `(x, y)` lies in.
pub(crate) fn azimuth_sector(x: f64, y: f64, sectors: usize) -> usize {
    let azimuth = y.atan2(x) + std::f64::consts::PI;
    ((azimuth / std::f64::consts::TAU * sectors as f64) as usize).min(sectors.saturating_sub(1))
}

/// The slab of `points` of thickness [`SLICE_M`] centred at `center` across `dir`.
fn slab(points: &[Vec3], center: &Vec3, dir: &Vec3) -> Option<Slab> {
    let (mut sum, mut radii) = (Vec3::zeros(), Vec::new());
    let (e1, e2) = orthonormal_pair(dir);
    let mut sectors = [0usize; RING_SECTORS];
    for p in points {
        let rel = p - center;
        let along = rel.dot(dir);
        if along.abs() > 0.5 * SLICE_M {
            continue;
        }
        let r = (rel - dir * along).norm();
        if r < CANAL_MAX_RADIUS_M {
            sum += p;
            radii.push(r);
            sectors[ring_sector(rel.dot(&e1), rel.dot(&e2))] += 1;
        }
    }
    if radii.len() < 6 {
        return None;
    }
    // A sector counts when it holds a fiftieth of the slab: stray points
    // of a crease do not make a ring.
    let min_count = (radii.len() / 50).max(1);
    let coverage = sectors.iter().filter(|&&c| c >= min_count).count() as f64 / RING_SECTORS as f64;
    radii.sort_by(f64::total_cmp);
    Some(Slab {
        centroid: sum / radii.len() as f64,
        median_radius_m: radii[radii.len() / 2],
        p80_radius_m: radii[radii.len() * 4 / 5],
        coverage,
    })
}

/// Tracks the canal centreline from its deep end outward, one slab at a
/// time, re-centring each slab on its centroid (so it follows bends), until
/// the slab widens into the concha: that is the entrance. The axis is the
/// direction from the entrance to the centreline 8 mm deeper. The track
/// starts at the centroid of the skin within 3 mm of `tip` along `outward`.
fn fit_canal(points: &[Vec3], tip: &Vec3, outward: &Vec3) -> Result<Canal, EarplugError> {
    let deep: Vec<&Vec3> = points
        .iter()
        .filter(|p| {
            let rel = *p - tip;
            let h = rel.dot(outward);
            h.abs() < 3e-3 && (rel - outward * h).norm() < CANAL_MAX_RADIUS_M
        })
        .collect();
    if deep.is_empty() {
        return Err(EarplugError::AnatomyNotFound(
            "no skin where the canal track would start".into(),
        ));
    }
    let mut center = deep.iter().copied().sum::<Vec3>() / deep.len() as f64;
    let mut dir = *outward;
    let mut line = vec![center];
    let mut radii: Vec<f64> = Vec::new();
    let mut coverages: Vec<f64> = Vec::new();
    let max_steps = (2.0 * CANAL_SEARCH_M / SLICE_M) as usize;
    let mut entrance = None;
    for step in 0..max_steps {
        // A slab with no skin is a gap in the scan (a ring of canal wall no
        // camera saw) when skin follows within a few slabs; else the open end.
        let found = (1..=1 + GAP_SLABS).find_map(|k| {
            let guess = center + dir * (k as f64 * SLICE_M);
            slab(points, &guess, &dir).map(|sl| (guess, sl))
        });
        let Some((guess, sl)) = found else {
            entrance = Some(center);
            break;
        };
        if step >= SKIP_DEEP_SLICES && radii.len() >= 2 {
            let mut sorted = radii.clone();
            sorted.sort_by(f64::total_cmp);
            if sl.p80_radius_m > ENTRANCE_WIDENING * sorted[sorted.len() / 2] {
                entrance = Some(center);
                break;
            }
        }
        if step >= SKIP_DEEP_SLICES {
            radii.push(sl.median_radius_m);
            coverages.push(sl.coverage);
        }
        // Re-centre within the slab plane, then update the direction smoothly.
        let rel = sl.centroid - guess;
        let next = guess + (rel - dir * rel.dot(&dir));
        let step_dir = (next - center).normalize();
        dir = (dir + step_dir).normalize();
        if dir.dot(outward) < 0.3 {
            return Err(EarplugError::AnatomyNotFound(
                "the canal track turned away from the outward direction".into(),
            ));
        }
        center = next;
        line.push(center);
    }
    let Some(entrance) = entrance else {
        return Err(EarplugError::AnatomyNotFound(
            "no canal: the deepest region does not open into a wider bowl".into(),
        ));
    };
    if radii.len() < 2 {
        return Err(EarplugError::AnatomyNotFound(
            "the canal is too short to see".into(),
        ));
    }
    // Arc length from the entrance back along the track.
    let mut depth = 0.0;
    let mut deep_point = entrance;
    let mut seen = 0.0;
    for w in line.windows(2).rev() {
        depth += (w[1] - w[0]).norm();
        seen = depth;
        if depth <= AXIS_DEPTH_M {
            deep_point = w[0];
        }
    }
    let axis = (deep_point - entrance)
        .try_normalize(1e-9)
        .unwrap_or(-outward);
    radii.sort_by(f64::total_cmp);
    coverages.sort_by(f64::total_cmp);
    let slab_radius = radii[radii.len() / 2];
    let refined = refine_canal(points, &entrance, &axis, seen);
    let (entrance, axis, radius_m) = refined.unwrap_or((entrance, axis, slab_radius));
    Ok(Canal {
        entrance,
        axis,
        radius_m,
        seen_depth_m: seen + SKIP_DEEP_SLICES as f64 * SLICE_M,
        ring_coverage: coverages[coverages.len() / 2],
        refined: refined.is_some(),
    })
}

/// Rounds of re-slicing across the refined axis.
const REFINE_ROUNDS: usize = 2;
/// Points farther than this from a slab's first circle are left out of its refit, m.
const CIRCLE_INLIER_BAND_M: f64 = 1e-3;
/// A slab's circle counts when its points lie this close to it (RMS), m.
const CIRCLE_MAX_RMS_M: f64 = 0.4e-3;
/// A slab's circle counts when its points span this many of the
/// [`RING_SECTORS`] around its centre (a 135 degree arc): a shorter arc
/// does not fix the centre.
const CIRCLE_MIN_SECTORS: usize = 3;
/// The refinement may move the entrance across the axis this far at most, m.
const REFINE_MAX_SHIFT_M: f64 = 5e-3;
/// ... and turn the axis this far at most, degrees.
const REFINE_MAX_TURN_DEG: f64 = 30.0;

/// The canal's centreline from circles fitted to its cross-sections: a
/// scan sees the canal from outside, often only its far wall, and the
/// centroid of a half ring lies towards the wall (by 2-3 mm, a 3 mm lateral
/// error of the entrance on reconstructed simulated ears; `circle_fit`). The
/// canal is sliced across `axis` every [`SLICE_M`] from the entrance to
/// [`AXIS_DEPTH_M`] (or as deep as it was seen); a line through the circle
/// centres gives the axis and, where it crosses the entrance's slab, the
/// entrance; their median radius the canal radius. `None` (keep the
/// centroid track) when fewer than 3 slabs give a circle or the change is
/// implausibly large.
fn refine_canal(
    points: &[Vec3],
    entrance: &Vec3,
    axis: &Vec3,
    seen_m: f64,
) -> Option<(Vec3, Vec3, f64)> {
    let (mut entrance_r, mut axis_r) = (*entrance, *axis);
    let mut radius = None;
    let slabs = (seen_m.min(AXIS_DEPTH_M) / SLICE_M).floor() as usize;
    for _ in 0..REFINE_ROUNDS {
        let (e1, e2) = orthonormal_pair(&axis_r);
        // (depth, centre across the axis, radius) of each slab with a circle.
        let mut samples: Vec<(f64, [f64; 2], f64)> = Vec::new();
        for k in 0..slabs {
            let t = (k as f64 + 0.5) * SLICE_M;
            let pts: Vec<[f64; 2]> = points
                .iter()
                .filter_map(|p| {
                    let rel = p - entrance_r;
                    if (rel.dot(&axis_r) - t).abs() > 0.5 * SLICE_M {
                        return None;
                    }
                    let (x, y) = (rel.dot(&e1), rel.dot(&e2));
                    (x.hypot(y) < CANAL_MAX_RADIUS_M).then_some([x, y])
                })
                .collect();
            let Some(c) = crate::circle_fit::fit_circle(&pts, CIRCLE_INLIER_BAND_M) else {
                continue;
            };
            if !(CANAL_MIN_RADIUS_M..=CANAL_PLAUSIBLE_RADIUS_M).contains(&c.radius)
                || c.rms > CIRCLE_MAX_RMS_M
            {
                continue;
            }
            let mut sectors = [false; RING_SECTORS];
            for p in &pts {
                let (x, y) = (p[0] - c.center[0], p[1] - c.center[1]);
                if (x.hypot(y) - c.radius).abs() <= CIRCLE_INLIER_BAND_M {
                    sectors[ring_sector(x, y)] = true;
                }
            }
            if sectors.iter().filter(|&&s| s).count() >= CIRCLE_MIN_SECTORS {
                samples.push((t, c.center, c.radius));
            }
        }
        if samples.len() < 3 {
            break;
        }
        // Lateral offsets linear in depth: u = u0 + u1 t, v = v0 + v1 t.
        let n = samples.len() as f64;
        let mt = samples.iter().map(|s| s.0).sum::<f64>() / n;
        let stt = samples.iter().map(|s| (s.0 - mt).powi(2)).sum::<f64>();
        if stt <= 0.0 {
            break;
        }
        let line = |i: usize| {
            let m = samples.iter().map(|s| s.1[i]).sum::<f64>() / n;
            let slope = samples
                .iter()
                .map(|s| (s.0 - mt) * (s.1[i] - m))
                .sum::<f64>()
                / stt;
            (m - slope * mt, slope)
        };
        let ((u0, u1), (v0, v1)) = (line(0), line(1));
        entrance_r += e1 * u0 + e2 * v0;
        axis_r = (axis_r + e1 * u1 + e2 * v1).normalize();
        let mut radii: Vec<f64> = samples.iter().map(|s| s.2).collect();
        radii.sort_by(f64::total_cmp);
        radius = Some(radii[radii.len() / 2]);
    }
    let radius = radius?;
    let shift = entrance_r - entrance;
    let lateral = (shift - axis * shift.dot(axis)).norm();
    let turn_deg = axis_r.dot(axis).clamp(-1.0, 1.0).acos().to_degrees();
    (lateral <= REFINE_MAX_SHIFT_M && turn_deg <= REFINE_MAX_TURN_DEG)
        .then_some((entrance_r, axis_r, radius))
}

/// The concha centre (on the faceplate plane), its radius, and the
/// faceplate's height above the canal entrance.
fn fit_concha(
    ear: &TriangleMesh,
    canal: &CanalCandidate,
    outward: &Vec3,
    deepest: usize,
) -> Result<(Vec3, f64, f64), EarplugError> {
    let origin = canal.entrance;
    let height = |p: &Vec3| (p - origin).dot(outward);
    let (e1, e2) = orthonormal_pair(outward);
    let sectors = 24usize;
    let mut rim = vec![f64::NEG_INFINITY; sectors];
    for p in &ear.vertices {
        let rel = p - origin;
        let (x, y) = (rel.dot(&e1), rel.dot(&e2));
        let r = x.hypot(y);
        if r < canal.radius_m || r > CANAL_SEARCH_M {
            continue;
        }
        let angle = y.atan2(x) + std::f64::consts::PI;
        let s = ((angle / (2.0 * std::f64::consts::PI) * sectors as f64) as usize).min(sectors - 1);
        rim[s] = rim[s].max(height(p));
    }
    let mut rims: Vec<f64> = rim.into_iter().filter(|h| h.is_finite()).collect();
    if rims.len() < sectors / 2 {
        return Err(EarplugError::AnatomyNotFound(
            "no concha rim around the canal entrance".into(),
        ));
    }
    rims.sort_by(f64::total_cmp);
    let face_h = rims[((rims.len() - 1) as f64 * RIM_QUANTILE) as usize].max(MIN_CONCHA_DEPTH_M);
    // The bowl: skin below the faceplate, connected to the canal, within the
    // search radius. Connected through the mesh or across gaps narrower than
    // [`BOWL_BRIDGE_M`]: an ear model in pieces (a surface soup, a canal cut
    // off by a ring the scan never saw) would otherwise give only the piece
    // the canal is on, e.g. the canal's mouth for a bowl 6-7 mm across where
    // the connected skin's is 9-14 mm.
    let in_bowl = |p: &Vec3| {
        let rel = p - origin;
        height(p) < face_h && (rel - outward * rel.dot(outward)).norm() < CANAL_SEARCH_M
    };
    let candidates: Vec<usize> = (0..ear.vertices.len())
        .filter(|&i| in_bowl(&ear.vertices[i]))
        .collect();
    let candidate_points: Vec<Vec3> = candidates.iter().map(|&i| ear.vertices[i]).collect();
    let near_index = KdTree::new(&candidate_points);
    let mut adjacency: Vec<Vec<u32>> = vec![Vec::new(); ear.vertices.len()];
    for t in &ear.triangles {
        for k in 0..3 {
            adjacency[t[k] as usize].push(t[(k + 1) % 3]);
            adjacency[t[(k + 1) % 3] as usize].push(t[k]);
        }
    }
    let mut seen = vec![false; ear.vertices.len()];
    let mut stack = vec![deepest];
    seen[deepest] = true;
    let (mut sum, mut count) = (Vec3::zeros(), 0usize);
    let mut members = Vec::new();
    let mut close = Vec::new();
    while let Some(i) = stack.pop() {
        let p = ear.vertices[i];
        if height(&p) > -canal.radius_m {
            sum += p;
            count += 1;
            members.push(p);
        }
        near_index.radius_unsorted(&p, BOWL_BRIDGE_M, &mut close);
        let bridged = close.iter().map(|n| candidates[n.index]);
        for j in adjacency[i].iter().map(|&j| j as usize).chain(bridged) {
            if !seen[j] && in_bowl(&ear.vertices[j]) {
                seen[j] = true;
                stack.push(j);
            }
        }
    }
    if count < 10 {
        return Err(EarplugError::AnatomyNotFound(
            "no concha bowl around the canal entrance".into(),
        ));
    }
    let c = sum / count as f64;
    let center = c + outward * (face_h - height(&c));
    let mut radii: Vec<f64> = members
        .iter()
        .map(|p| {
            let rel = p - center;
            (rel - outward * rel.dot(outward)).norm()
        })
        .collect();
    radii.sort_by(f64::total_cmp);
    let radius = radii[(radii.len() - 1) * 9 / 10].min(MAX_CONCHA_RADIUS_M);
    tracing::debug!(
        face_h_mm = face_h * 1e3,
        rims_mm = ?rims.iter().map(|h| (h * 1e4).round() / 10.0).collect::<Vec<_>>(),
        bowl_vertices = count,
        radius_mm = radius * 1e3,
        median_radius_mm = radii[radii.len() / 2] * 1e3,
        "concha"
    );
    Ok((center, radius, face_h))
}

/// Two unit vectors completing `n` to a right-handed orthonormal frame.
pub(crate) fn orthonormal_pair(n: &Vec3) -> (Vec3, Vec3) {
    let helper = if n.x.abs() < 0.9 {
        Vec3::x()
    } else {
        Vec3::y()
    };
    let e1 = n.cross(&helper).normalize();
    let e2 = n.cross(&e1);
    (e1, e2)
}

#[cfg(test)]
mod tests {
    #![allow(clippy::unwrap_used)]
    use super::*;

    /// A flat 19 mm sheet: under a tilted seed its deepest point is an
    /// edge, and slabs across the tilt cut it in a strip, never a ring.
    #[test]
    fn a_flat_sheet_has_no_canal() {
        let sheet = f2e_geom::testing::grid_mesh(20, 1e-3);
        let hint = EarHint {
            ear_center: Vec3::new(9.5e-3, 9.5e-3, 0.0),
            outward: Vec3::z(),
        };
        for h in [None, Some(&hint)] {
            assert!(matches!(
                detect_anatomy(&sheet, h),
                Err(EarplugError::AnatomyNotFound(_))
            ));
        }
    }
}
