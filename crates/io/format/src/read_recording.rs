//! Reading a recording folder: every variant FORMAT.md marks *accept*,
//! converted to SI units and our frames at the boundary.
//!
//! The reader is a short pipeline of named steps: find the frame files,
//! decode each frame in parallel (depth size from the file length and the
//! JPEG, intrinsics layout and reference grid), infer the frame time unit
//! from the median spacing, then read `IMU.data` and `joints.txt`. What it
//! inferred goes to [`ReadReport`] and to `tracing`; problems that do not
//! stop the read (a frame missing a file) go to [`Recording::warnings`].

use crate::depth_file::{decode_depth, infer_depth_layout};
use crate::depth_filtering::depth_filtering_warning;
use crate::error::{IoError, read_bytes, read_text};
use crate::imu_file::{infer_accel_unit, parse_imu_file, parse_imu_time_file, sample_from_columns};
use crate::intrinsics_file::{MatrixLayout, camera_for, parse_intrinsics, reference_grid};
use crate::joints_file::parse_joints_file;
use crate::meta::{AccelUnit, DepthQuantity, LensDistortionHint, MetaHints, read_meta};
use crate::recording::{Capture, DepthMap, Frame, ImuSample, JointSample, Recording, RgbImage};
use crate::recording_name::parse_recording_name;
use crate::rectification::RectifyMaps;
use crate::time_unit::{RawTime, TimeUnit, decode_time_slots, infer_time_unit};
use f2e_geom::PinholeCamera;
use rayon::prelude::*;
use std::collections::BTreeMap;
use std::path::{Path, PathBuf};

/// Nominal frame spacing used to classify the time unit (10 Hz; 30 Hz
/// streams classify the same way).
const NOMINAL_FRAME_SPACING_S: f64 = 0.1;
/// Nominal IMU spacing (100 Hz).
const NOMINAL_IMU_SPACING_S: f64 = 0.01;
/// Nominal joint sample spacing (10 Hz).
const NOMINAL_JOINT_SPACING_S: f64 = 0.1;

/// What to read and how to treat depth.
#[derive(Clone, Debug, PartialEq)]
pub struct ReadOptions {
    /// Decode the JPEGs into [`Frame::image`] (the size is read either way).
    pub load_images: bool,
    /// Depth beyond this is invalid (NaN), metres.
    pub max_depth_m: f32,
    /// Where `meta.json` gives the lens distortion, resample each frame's
    /// depth map and colour image to the pinhole model of its intrinsics
    /// (off: frames as captured, distortion and all).
    pub rectify: bool,
}

impl Default for ReadOptions {
    fn default() -> Self {
        Self {
            load_images: true,
            max_depth_m: 1.5,
            rectify: true,
        }
    }
}

/// What the reader inferred (units, sizes, layouts) and how.
#[derive(Clone, Debug, Default, PartialEq, serde::Serialize)]
pub struct ReadReport {
    /// Unit of `time_{n}.data`.
    pub frame_time_unit: Option<TimeUnit>,
    /// Whether frame times were stored as float64 rather than int64.
    pub frame_time_float: bool,
    /// Unit of the IMU timestamps.
    pub imu_time_unit: Option<TimeUnit>,
    /// `binary` or `text`, if there is an `IMU.data`.
    pub imu_encoding: Option<String>,
    /// Where IMU times came from: `int64` or `float64` column 0, or `imu_time.data`.
    pub imu_time_source: Option<String>,
    /// Acceleration unit of `IMU.data` (`g` or `m/s^2`).
    pub accel_unit: Option<String>,
    /// Unit of the `joints.txt` timestamps.
    pub joints_time_unit: Option<TimeUnit>,
    /// Depth map size of the first frame.
    pub depth_size: Option<(u32, u32)>,
    /// JPEG size of the first frame.
    pub image_size: Option<(u32, u32)>,
    /// Intrinsics file layout of the first frame.
    pub intrinsics_layout: Option<MatrixLayout>,
    /// Reference grid of the first frame's intrinsics.
    pub intrinsics_reference: Option<(f64, f64)>,
    /// Indices of frames skipped because a file was missing.
    pub skipped_frames: Vec<u32>,
    /// One line per inference, deduplicated, in order.
    pub notes: Vec<String>,
}

impl ReadReport {
    fn note(&mut self, note: String) {
        if !self.notes.contains(&note) {
            tracing::info!("{note}");
            self.notes.push(note);
        }
    }
}

/// Reads a recording folder (any accepted variant) into SI units.
pub fn read_recording(dir: &Path, options: &ReadOptions) -> Result<Recording, IoError> {
    read_recording_with_report(dir, options).map(|(rec, _)| rec)
}

/// [`read_recording`], also returning what was inferred.
pub fn read_recording_with_report(
    dir: &Path,
    options: &ReadOptions,
) -> Result<(Recording, ReadReport), IoError> {
    let meta_dir = std::fs::metadata(dir).map_err(|e| IoError::io(dir, e))?;
    if !meta_dir.is_dir() {
        return Err(IoError::NotARecording {
            path: dir.to_path_buf(),
            reason: "not a folder".into(),
        });
    }
    let (meta, hints) = read_meta(&dir.join("meta.json"))?;
    let mut report = ReadReport::default();
    let mut rec = Recording {
        name: dir
            .file_name()
            .and_then(|n| parse_recording_name(&n.to_string_lossy())),
        meta,
        ..Default::default()
    };
    let files = find_frame_files(dir, &mut rec.warnings)?;
    let imu_path = dir.join("IMU.data");
    if files.is_empty() && !imu_path.exists() {
        return Err(IoError::NotARecording {
            path: dir.to_path_buf(),
            reason: "no depth_{n}.data, image_{n}.jpeg or IMU.data files".into(),
        });
    }
    let complete = complete_frames(files, &mut rec.warnings, &mut report);
    rec.frames = read_frames(&complete, options, &hints, &mut report, &mut rec.warnings)?;
    rec.meta.rectified =
        options.rectify && hints.lens_distortion.is_some() && !rec.frames.is_empty();
    if let Some(w) = depth_filtering_warning(&rec.frames, rec.meta.depth_filtered) {
        rec.warnings.push(w);
    }
    rec.imu = read_imu(
        &imu_path,
        &dir.join("imu_time.data"),
        &hints,
        &mut report,
        &mut rec.warnings,
    )?;
    let joints_path = dir.join("joints.txt");
    if joints_path.exists() {
        rec.joints = Some(read_joints(&joints_path, &hints, &mut report)?);
    } else if rec
        .name
        .as_ref()
        .is_some_and(|n| n.capture == Capture::Robot)
    {
        rec.warnings
            .push("robot recording without joints.txt".into());
    }
    for w in &rec.warnings {
        tracing::warn!("{}: {w}", dir.display());
    }
    Ok((rec, report))
}

/// The four files of one frame, as found.
#[derive(Clone, Debug, Default)]
struct FrameFiles {
    image: Option<PathBuf>,
    depth: Option<PathBuf>,
    intrinsics: Option<PathBuf>,
    time: Option<PathBuf>,
}

/// Splits `depth_007.data` into (`depth`, 7).
fn frame_file_kind(name: &str) -> Option<(&'static str, u32)> {
    let (stem, ext) = name.rsplit_once('.')?;
    let (prefix, digits) = stem.rsplit_once('_')?;
    if digits.is_empty() || !digits.bytes().all(|b| b.is_ascii_digit()) {
        return None;
    }
    let n: u32 = digits.parse().ok()?;
    let kind = match (prefix, ext.to_ascii_lowercase().as_str()) {
        ("image", "jpeg" | "jpg") => "image",
        ("depth", "data") => "depth",
        ("intrinsic", "data") => "intrinsics",
        ("time", "data") => "time",
        _ => return None,
    };
    Some((kind, n))
}

fn find_frame_files(
    dir: &Path,
    warnings: &mut Vec<String>,
) -> Result<BTreeMap<u32, FrameFiles>, IoError> {
    let mut map: BTreeMap<u32, FrameFiles> = BTreeMap::new();
    let entries = std::fs::read_dir(dir).map_err(|e| IoError::io(dir, e))?;
    let mut names: Vec<String> = Vec::new();
    for entry in entries {
        let entry = entry.map_err(|e| IoError::io(dir, e))?;
        names.push(entry.file_name().to_string_lossy().into_owned());
    }
    names.sort();
    for name in names {
        let Some((kind, n)) = frame_file_kind(&name) else {
            continue;
        };
        let f = map.entry(n).or_default();
        let slot = match kind {
            "image" => &mut f.image,
            "depth" => &mut f.depth,
            "intrinsics" => &mut f.intrinsics,
            _ => &mut f.time,
        };
        if let Some(prev) = slot {
            warnings.push(format!(
                "frame {n}: both {} and {name} exist; using the first",
                prev.file_name()
                    .map(|s| s.to_string_lossy().into_owned())
                    .unwrap_or_default()
            ));
        } else {
            *slot = Some(dir.join(&name));
        }
    }
    Ok(map)
}

/// A frame with all four files.
struct CompleteFrame {
    index: u32,
    image: PathBuf,
    depth: PathBuf,
    intrinsics: PathBuf,
    time: PathBuf,
}

fn complete_frames(
    files: BTreeMap<u32, FrameFiles>,
    warnings: &mut Vec<String>,
    report: &mut ReadReport,
) -> Vec<CompleteFrame> {
    let mut out = Vec::with_capacity(files.len());
    for (index, f) in files {
        match (f.image, f.depth, f.intrinsics, f.time) {
            (Some(image), Some(depth), Some(intrinsics), Some(time)) => out.push(CompleteFrame {
                index,
                image,
                depth,
                intrinsics,
                time,
            }),
            (image, depth, intrinsics, time) => {
                let missing: Vec<&str> = [
                    (image.is_none(), "image_{n}.jpeg"),
                    (depth.is_none(), "depth_{n}.data"),
                    (intrinsics.is_none(), "intrinsic_{n}.data"),
                    (time.is_none(), "time_{n}.data"),
                ]
                .iter()
                .filter(|(m, _)| *m)
                .map(|(_, s)| *s)
                .collect();
                warnings.push(format!(
                    "frame {index} skipped: missing {}",
                    missing.join(", ").replace("{n}", &index.to_string())
                ));
                report.skipped_frames.push(index);
            }
        }
    }
    out
}

/// One frame decoded, before its time unit is known.
struct DecodedFrame {
    index: u32,
    time_slot: [u8; 8],
    camera: PinholeCamera,
    depth: DepthMap,
    image: Option<RgbImage>,
    image_size: (u32, u32),
    layout: MatrixLayout,
    reference: (f64, f64),
    notes: Vec<String>,
}

/// Decodes every complete frame. A frame whose files are damaged (a
/// truncated or empty depth map, unreadable intrinsics, a corrupt JPEG, as a
/// capture app that stopped mid-write leaves them) is skipped with a warning
/// that names the file and what is wrong, as a frame with a missing file is;
/// if no frame decodes, the first frame's error is the error.
fn read_frames(
    frames: &[CompleteFrame],
    options: &ReadOptions,
    hints: &MetaHints,
    report: &mut ReadReport,
    warnings: &mut Vec<String>,
) -> Result<Vec<Frame>, IoError> {
    let results: Vec<Result<DecodedFrame, IoError>> = frames
        .par_iter()
        .map(|f| decode_frame(f, options, hints))
        .collect();
    let mut decoded: Vec<DecodedFrame> = Vec::with_capacity(results.len());
    let mut first_error = None;
    for (f, r) in frames.iter().zip(results) {
        match r {
            Ok(d) => decoded.push(d),
            Err(e) => {
                warnings.push(format!("frame {} skipped: {e}", f.index));
                report.skipped_frames.push(f.index);
                first_error.get_or_insert(e);
            }
        }
    }
    if decoded.is_empty()
        && let Some(e) = first_error
    {
        return Err(e);
    }
    if let Some(hint) = hints.lens_distortion.as_ref().filter(|_| options.rectify) {
        rectify_frames(hint, frames, &mut decoded)?;
    }
    if let Some(first) = decoded.first() {
        report.depth_size = Some((first.depth.width, first.depth.height));
        report.image_size = Some(first.image_size);
        report.intrinsics_layout = Some(first.layout);
        report.intrinsics_reference = Some(first.reference);
    }
    for d in &decoded {
        for n in &d.notes {
            report.note(n.clone());
        }
    }
    let slots: Vec<[u8; 8]> = decoded.iter().map(|d| d.time_slot).collect();
    let (times, is_float) = decode_time_slots(&slots);
    report.frame_time_float = is_float;
    if decoded.is_empty() {
        return Ok(Vec::new());
    }
    let unit = match hints.time_unit {
        Some(u) => u,
        None => {
            let u = infer_time_unit(&times, NOMINAL_FRAME_SPACING_S);
            report.note(format!(
                "frame timestamps: unit {} inferred from the median spacing{}",
                u.name(),
                if is_float { " (stored as float64)" } else { "" }
            ));
            u
        }
    };
    report.frame_time_unit = Some(unit);
    let mut out = Vec::with_capacity(decoded.len());
    for (d, t) in decoded.into_iter().zip(times) {
        let path = &frames
            .iter()
            .find(|f| f.index == d.index)
            .map(|f| f.time.clone())
            .unwrap_or_default();
        let timestamp_ns = t.to_ns(unit).ok_or_else(|| {
            IoError::malformed(
                path,
                format!("timestamp {t:?} overflows in {}", unit.name()),
            )
        })?;
        out.push(Frame {
            index: d.index,
            timestamp_ns,
            camera: d.camera,
            depth: d.depth,
            image: d.image,
        });
    }
    out.sort_by_key(|f| (f.timestamp_ns, f.index));
    if let Some(w) = out
        .windows(2)
        .find(|w| w[0].timestamp_ns == w[1].timestamp_ns)
    {
        let path = frames
            .iter()
            .find(|f| f.index == w[1].index)
            .map(|f| f.time.clone())
            .unwrap_or_default();
        return Err(IoError::malformed(
            &path,
            format!(
                "duplicate timestamp {} ns: frames {} and {} were taken at the same time",
                w[0].timestamp_ns, w[0].index, w[1].index
            ),
        ));
    }
    Ok(out)
}

/// Rectifies the decoded frames with `meta.json`'s lens distortion: the maps
/// first (one per reference grid and image size), then every frame in
/// parallel. A distortion that fits no frame's grid is the recording's error.
fn rectify_frames(
    hint: &LensDistortionHint,
    frames: &[CompleteFrame],
    decoded: &mut [DecodedFrame],
) -> Result<(), IoError> {
    let meta_path = frames
        .first()
        .and_then(|f| f.intrinsics.parent())
        .map(|d| d.join("meta.json"))
        .unwrap_or_default();
    let needs = decoded.iter().flat_map(|d| {
        let depth = (d.reference, d.depth.width, d.depth.height);
        let image = d
            .image
            .as_ref()
            .map(|im| (d.reference, im.width, im.height));
        std::iter::once(depth).chain(image)
    });
    let maps = RectifyMaps::build(hint, needs).map_err(|m| IoError::malformed(&meta_path, m))?;
    decoded
        .par_iter_mut()
        .map(|d| {
            let note = maps.rectify(d.reference, &mut d.depth, d.image.as_mut())?;
            d.notes.push(note);
            Ok(())
        })
        .collect::<Result<(), String>>()
        .map_err(|m| IoError::malformed(&meta_path, m))
}

fn decode_frame(
    f: &CompleteFrame,
    options: &ReadOptions,
    hints: &MetaHints,
) -> Result<DecodedFrame, IoError> {
    let mut notes = Vec::new();
    let (image, image_size) = read_image(&f.image, options.load_images)?;
    let depth_bytes = read_bytes(&f.depth)?;
    let (layout, note) = infer_depth_layout(depth_bytes.len(), Some(image_size), hints)
        .map_err(|m| IoError::malformed(&f.depth, m))?;
    notes.extend(note);
    let quantity = hints.depth_quantity.unwrap_or(DepthQuantity::DepthM);
    let depth_m = decode_depth(&depth_bytes, layout.encoding, quantity, options.max_depth_m);
    let depth = DepthMap {
        width: layout.width,
        height: layout.height,
        depth_m,
    };
    let intr_bytes = read_bytes(&f.intrinsics)?;
    let raw = parse_intrinsics(&intr_bytes).map_err(|m| IoError::malformed(&f.intrinsics, m))?;
    let mut depth = depth;
    if hints.depth_size.is_none() && transposed(&raw, &depth) {
        // Same pixel count, other orientation: the principal point says the
        // depth map is in the sensor's landscape (or portrait) orientation.
        std::mem::swap(&mut depth.width, &mut depth.height);
        notes.push(format!(
            "depth {}x{} is in the other orientation than the {}x{} image (from the principal point)",
            depth.width, depth.height, image_size.0, image_size.1
        ));
    }
    if raw.layout != MatrixLayout::ColumnMajor36 {
        notes.push(format!("intrinsics stored as {:?}", raw.layout));
    }
    let depth_size = (depth.width, depth.height);
    let (reference, how) = reference_grid(
        &raw,
        depth_size,
        Some(image_size),
        hints.intrinsics_reference,
    );
    if (reference.0, reference.1) != (image_size.0 as f64, image_size.1 as f64) {
        notes.push(format!(
            "intrinsics referred to a {}x{} grid ({how})",
            reference.0, reference.1
        ));
    }
    let camera = camera_for(&raw, reference, depth_size)
        .map_err(|m| IoError::malformed(&f.intrinsics, m))?;
    let time_bytes = read_bytes(&f.time)?;
    let time_slot: [u8; 8] = time_bytes.as_slice().try_into().map_err(|_| {
        IoError::malformed(
            &f.time,
            format!("{} bytes; expected 8 (one int64)", time_bytes.len()),
        )
    })?;
    Ok(DecodedFrame {
        index: f.index,
        time_slot,
        camera,
        depth,
        image,
        image_size,
        layout: raw.layout,
        reference,
        notes,
    })
}

/// Whether the principal point says the grid is transposed with respect to
/// `depth` (a centred principal point has `cx / cy` = `width / height`).
fn transposed(raw: &crate::intrinsics_file::RawIntrinsics, depth: &DepthMap) -> bool {
    depth.width != depth.height && (raw.cx > raw.cy) != (depth.width > depth.height)
}

fn read_image(path: &Path, decode: bool) -> Result<(Option<RgbImage>, (u32, u32)), IoError> {
    let bad = |e: image::ImageError| IoError::malformed(path, format!("unreadable JPEG: {e}"));
    if decode {
        let bytes = read_bytes(path)?;
        let img = image::load_from_memory_with_format(&bytes, image::ImageFormat::Jpeg)
            .map_err(bad)?
            .to_rgb8();
        let (w, h) = img.dimensions();
        Ok((
            Some(RgbImage {
                width: w,
                height: h,
                rgb: img.into_raw(),
            }),
            (w, h),
        ))
    } else {
        let reader = image::ImageReader::open(path).map_err(|e| IoError::io(path, e))?;
        let mut reader = reader;
        reader.set_format(image::ImageFormat::Jpeg);
        let (w, h) = reader.into_dimensions().map_err(bad)?;
        Ok((None, (w, h)))
    }
}

fn read_imu(
    path: &Path,
    time_path: &Path,
    hints: &MetaHints,
    report: &mut ReadReport,
    warnings: &mut Vec<String>,
) -> Result<Vec<ImuSample>, IoError> {
    if !path.exists() {
        warnings.push("no IMU.data".into());
        return Ok(Vec::new());
    }
    let bytes = read_bytes(path)?;
    let mut raw = parse_imu_file(path, &bytes, hints.imu_text)?;
    report.imu_encoding = Some(if raw.text { "text" } else { "binary" }.into());
    let mut source = if raw.float_time_column {
        "float64 column 0"
    } else {
        "int64 column 0"
    };
    let mut times_path = path;
    if time_path.exists() {
        raw.times = parse_imu_time_file(time_path, &read_bytes(time_path)?, raw.values.len())?;
        source = "imu_time.data";
        times_path = time_path;
        report.note("IMU timestamps from imu_time.data".into());
    }
    report.imu_time_source = Some(source.into());
    let accel = match hints.accel_unit {
        Some(a) => a,
        None => {
            let a = infer_accel_unit(&raw.values);
            if a != AccelUnit::G {
                report.note(format!(
                    "IMU acceleration in {} (mean magnitude about 9.8)",
                    a.name()
                ));
            }
            a
        }
    };
    report.accel_unit = Some(accel.name().into());
    if raw.values.is_empty() {
        return Ok(Vec::new());
    }
    let unit = match hints.imu_time_unit {
        Some(u) => u,
        None => {
            let u = infer_time_unit(&raw.times, NOMINAL_IMU_SPACING_S);
            report.note(format!(
                "IMU timestamps: unit {} inferred from the median spacing",
                u.name()
            ));
            u
        }
    };
    report.imu_time_unit = Some(unit);
    let mut out = Vec::with_capacity(raw.values.len());
    for (r, (t, v)) in raw.times.iter().zip(&raw.values).enumerate() {
        let t_ns = t.to_ns(unit).ok_or_else(|| {
            IoError::malformed(times_path, format!("row {}: timestamp overflows", r + 1))
        })?;
        if let Some(prev) = out.last().map(|s: &ImuSample| s.timestamp_ns)
            && t_ns <= prev
        {
            return Err(IoError::malformed(
                times_path,
                format!(
                    "row {}: timestamp {t_ns} ns is not after the previous one ({prev} ns); IMU rows must be strictly increasing",
                    r + 1
                ),
            ));
        }
        out.push(sample_from_columns(t_ns, v, accel, hints.gyro_in_degrees));
    }
    Ok(out)
}

fn read_joints(
    path: &Path,
    hints: &MetaHints,
    report: &mut ReadReport,
) -> Result<Vec<JointSample>, IoError> {
    let rows = parse_joints_file(path, &read_text(path)?)?;
    if rows.is_empty() {
        return Ok(Vec::new());
    }
    let times: Vec<RawTime> = rows.iter().map(|r| r.0).collect();
    let unit = match hints.joints_time_unit {
        Some(u) => u,
        None => {
            let u = infer_time_unit(&times, NOMINAL_JOINT_SPACING_S);
            report.note(format!(
                "joint timestamps: unit {} inferred from the median spacing",
                u.name()
            ));
            u
        }
    };
    report.joints_time_unit = Some(unit);
    let mut out: Vec<JointSample> = Vec::with_capacity(rows.len());
    for (i, (t, q)) in rows.into_iter().enumerate() {
        let t_ns = t.to_ns(unit).ok_or_else(|| {
            IoError::malformed(path, format!("sample {}: timestamp overflows", i + 1))
        })?;
        if let Some(prev) = out.last()
            && t_ns <= prev.timestamp_ns
        {
            return Err(IoError::malformed(
                path,
                format!(
                    "sample {}: timestamp {t_ns} ns is not after the previous one",
                    i + 1
                ),
            ));
        }
        out.push(JointSample {
            timestamp_ns: t_ns,
            joints_rad: q,
        });
    }
    Ok(out)
}
