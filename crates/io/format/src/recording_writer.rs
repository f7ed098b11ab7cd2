//! Writing the canonical recording layout, incrementally: the capture server
//! writes frame by frame (each file atomic and fsynced) and can store the
//! bytes a phone sent unchanged, so a replay is byte-identical.

use crate::atomic::write_atomic;
use crate::error::IoError;
use crate::imu_file::{encode_imu_rows, imu_sample_to_row};
use crate::intrinsics_file::encode_intrinsics;
use crate::joints_file::encode_joints;
use crate::recording::{Frame, ImuSample, JointSample, Recording};
use std::io::Write;
use std::path::{Path, PathBuf};

/// Writes one recording folder in the canonical layout.
#[derive(Debug)]
pub struct RecordingWriter {
    dir: PathBuf,
}

impl RecordingWriter {
    /// Creates the folder (and parents); it must not exist or be empty.
    /// Creates an empty `IMU.data` so that every recording has one.
    pub fn create(dir: &Path) -> Result<Self, IoError> {
        if dir.exists() {
            let mut entries = std::fs::read_dir(dir).map_err(|e| IoError::io(dir, e))?;
            if entries.next().is_some() {
                return Err(IoError::DestinationNotEmpty {
                    path: dir.to_path_buf(),
                });
            }
        } else {
            std::fs::create_dir_all(dir).map_err(|e| IoError::io(dir, e))?;
        }
        let w = Self {
            dir: dir.to_path_buf(),
        };
        w.append(&w.dir.join("IMU.data"), &[])?;
        Ok(w)
    }

    /// The folder being written.
    pub fn dir(&self) -> &Path {
        &self.dir
    }

    /// Stores the four files of frame `n` byte for byte (each atomic + fsync).
    pub fn write_frame_files(
        &mut self,
        n: u32,
        jpeg: &[u8],
        depth: &[u8],
        intrinsics: &[u8],
        time: &[u8],
    ) -> Result<(), IoError> {
        write_atomic(&self.dir.join(format!("image_{n}.jpeg")), jpeg)?;
        write_atomic(&self.dir.join(format!("depth_{n}.data")), depth)?;
        write_atomic(&self.dir.join(format!("intrinsic_{n}.data")), intrinsics)?;
        write_atomic(&self.dir.join(format!("time_{n}.data")), time)
    }

    /// Writes an in-memory frame canonically: the JPEG at `jpeg_quality`
    /// (1-100), float32 depth (NaN where invalid), intrinsics referred to
    /// the JPEG grid, int64 ns time. The frame must have an image.
    pub fn write_frame(&mut self, frame: &Frame, jpeg_quality: u8) -> Result<(), IoError> {
        let n = frame.index;
        let img_path = self.dir.join(format!("image_{n}.jpeg"));
        let image = frame
            .image
            .as_ref()
            .ok_or_else(|| IoError::invalid(&img_path, "the frame has no image"))?;
        let jpeg = encode_jpeg(&img_path, image, jpeg_quality)?;
        let d = &frame.depth;
        let depth_path = self.dir.join(format!("depth_{n}.data"));
        if d.depth_m.len() != d.width as usize * d.height as usize || d.width == 0 {
            return Err(IoError::invalid(
                &depth_path,
                format!(
                    "{} depths for a {}x{} map",
                    d.depth_m.len(),
                    d.width,
                    d.height
                ),
            ));
        }
        if image.width % d.width != 0
            || image.height % d.height != 0
            || image.width / d.width != image.height / d.height
        {
            return Err(IoError::invalid(
                &depth_path,
                format!(
                    "depth {}x{} is not the image {}x{} divided by an integer",
                    d.width, d.height, image.width, image.height
                ),
            ));
        }
        let depth: Vec<u8> = d.depth_m.iter().flat_map(|v| v.to_le_bytes()).collect();
        let camera = frame.camera.scaled_to(image.width, image.height);
        let intrinsics = encode_intrinsics(&camera);
        self.write_frame_files(
            n,
            &jpeg,
            &depth,
            &intrinsics,
            &frame.timestamp_ns.to_le_bytes(),
        )
    }

    /// Appends canonical binary rows to `IMU.data` (fsynced).
    pub fn append_imu_rows(&mut self, rows: &[[f64; 17]]) -> Result<(), IoError> {
        self.append(&self.dir.join("IMU.data"), &encode_imu_rows(rows))
    }

    /// Appends samples, converted to CoreMotion conventions (g, sign of gravity).
    pub fn append_imu(&mut self, samples: &[ImuSample]) -> Result<(), IoError> {
        let rows: Vec<[f64; 17]> = samples.iter().map(imu_sample_to_row).collect();
        self.append_imu_rows(&rows)
    }

    /// Appends lines to `joints.txt` (created on first use; fsynced).
    pub fn append_joints(&mut self, samples: &[JointSample]) -> Result<(), IoError> {
        self.append(
            &self.dir.join("joints.txt"),
            encode_joints(samples).as_bytes(),
        )
    }

    /// Writes `meta.json` atomically, last. `Null` writes no file.
    pub fn finish(self, meta: &serde_json::Value) -> Result<(), IoError> {
        if meta.is_null() {
            return Ok(());
        }
        let path = self.dir.join("meta.json");
        let text = serde_json::to_string_pretty(meta)
            .map_err(|e| IoError::invalid(&path, e.to_string()))?;
        write_atomic(&path, text.as_bytes())
    }

    fn append(&self, path: &Path, bytes: &[u8]) -> Result<(), IoError> {
        let mut f = std::fs::OpenOptions::new()
            .create(true)
            .append(true)
            .open(path)
            .map_err(|e| IoError::io(path, e))?;
        f.write_all(bytes).map_err(|e| IoError::io(path, e))?;
        f.sync_data().map_err(|e| IoError::io(path, e))
    }
}

/// Encodes an RGB image as JPEG.
pub fn encode_jpeg(
    path: &Path,
    image: &crate::recording::RgbImage,
    quality: u8,
) -> Result<Vec<u8>, IoError> {
    if image.rgb.len() != image.width as usize * image.height as usize * 3 {
        return Err(IoError::invalid(
            path,
            format!(
                "{} bytes for a {}x{} RGB image",
                image.rgb.len(),
                image.width,
                image.height
            ),
        ));
    }
    let mut out = Vec::new();
    let enc = image::codecs::jpeg::JpegEncoder::new_with_quality(&mut out, quality.clamp(1, 100));
    image::ImageEncoder::write_image(
        enc,
        &image.rgb,
        image.width,
        image.height,
        image::ExtendedColorType::Rgb8,
    )
    .map_err(|e| IoError::invalid(path, format!("JPEG encoding failed: {e}")))?;
    Ok(out)
}

/// Writes a whole in-memory recording canonically (JPEG quality 95);
/// `meta.raw` becomes `meta.json` when it is an object, without its lens
/// distortion when the frames were rectified at read (they are pinhole now:
/// a reader must not rectify them again).
pub fn write_recording(dir: &Path, rec: &Recording) -> Result<(), IoError> {
    let mut w = RecordingWriter::create(dir)?;
    for f in &rec.frames {
        w.write_frame(f, 95)?;
    }
    w.append_imu(&rec.imu)?;
    if let Some(j) = &rec.joints {
        w.append_joints(j)?;
    }
    let mut meta = rec.meta.raw.clone();
    if rec.meta.rectified
        && let Some(intrinsics) = meta.get_mut("intrinsics").and_then(|v| v.as_object_mut())
    {
        for key in crate::meta::LENS_DISTORTION_KEYS {
            intrinsics.remove(key);
        }
    }
    w.finish(&meta)
}
