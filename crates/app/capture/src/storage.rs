//! Writing one scan to disk in the canonical recording layout
//! (`shared/FORMAT.md`), frame by frame, so that a crash loses at most the
//! frame in flight.
//!
//! * Each file of a frame is written to a hidden temporary name, fsynced and
//!   renamed; `time_{n}.data` is renamed last, so a frame whose time file
//!   exists has all four files complete. The folder is fsynced after the frame.
//! * `IMU.data` and `joints.txt` are appended in whole rows/lines and fsynced.
//! * `meta.json` is written (atomically) at the start with `"incomplete": true`;
//!   [`ScanWriter::finish`] replaces it, atomically and last, with the final
//!   one. A scan cut off by a disconnect or a crash therefore stays marked
//!   incomplete, and every frame fsynced before is kept.
//! * The bytes are stored exactly as the phone sent them: replaying a
//!   recording reproduces it byte for byte.
//!
//! The files go through `f2e_io`'s [`RecordingWriter`]; this type adds the
//! provisional `meta.json`, the folder fsync after each frame, the refusal of
//! duplicate frames, raw `joints.txt` text and the counters.

use std::fs::{File, OpenOptions};
use std::io::Write;
use std::path::{Path, PathBuf};

use f2e_io::{JointSample, RecordingWriter};

use crate::CaptureError;

/// Bytes of one `IMU.data` row: 17 float64.
pub const IMU_ROW_BYTES: usize = 17 * 8;

/// Counts of what a scan holds so far.
#[derive(Clone, Debug, Default, PartialEq, Eq, serde::Serialize)]
pub struct ScanCounts {
    /// Frames stored (all four files).
    pub frames: u64,
    /// IMU rows stored.
    pub imu_rows: u64,
    /// Joint log lines stored.
    pub joint_lines: u64,
    /// Payload bytes stored.
    pub bytes: u64,
}

/// An open scan folder.
#[derive(Debug)]
pub struct ScanWriter {
    dir: PathBuf,
    files: RecordingWriter,
    joints: Option<File>,
    counts: ScanCounts,
    written_frames: std::collections::BTreeSet<u32>,
}

impl ScanWriter {
    /// Creates `dir` (which must not exist yet) and writes the provisional
    /// `meta.json`: `provisional_meta` with `"incomplete": true`.
    pub fn create(
        dir: &Path,
        provisional_meta: &serde_json::Map<String, serde_json::Value>,
    ) -> Result<Self, CaptureError> {
        std::fs::create_dir(dir)
            .map_err(|e| CaptureError::io(format!("creating {}", dir.display()), e))?;
        let files = RecordingWriter::create(dir).map_err(|e| {
            CaptureError::io(
                format!("creating {}", dir.display()),
                std::io::Error::other(e.to_string()),
            )
        })?;
        let mut w = Self {
            dir: dir.to_path_buf(),
            files,
            joints: None,
            counts: ScanCounts::default(),
            written_frames: Default::default(),
        };
        w.rewrite_provisional_meta(provisional_meta)?;
        if let Some(parent) = dir.parent() {
            sync_dir(parent)?;
        }
        Ok(w)
    }

    /// Replaces the provisional `meta.json` (atomically): `meta` with
    /// `"incomplete": true`. The server calls it when the first frame fixes
    /// the depth layout, before that frame's files are stored.
    pub fn rewrite_provisional_meta(
        &mut self,
        meta: &serde_json::Map<String, serde_json::Value>,
    ) -> Result<(), CaptureError> {
        let mut meta = meta.clone();
        meta.insert("incomplete".into(), serde_json::Value::Bool(true));
        let text = pretty(&serde_json::Value::Object(meta));
        f2e_io::write_atomic(&self.dir.join("meta.json"), text.as_bytes()).map_err(io_err)
    }

    /// The scan folder.
    pub fn dir(&self) -> &Path {
        &self.dir
    }

    /// What has been stored.
    pub fn counts(&self) -> &ScanCounts {
        &self.counts
    }

    /// Stores frame `n`'s four files exactly as given. A second frame with the
    /// same `n` is refused (it would overwrite).
    pub fn write_frame_files(
        &mut self,
        n: u32,
        jpeg: &[u8],
        depth: &[u8],
        intrinsics: &[u8],
        time: &[u8],
    ) -> Result<(), CaptureError> {
        if self.written_frames.contains(&n) {
            return Err(CaptureError::Protocol(format!(
                "frame {n} was already stored"
            )));
        }
        self.files
            .write_frame_files(n, jpeg, depth, intrinsics, time)
            .map_err(io_err)?;
        sync_dir(&self.dir)?;
        self.written_frames.insert(n);
        self.counts.frames += 1;
        self.counts.bytes += (jpeg.len() + depth.len() + intrinsics.len() + time.len()) as u64;
        Ok(())
    }

    /// Appends whole IMU rows (`rows.len()` a multiple of 136 bytes) to `IMU.data`.
    pub fn append_imu_bytes(&mut self, rows: &[u8]) -> Result<(), CaptureError> {
        if !rows.len().is_multiple_of(IMU_ROW_BYTES) {
            return Err(CaptureError::Protocol(format!(
                "IMU block of {} bytes is not a whole number of 136-byte rows",
                rows.len()
            )));
        }
        let decoded: Vec<[f64; 17]> = rows
            .chunks_exact(IMU_ROW_BYTES)
            .map(|row| {
                std::array::from_fn(|k| f64::from_le_bytes(std::array::from_fn(|b| row[8 * k + b])))
            })
            .collect();
        // f64 bits survive from/to_le_bytes unchanged, so this is byte for byte.
        self.files.append_imu_rows(&decoded).map_err(io_err)?;
        self.counts.imu_rows += (rows.len() / IMU_ROW_BYTES) as u64;
        self.counts.bytes += rows.len() as u64;
        Ok(())
    }

    /// Appends joint log text (whole lines, each ending in `\n`) to `joints.txt`.
    pub fn append_joint_text(&mut self, text: &str) -> Result<(), CaptureError> {
        if !text.is_empty() && !text.ends_with('\n') {
            return Err(CaptureError::Protocol(
                "joint text must end with a newline".into(),
            ));
        }
        let file = open_append(&mut self.joints, &self.dir, "joints.txt")?;
        append_synced(file, text.as_bytes(), &self.dir.join("joints.txt"))?;
        self.counts.joint_lines += text.lines().count() as u64;
        self.counts.bytes += text.len() as u64;
        Ok(())
    }

    /// Appends one joint sample as the canonical line `t q1 .. q6`.
    pub fn append_joint_sample(
        &mut self,
        timestamp_ns: i64,
        joints_rad: &[f64; 6],
    ) -> Result<(), CaptureError> {
        self.files
            .append_joints(&[JointSample {
                timestamp_ns,
                joints_rad: *joints_rad,
            }])
            .map_err(io_err)?;
        self.counts.joint_lines += 1;
        Ok(())
    }

    /// Writes the final `meta.json` atomically, last. `final_meta_text` is
    /// stored verbatim (it must be a JSON object; the server passes the
    /// phone's own text when the phone sent one).
    pub fn finish(self, final_meta_text: &str) -> Result<ScanCounts, CaptureError> {
        if !serde_json::from_str::<serde_json::Value>(final_meta_text).is_ok_and(|v| v.is_object())
        {
            return Err(CaptureError::Protocol(
                "meta.json text is not a JSON object".into(),
            ));
        }
        f2e_io::write_atomic(&self.dir.join("meta.json"), final_meta_text.as_bytes())
            .map_err(io_err)?;
        sync_dir(&self.dir)?;
        Ok(self.counts)
    }

    /// Leaves the scan marked incomplete (the provisional `meta.json` stays).
    pub fn abandon(self) -> ScanCounts {
        self.counts
    }
}

fn io_err(e: f2e_io::IoError) -> CaptureError {
    CaptureError::io("recording files", std::io::Error::other(e.to_string()))
}

/// `serde_json` pretty text with a trailing newline.
pub fn pretty(v: &serde_json::Value) -> String {
    let mut s = serde_json::to_string_pretty(v).unwrap_or_else(|_| "{}".into());
    s.push('\n');
    s
}

fn sync_dir(dir: &Path) -> Result<(), CaptureError> {
    File::open(dir)
        .and_then(|d| d.sync_all())
        .map_err(|e| CaptureError::io(format!("syncing folder {}", dir.display()), e))
}

fn open_append<'a>(
    slot: &'a mut Option<File>,
    dir: &Path,
    name: &str,
) -> Result<&'a mut File, CaptureError> {
    if slot.is_none() {
        let path = dir.join(name);
        let f = OpenOptions::new()
            .create(true)
            .append(true)
            .open(&path)
            .map_err(|e| CaptureError::io(format!("opening {}", path.display()), e))?;
        *slot = Some(f);
    }
    slot.as_mut()
        .ok_or_else(|| CaptureError::Protocol("append file not open".into()))
}

fn append_synced(file: &mut File, bytes: &[u8], path: &Path) -> Result<(), CaptureError> {
    file.write_all(bytes)
        .and_then(|_| file.sync_data())
        .map_err(|e| CaptureError::io(format!("appending to {}", path.display()), e))
}

/// Tidies scans cut off by a crash: removes temporary files, trims a torn
/// last IMU row or joint line. Returns the folders marked incomplete.
pub fn recover_incomplete(data_dir: &Path) -> Result<Vec<PathBuf>, CaptureError> {
    let mut out = Vec::new();
    let entries = std::fs::read_dir(data_dir)
        .map_err(|e| CaptureError::io(format!("listing {}", data_dir.display()), e))?;
    for entry in entries.flatten() {
        let dir = entry.path();
        // Real folders only: a symlink in DIR could point anywhere, and
        // recovery rewrites files (it is not a scan this server wrote).
        let real_dir = entry.file_type().is_ok_and(|t| t.is_dir());
        if !real_dir || !is_marked_incomplete(&dir) {
            continue;
        }
        if let Ok(files) = std::fs::read_dir(&dir) {
            for f in files.flatten() {
                let name = f.file_name().to_string_lossy().to_string();
                if name.starts_with('.') && name.contains(".tmp") {
                    let _ = std::fs::remove_file(f.path());
                }
            }
        }
        trim_to(&dir.join("IMU.data"), |len, _| {
            len - len % IMU_ROW_BYTES as u64
        })?;
        trim_to(&dir.join("joints.txt"), |len, bytes| {
            bytes
                .iter()
                .rposition(|b| *b == b'\n')
                .map_or(0, |i| i as u64 + 1)
                .min(len)
        })?;
        declare_depth_of_cut_scan(&dir)?;
        tracing::warn!(dir = %dir.display(), "scan was cut off; kept as incomplete");
        out.push(dir);
    }
    out.sort();
    Ok(out)
}

/// A scan cut off before its `meta.json` declared the depth layout (written
/// by an older server, which declared nothing): adds the `depth` keys its
/// stored files need to read back (see [`crate::depth_layout`]).
fn declare_depth_of_cut_scan(dir: &Path) -> Result<(), CaptureError> {
    let meta_path = dir.join("meta.json");
    let Some(serde_json::Value::Object(mut meta)) = std::fs::read(&meta_path)
        .ok()
        .and_then(|b| serde_json::from_slice::<serde_json::Value>(&b).ok())
    else {
        return Ok(());
    };
    let Some((depth_len, jpeg)) = first_frame_files(dir) else {
        return Ok(());
    };
    let jpeg_size = crate::replay::jpeg_size(&jpeg);
    let Some(layout) = crate::depth_layout::infer_from_files(&meta, depth_len, jpeg_size) else {
        return Ok(());
    };
    crate::depth_layout::declare(&mut meta, &layout);
    let text = pretty(&serde_json::Value::Object(meta));
    f2e_io::write_atomic(&meta_path, text.as_bytes()).map_err(io_err)?;
    tracing::warn!(
        dir = %dir.display(),
        "meta.json declared no depth layout; added {}x{} {:?} from the stored files",
        layout.width,
        layout.height,
        layout.encoding
    );
    Ok(())
}

/// The depth file length and JPEG bytes of the lowest-numbered frame that
/// has both.
fn first_frame_files(dir: &Path) -> Option<(usize, Vec<u8>)> {
    let mut ns: Vec<u32> = std::fs::read_dir(dir)
        .ok()?
        .flatten()
        .filter_map(|e| {
            e.file_name()
                .to_str()?
                .strip_prefix("depth_")?
                .strip_suffix(".data")?
                .parse()
                .ok()
        })
        .collect();
    ns.sort_unstable();
    ns.into_iter().find_map(|n| {
        let len = std::fs::metadata(dir.join(format!("depth_{n}.data")))
            .ok()?
            .len();
        let jpeg = std::fs::read(dir.join(format!("image_{n}.jpeg"))).ok()?;
        Some((usize::try_from(len).ok()?, jpeg))
    })
}

/// Whether a folder's `meta.json` says `"incomplete": true`.
pub fn is_marked_incomplete(dir: &Path) -> bool {
    std::fs::read(dir.join("meta.json"))
        .ok()
        .and_then(|b| serde_json::from_slice::<serde_json::Value>(&b).ok())
        .and_then(|v| v.get("incomplete").and_then(serde_json::Value::as_bool))
        .unwrap_or(false)
}

fn trim_to(path: &Path, keep: impl Fn(u64, &[u8]) -> u64) -> Result<(), CaptureError> {
    let Ok(bytes) = std::fs::read(path) else {
        return Ok(());
    };
    let len = bytes.len() as u64;
    let k = keep(len, &bytes);
    if k < len {
        let f = OpenOptions::new()
            .write(true)
            .open(path)
            .map_err(|e| CaptureError::io(format!("trimming {}", path.display()), e))?;
        f.set_len(k)
            .and_then(|_| f.sync_all())
            .map_err(|e| CaptureError::io(format!("trimming {}", path.display()), e))?;
        tracing::warn!(path = %path.display(), from = len, to = k, "trimmed a torn write");
    }
    Ok(())
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn frames_rows_and_meta_land_in_the_layout() {
        let root = tempfile::tempdir().expect("tempdir");
        let dir = root.path().join("P_L_H");
        let mut w = ScanWriter::create(&dir, &serde_json::Map::new()).expect("create");
        assert!(is_marked_incomplete(&dir));
        w.write_frame_files(0, b"jpg", &[0u8; 8], &[1u8; 36], &7i64.to_le_bytes())
            .expect("frame");
        assert!(
            w.write_frame_files(0, b"jpg", &[0u8; 8], &[1u8; 36], &7i64.to_le_bytes())
                .is_err()
        );
        w.append_imu_bytes(&[0u8; 272]).expect("imu");
        assert!(w.append_imu_bytes(&[0u8; 100]).is_err());
        w.append_joint_sample(5, &[0.0; 6]).expect("joints");
        let counts = w
            .finish("{\"format\": \"fit2ear-recording/1\"}\n")
            .expect("finish");
        assert_eq!(
            (counts.frames, counts.imu_rows, counts.joint_lines),
            (1, 2, 1)
        );
        assert!(!is_marked_incomplete(&dir));
        assert_eq!(
            std::fs::read(dir.join("time_0.data")).expect("time"),
            7i64.to_le_bytes()
        );
        assert_eq!(
            std::fs::metadata(dir.join("IMU.data")).expect("imu").len(),
            272
        );
        let leftovers: Vec<_> = std::fs::read_dir(&dir)
            .expect("ls")
            .flatten()
            .filter(|e| e.file_name().to_string_lossy().contains(".tmp"))
            .collect();
        assert!(leftovers.is_empty());
    }

    #[test]
    fn an_existing_folder_is_never_reused() {
        // The server's retry on a name race relies on this error kind.
        let root = tempfile::tempdir().expect("tempdir");
        let dir = root.path().join("P_L_H");
        let _first = ScanWriter::create(&dir, &serde_json::Map::new()).expect("create");
        let second = ScanWriter::create(&dir, &serde_json::Map::new());
        assert!(matches!(
            second,
            Err(CaptureError::Io { ref source, .. }) if source.kind() == std::io::ErrorKind::AlreadyExists
        ));
    }

    #[test]
    fn recovery_trims_torn_rows_and_keeps_the_scan_incomplete() {
        let root = tempfile::tempdir().expect("tempdir");
        let dir = root.path().join("P_L_H");
        let mut w = ScanWriter::create(&dir, &serde_json::Map::new()).expect("create");
        w.append_imu_bytes(&[0u8; 136]).expect("imu");
        let _ = w.abandon();
        // Simulate a torn append and a half-written temporary file.
        std::fs::OpenOptions::new()
            .append(true)
            .open(dir.join("IMU.data"))
            .expect("open")
            .write_all(&[1u8; 50])
            .expect("torn");
        std::fs::write(dir.join(".depth_3.data.tmp77-1"), [0u8; 10]).expect("tmp");
        let found = recover_incomplete(root.path()).expect("recover");
        assert_eq!(found, vec![dir.clone()]);
        assert_eq!(
            std::fs::metadata(dir.join("IMU.data")).expect("imu").len(),
            136
        );
        assert!(!dir.join(".depth_3.data.tmp77-1").exists());
    }

    #[cfg(unix)]
    #[test]
    fn recovery_never_follows_a_symlink_out_of_the_data_folder() {
        let outside = tempfile::tempdir().expect("tempdir");
        let victim = outside.path().join("X_L_H");
        let mut w = ScanWriter::create(&victim, &serde_json::Map::new()).expect("create");
        w.append_imu_bytes(&[0u8; 136]).expect("imu");
        let _ = w.abandon();
        std::fs::OpenOptions::new()
            .append(true)
            .open(victim.join("IMU.data"))
            .expect("open")
            .write_all(&[1u8; 50])
            .expect("torn");
        let data = tempfile::tempdir().expect("tempdir");
        std::os::unix::fs::symlink(&victim, data.path().join("X_L_H")).expect("symlink");
        assert!(recover_incomplete(data.path()).expect("recover").is_empty());
        assert_eq!(
            std::fs::metadata(victim.join("IMU.data"))
                .expect("imu")
                .len(),
            186,
            "a file outside DIR was changed"
        );
    }

    #[test]
    fn recovery_declares_the_float16_depth_an_older_server_left_undeclared() {
        let root = tempfile::tempdir().expect("tempdir");
        let dir = root.path().join("P_L_H");
        let mut w = ScanWriter::create(&dir, &serde_json::Map::new()).expect("create");
        let mut jpeg = std::io::Cursor::new(Vec::new());
        image::DynamicImage::ImageRgb8(image::RgbImage::new(8, 6))
            .write_to(&mut jpeg, image::ImageFormat::Jpeg)
            .expect("jpeg");
        // 4x3 float16 0.5 m (IEEE half 0x3800), float32 intrinsics on the 8x6 grid.
        let depth: Vec<u8> = (0..12).flat_map(|_| [0x00, 0x38]).collect();
        let k: Vec<u8> = [6.0f32, 0.0, 0.0, 0.0, 6.0, 0.0, 4.0, 3.0, 1.0]
            .iter()
            .flat_map(|v| v.to_le_bytes())
            .collect();
        w.write_frame_files(0, jpeg.get_ref(), &depth, &k, &1i64.to_le_bytes())
            .expect("frame");
        let _ = w.abandon();
        let read = |d: &Path| f2e_io::read_recording(d, &f2e_io::ReadOptions::default());
        assert!(
            read(&dir).map_or(true, |r| r.frames.is_empty()),
            "an undeclared float16 frame must not read as float32"
        );
        recover_incomplete(root.path()).expect("recover");
        let rec = read(&dir).expect("reads after recovery");
        assert_eq!(rec.frames.len(), 1);
        let d = &rec.frames[0].depth;
        assert_eq!((d.width, d.height), (4, 3));
        assert!(d.depth_m.iter().all(|z| (z - 0.5).abs() < 1e-6));
        assert!(rec.meta.incomplete);
    }
}
