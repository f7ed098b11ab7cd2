//! One depth layout per scan, and a `meta.json` that says what it is.
//!
//! A scan's depth encoding and size are fixed by its `meta.json` (the
//! phone's `meta_json`/`meta`, keys `depth.width`, `depth.height`,
//! `depth.encoding`) where it declares them, and otherwise by the scan's
//! first stored frame. A later frame with another encoding or size is
//! refused: a recording holds one layout, or readers cannot size its files.
//!
//! The stored `meta.json` must let `f2e_io` read the depth files as they were
//! sent. The server's own metadata (no `meta_json`) always gets the `depth`
//! keys. The phone's verbatim `meta_json` text is kept as it is when the
//! reader already infers the stored layout from it (so a replay stays byte
//! for byte); otherwise the missing `depth` keys are added to it.

use serde_json::{Map, Value};

use crate::CaptureError;
use crate::protocol::{DepthEncoding, DepthLayout};

/// What a `meta.json` declares about the depth files.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
pub struct DeclaredDepth {
    /// `depth.width` and `depth.height` (both, or neither).
    pub size: Option<(u32, u32)>,
    /// `depth.encoding` as a sample type (`fdis`/`hdis` disparity counts as
    /// float32/float16 samples: only the bytes matter here).
    pub encoding: Option<DepthEncoding>,
}

impl DeclaredDepth {
    /// Reads the `depth` keys of a `meta.json` object. Values a reader would
    /// refuse (an unknown encoding, a zero or huge size) are an error.
    pub fn from_meta(meta: &Map<String, Value>) -> Result<Self, CaptureError> {
        let bad = |m: String| Err(CaptureError::Protocol(format!("meta.json: {m}")));
        let Some(depth) = meta.get("depth") else {
            return Ok(Self::default());
        };
        let Some(depth) = depth.as_object() else {
            return bad("depth must be an object".into());
        };
        let side = |k: &str| depth.get(k).and_then(Value::as_u64);
        let size = match (side("width"), side("height")) {
            (Some(w), Some(h)) if (1..=65536).contains(&w) && (1..=65536).contains(&h) => {
                Some((w as u32, h as u32))
            }
            (Some(w), Some(h)) => return bad(format!("depth size {w}x{h} is not usable")),
            _ => None,
        };
        let encoding = match depth.get("encoding") {
            None => None,
            Some(v) => match v.as_str().map(str::to_ascii_lowercase).as_deref() {
                Some("float32" | "fdep" | "fdis") => Some(DepthEncoding::Float32),
                Some("float16" | "hdep" | "hdis") => Some(DepthEncoding::Float16),
                _ => {
                    return bad(format!(
                        "unknown depth.encoding {v} (use \"float32\" or \"float16\")"
                    ));
                }
            },
        };
        Ok(Self { size, encoding })
    }

    /// Whether the declaration leaves nothing to infer.
    pub fn is_complete(&self) -> bool {
        self.size.is_some() && self.encoding.is_some()
    }

    /// The declaration as `f2e_io`'s reader hints.
    fn hints(&self) -> f2e_io::meta::MetaHints {
        f2e_io::meta::MetaHints {
            depth_size: self.size,
            depth_encoding: self.encoding.map(to_io),
            ..Default::default()
        }
    }
}

fn to_io(e: DepthEncoding) -> f2e_io::meta::DepthEncoding {
    match e {
        DepthEncoding::Float32 => f2e_io::meta::DepthEncoding::Float32,
        DepthEncoding::Float16 => f2e_io::meta::DepthEncoding::Float16,
    }
}

fn name(e: DepthEncoding) -> &'static str {
    match e {
        DepthEncoding::Float32 => "float32",
        DepthEncoding::Float16 => "float16",
    }
}

/// A scan's depth layout: what its metadata declares and what its first
/// frame fixed.
#[derive(Clone, Copy, Debug, Default)]
pub struct ScanDepth {
    /// From the scan's `meta.json`.
    pub declared: DeclaredDepth,
    /// Fixed by the first accepted frame.
    pub layout: Option<DepthLayout>,
}

impl ScanDepth {
    /// Accepts frame `n`'s layout, or says why it does not belong to this
    /// scan. Returns true when this frame fixed the scan's layout.
    pub fn accept(&mut self, n: u32, frame: DepthLayout) -> Result<bool, CaptureError> {
        let refuse = |what: &str, got: String, want: String, by: &str| {
            Err(CaptureError::Protocol(format!(
                "frame {n}: depth {what} {got} differs from the scan's {want} (fixed by {by}); \
                 a scan keeps one depth encoding and size: start a new scan to change them"
            )))
        };
        if let Some(l) = self.layout {
            if l.encoding != frame.encoding {
                return refuse(
                    "encoding",
                    name(frame.encoding).into(),
                    name(l.encoding).into(),
                    "its first frame",
                );
            }
            if (l.width, l.height) != (frame.width, frame.height) {
                return refuse(
                    "size",
                    format!("{}x{}", frame.width, frame.height),
                    format!("{}x{}", l.width, l.height),
                    "its first frame",
                );
            }
            return Ok(false);
        }
        if let Some(e) = self.declared.encoding
            && e != frame.encoding
        {
            return refuse(
                "encoding",
                name(frame.encoding).into(),
                name(e).into(),
                "meta.json",
            );
        }
        if let Some((w, h)) = self.declared.size
            && (w, h) != (frame.width, frame.height)
        {
            return refuse(
                "size",
                format!("{}x{}", frame.width, frame.height),
                format!("{w}x{h}"),
                "meta.json",
            );
        }
        self.layout = Some(frame);
        Ok(true)
    }
}

/// Whether `f2e_io`'s reader, given `declared`, reads a depth file of
/// `depth_len` bytes next to a JPEG of `jpeg_size` as `layout`.
pub fn reader_infers(
    declared: &DeclaredDepth,
    layout: &DepthLayout,
    depth_len: usize,
    jpeg_size: Option<(u32, u32)>,
) -> bool {
    f2e_io::depth_file::infer_depth_layout(depth_len, jpeg_size, &declared.hints()).is_ok_and(
        |(l, _)| {
            (l.width, l.height, l.encoding) == (layout.width, layout.height, to_io(layout.encoding))
        },
    )
}

/// Adds the `depth` keys `meta` lacks for `layout` (width, height, encoding
/// and, with an added encoding, `unit: "m"`); keys already there are kept.
/// Returns whether anything was added.
pub fn declare(meta: &mut Map<String, Value>, layout: &DepthLayout) -> bool {
    let depth = meta
        .entry("depth")
        .or_insert_with(|| Value::Object(Map::new()));
    if !depth.is_object() {
        *depth = Value::Object(Map::new());
    }
    let Some(d) = depth.as_object_mut() else {
        return false;
    };
    let mut added = false;
    if !(d.contains_key("width") && d.contains_key("height")) {
        d.insert("width".into(), layout.width.into());
        d.insert("height".into(), layout.height.into());
        added = true;
    }
    if !d.contains_key("encoding") {
        d.insert("encoding".into(), name(layout.encoding).into());
        if !d.contains_key("unit") {
            d.insert("unit".into(), "m".into());
        }
        added = true;
    }
    added
}

/// The scan's `meta.json` as it will be written: the phone's verbatim text
/// while that stays right, else the object.
#[derive(Clone, Debug)]
pub struct ScanMeta {
    /// The metadata object.
    pub map: Map<String, Value>,
    /// The phone's `meta_json` text, stored verbatim unless amended.
    pub text: Option<String>,
    /// The provisional `meta.json` on disk is out of date (rewrite it before
    /// the next frame's files).
    pub provisional_stale: bool,
}

impl ScanMeta {
    /// Brings the metadata in line with the layout the first frame fixed.
    pub fn first_frame(
        &mut self,
        declared: &DeclaredDepth,
        layout: &DepthLayout,
        depth_len: usize,
        jpeg_size: Option<(u32, u32)>,
    ) {
        if self.text.is_some() && reader_infers(declared, layout, depth_len, jpeg_size) {
            return;
        }
        if declare(&mut self.map, layout) {
            self.text = None;
            self.provisional_stale = true;
        }
    }

    /// The final `meta.json` text.
    pub fn final_text(&self) -> String {
        self.text
            .clone()
            .unwrap_or_else(|| crate::storage::pretty(&Value::Object(self.map.clone())))
    }
}

/// For a scan cut off before this server version declared its depth: works
/// the layout out from a stored depth file's length and its JPEG's size, and
/// returns the layout to declare, or None when the `meta.json` already lets
/// the reader read the file or nothing fits. The candidates are the JPEG's
/// size divided by an integer factor, as float32 or float16; the two never
/// both fit (that would need `k'² = 2k²` for integer factors `k`, `k'`).
pub fn infer_from_files(
    meta: &Map<String, Value>,
    depth_len: usize,
    jpeg_size: Option<(u32, u32)>,
) -> Option<DepthLayout> {
    let declared = DeclaredDepth::from_meta(meta).ok()?;
    if declared.is_complete() {
        return None;
    }
    let (w, h) = jpeg_size?;
    let fits: Vec<DepthLayout> = [DepthEncoding::Float32, DepthEncoding::Float16]
        .into_iter()
        .filter(|e| declared.encoding.is_none_or(|d| d == *e))
        .filter(|e| depth_len.is_multiple_of(e.bytes_per_pixel()))
        .filter_map(|e| {
            let px = depth_len / e.bytes_per_pixel();
            let (width, height) = (1..=16u32)
                .filter(|k| w % k == 0 && h % k == 0)
                .map(|k| (w / k, h / k))
                .find(|(dw, dh)| *dw as usize * *dh as usize == px)
                .filter(|s| declared.size.is_none_or(|d| d == *s))?;
            Some(DepthLayout {
                width,
                height,
                encoding: e,
            })
        })
        .collect();
    let [layout] = fits.as_slice() else {
        return None;
    };
    (!reader_infers(&declared, layout, depth_len, jpeg_size)).then_some(*layout)
}

#[cfg(test)]
mod tests {
    use super::*;

    fn layout(width: u32, height: u32, encoding: DepthEncoding) -> DepthLayout {
        DepthLayout {
            width,
            height,
            encoding,
        }
    }

    fn obj(v: Value) -> Map<String, Value> {
        v.as_object().cloned().unwrap_or_default()
    }

    #[test]
    fn the_first_frame_fixes_the_layout_and_later_ones_must_match() {
        let mut s = ScanDepth::default();
        assert!(
            s.accept(0, layout(4, 3, DepthEncoding::Float16))
                .is_ok_and(|f| f)
        );
        assert!(
            s.accept(1, layout(4, 3, DepthEncoding::Float16))
                .is_ok_and(|f| !f)
        );
        let e = s
            .accept(2, layout(4, 3, DepthEncoding::Float32))
            .unwrap_err()
            .to_string();
        assert!(
            e.contains("encoding float32") && e.contains("float16"),
            "{e}"
        );
        let e = s
            .accept(3, layout(8, 6, DepthEncoding::Float16))
            .unwrap_err()
            .to_string();
        assert!(e.contains("size 8x6") && e.contains("4x3"), "{e}");
    }

    #[test]
    fn a_declaration_fixes_the_layout_before_any_frame() {
        let declared = DeclaredDepth::from_meta(&obj(
            serde_json::json!({"depth": {"width": 4, "height": 3, "encoding": "hdep"}}),
        ))
        .expect("valid");
        assert_eq!(declared.encoding, Some(DepthEncoding::Float16));
        let mut s = ScanDepth {
            declared,
            layout: None,
        };
        let e = s
            .accept(0, layout(4, 3, DepthEncoding::Float32))
            .unwrap_err()
            .to_string();
        assert!(e.contains("meta.json"), "{e}");
        assert!(s.accept(0, layout(8, 6, DepthEncoding::Float16)).is_err());
        assert!(s.accept(0, layout(4, 3, DepthEncoding::Float16)).is_ok());
        assert!(
            DeclaredDepth::from_meta(&obj(serde_json::json!({"depth": {"encoding": "int8"}})))
                .is_err()
        );
        assert!(
            DeclaredDepth::from_meta(&obj(
                serde_json::json!({"depth": {"width": 0, "height": 3}})
            ))
            .is_err()
        );
    }

    #[test]
    fn verbatim_text_is_kept_only_when_the_reader_infers_the_layout() {
        // float32 at the JPEG size: the reader's default, nothing to add.
        let mut m = ScanMeta {
            map: obj(serde_json::json!({"device": "x"})),
            text: Some("{\"device\": \"x\"}".into()),
            provisional_stale: false,
        };
        let l32 = layout(8, 6, DepthEncoding::Float32);
        m.first_frame(&DeclaredDepth::default(), &l32, 8 * 6 * 4, Some((8, 6)));
        assert_eq!(m.final_text(), "{\"device\": \"x\"}");
        assert!(!m.provisional_stale);
        // float16: the reader would assume float32, so the keys are added.
        let l16 = layout(4, 3, DepthEncoding::Float16);
        m.first_frame(&DeclaredDepth::default(), &l16, 4 * 3 * 2, Some((8, 6)));
        assert!(m.provisional_stale && m.text.is_none());
        let v: Value = serde_json::from_str(&m.final_text()).expect("json");
        assert_eq!(
            v,
            serde_json::json!({"device": "x", "depth": {"width": 4, "height": 3, "encoding": "float16", "unit": "m"}})
        );
    }

    #[test]
    fn declare_keeps_what_is_there() {
        let mut m = obj(serde_json::json!({"depth": {"encoding": "hdis"}}));
        assert!(declare(&mut m, &layout(4, 3, DepthEncoding::Float16)));
        assert_eq!(
            Value::Object(m.clone()),
            serde_json::json!({"depth": {"encoding": "hdis", "width": 4, "height": 3}})
        );
        assert!(!declare(&mut m, &layout(4, 3, DepthEncoding::Float16)));
    }

    #[test]
    fn files_of_an_undeclared_scan_give_their_layout() {
        let none = Map::new();
        // 8x6 JPEG, 24 bytes: only float16 4x3 fits.
        assert_eq!(
            infer_from_files(&none, 24, Some((8, 6))),
            Some(layout(4, 3, DepthEncoding::Float16))
        );
        // 640x480 float16 (the TrueDepth `hdep` default).
        assert_eq!(
            infer_from_files(&none, 640 * 480 * 2, Some((640, 480))),
            Some(layout(640, 480, DepthEncoding::Float16))
        );
        // float32 at the JPEG size is what the reader assumes: nothing to add.
        assert_eq!(infer_from_files(&none, 8 * 6 * 4, Some((8, 6))), None);
        // Nothing fits.
        assert_eq!(infer_from_files(&none, 7, Some((8, 6))), None);
    }
}
