//! Small inline-SVG charts for the report: line plots, histograms, bar charts.

use std::fmt::Write;

/// One line of a line plot.
pub struct Series {
    /// Legend label.
    pub label: String,
    /// CSS colour.
    pub color: String,
    /// (x, y) points.
    pub points: Vec<(f64, f64)>,
}

const PAD: f64 = 48.0;

fn range(values: impl Iterator<Item = f64>) -> (f64, f64) {
    let (mut lo, mut hi) = (f64::INFINITY, f64::NEG_INFINITY);
    for v in values.filter(|v| v.is_finite()) {
        lo = lo.min(v);
        hi = hi.max(v);
    }
    if !lo.is_finite() {
        return (0.0, 1.0);
    }
    if hi - lo < 1e-12 {
        return (lo - 0.5, hi + 0.5);
    }
    (lo, hi)
}

#[allow(clippy::too_many_arguments)]
fn axes(
    s: &mut String,
    w: f64,
    h: f64,
    x: (f64, f64),
    y: (f64, f64),
    title: &str,
    xl: &str,
    yl: &str,
) {
    let _ = write!(
        s,
        "<text x=\"{:.0}\" y=\"16\" font-size=\"13\" text-anchor=\"middle\">{}</text>\
         <rect x=\"{PAD}\" y=\"{PAD}\" width=\"{:.1}\" height=\"{:.1}\" fill=\"none\" stroke=\"#999\"/>\
         <text x=\"{:.0}\" y=\"{:.0}\" font-size=\"11\" text-anchor=\"middle\">{}</text>\
         <text x=\"12\" y=\"{:.0}\" font-size=\"11\" transform=\"rotate(-90 12 {:.0})\" text-anchor=\"middle\">{}</text>",
        w / 2.0,
        super::escape(title),
        w - 2.0 * PAD,
        h - 2.0 * PAD,
        w / 2.0,
        h - 8.0,
        super::escape(xl),
        h / 2.0,
        h / 2.0,
        super::escape(yl)
    );
    for (v, px, py, anchor) in [
        (x.0, PAD, h - PAD + 14.0, "start"),
        (x.1, w - PAD, h - PAD + 14.0, "end"),
        (y.0, PAD - 4.0, h - PAD, "end"),
        (y.1, PAD - 4.0, PAD + 8.0, "end"),
    ] {
        let _ = write!(
            s,
            "<text x=\"{px:.0}\" y=\"{py:.0}\" font-size=\"10\" text-anchor=\"{anchor}\">{v:.3}</text>"
        );
    }
}

/// A line plot; with `equal_aspect` both axes use the same scale (for positions).
pub fn line_plot(
    series: &[Series],
    title: &str,
    xl: &str,
    yl: &str,
    width: u32,
    height: u32,
    equal_aspect: bool,
) -> String {
    let (w, h) = (width as f64, height as f64);
    let mut x = range(series.iter().flat_map(|s| s.points.iter().map(|p| p.0)));
    let mut y = range(series.iter().flat_map(|s| s.points.iter().map(|p| p.1)));
    let (pw, ph) = (w - 2.0 * PAD, h - 2.0 * PAD);
    if equal_aspect {
        let scale = ((x.1 - x.0) / pw).max((y.1 - y.0) / ph);
        let (cx, cy) = (0.5 * (x.0 + x.1), 0.5 * (y.0 + y.1));
        x = (cx - 0.5 * scale * pw, cx + 0.5 * scale * pw);
        y = (cy - 0.5 * scale * ph, cy + 0.5 * scale * ph);
    }
    let mut s =
        format!("<svg xmlns=\"http://www.w3.org/2000/svg\" width=\"{width}\" height=\"{height}\">");
    axes(&mut s, w, h, x, y, title, xl, yl);
    for (k, ser) in series.iter().enumerate() {
        let pts: Vec<String> = ser
            .points
            .iter()
            .filter(|p| p.0.is_finite() && p.1.is_finite())
            .map(|p| {
                format!(
                    "{:.1},{:.1}",
                    PAD + (p.0 - x.0) / (x.1 - x.0) * pw,
                    h - PAD - (p.1 - y.0) / (y.1 - y.0) * ph
                )
            })
            .collect();
        let _ = write!(
            s,
            "<polyline fill=\"none\" stroke=\"{}\" stroke-width=\"1.5\" points=\"{}\"/>\
             <text x=\"{:.0}\" y=\"{:.0}\" font-size=\"11\" fill=\"{}\">{}</text>",
            ser.color,
            pts.join(" "),
            PAD + 8.0,
            PAD + 14.0 + 14.0 * k as f64,
            ser.color,
            super::escape(&ser.label)
        );
    }
    s + "</svg>"
}

/// A histogram of `values` with 30 bins.
pub fn histogram(values: &[f64], title: &str, width: u32, height: u32) -> String {
    let (w, h) = (width as f64, height as f64);
    let x = range(values.iter().copied());
    let bins = 30usize;
    let mut counts = vec![0usize; bins];
    for v in values.iter().filter(|v| v.is_finite()) {
        let b = (((v - x.0) / (x.1 - x.0)) * bins as f64)
            .floor()
            .clamp(0.0, bins as f64 - 1.0) as usize;
        counts[b] += 1;
    }
    let cmax = counts.iter().copied().max().unwrap_or(0).max(1) as f64;
    let mut s =
        format!("<svg xmlns=\"http://www.w3.org/2000/svg\" width=\"{width}\" height=\"{height}\">");
    axes(
        &mut s,
        w,
        h,
        x,
        (0.0, cmax),
        title,
        &format!("{} values", values.len()),
        "count",
    );
    let bw = (w - 2.0 * PAD) / bins as f64;
    for (i, c) in counts.iter().enumerate() {
        let bh = *c as f64 / cmax * (h - 2.0 * PAD);
        let _ = write!(
            s,
            "<rect x=\"{:.1}\" y=\"{:.1}\" width=\"{:.1}\" height=\"{bh:.1}\" fill=\"#1f77b4\"/>",
            PAD + i as f64 * bw,
            h - PAD - bh,
            bw * 0.9
        );
    }
    s + "</svg>"
}

/// A horizontal bar chart of (label, value).
pub fn bar_chart(items: &[(String, f64)], title: &str, width: u32, height: u32) -> String {
    let vmax = items.iter().map(|i| i.1).fold(0.0f64, f64::max).max(1e-9);
    let mut s = format!(
        "<svg xmlns=\"http://www.w3.org/2000/svg\" width=\"{width}\" height=\"{height}\"><text x=\"8\" y=\"16\" font-size=\"13\">{}</text>",
        super::escape(title)
    );
    for (k, (label, v)) in items.iter().enumerate() {
        let y = 28.0 + 26.0 * k as f64;
        let bw = v / vmax * (width as f64 - 260.0);
        let _ = write!(
            s,
            "<text x=\"8\" y=\"{:.0}\" font-size=\"12\">{}</text><rect x=\"150\" y=\"{y:.0}\" width=\"{bw:.1}\" height=\"18\" fill=\"#2ca02c\"/>\
             <text x=\"{:.0}\" y=\"{:.0}\" font-size=\"12\">{v:.3}</text>",
            y + 13.0,
            super::escape(label),
            156.0 + bw,
            y + 13.0
        );
    }
    s + "</svg>"
}
