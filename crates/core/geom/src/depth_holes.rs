//! Holes of a depth map: the sign that tells a phone's filtered depth from
//! its raw depth. Raw TrueDepth depth has holes inside the surface it sees
//! (the projector's shadow beside every depth edge, grazing angles, dark or
//! shiny spots); iOS's filter (`isFilteringEnabled`) grows them shut.

/// Counts the small enclosed holes of a `width x height` depth map (`NaN`,
/// `inf` or `<= 0` = no depth): 4-connected regions without depth of at
/// most `max_hole_px` pixels that touch neither the image border nor a
/// region larger than that (the background beyond range is not a hole).
/// A map whose length is not `width * height` has none.
pub fn count_enclosed_holes(
    depth_m: &[f32],
    width: usize,
    height: usize,
    max_hole_px: usize,
) -> usize {
    if depth_m.len() != width * height || width == 0 {
        return 0;
    }
    let invalid = |i: usize| !(depth_m[i].is_finite() && depth_m[i] > 0.0);
    let mut seen = vec![false; depth_m.len()];
    let mut stack = Vec::new();
    let mut holes = 0;
    for start in 0..depth_m.len() {
        if seen[start] || !invalid(start) {
            continue;
        }
        // Flood the region (4-connected), noting its size and whether it
        // reaches the border.
        seen[start] = true;
        stack.push(start);
        let (mut size, mut on_border) = (0usize, false);
        while let Some(i) = stack.pop() {
            size += 1;
            let (r, c) = (i / width, i % width);
            if r == 0 || c == 0 || r + 1 == height || c + 1 == width {
                on_border = true;
            }
            let neighbours = [
                (c > 0).then(|| i - 1),
                (c + 1 < width).then(|| i + 1),
                (r > 0).then(|| i - width),
                (r + 1 < height).then(|| i + width),
            ];
            for n in neighbours.into_iter().flatten() {
                if !seen[n] && invalid(n) {
                    seen[n] = true;
                    stack.push(n);
                }
            }
        }
        if !on_border && size <= max_hole_px {
            holes += 1;
        }
    }
    holes
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn small_enclosed_holes_are_counted_the_border_and_the_background_are_not() {
        let (w, h) = (30, 20);
        let mut d = vec![0.2f32; w * h];
        assert_eq!(count_enclosed_holes(&d, w, h, 50), 0);
        d[5 * w + 5] = f32::NAN; // a pinhole
        d[10 * w + 10] = 0.0; // a 2-pixel hole written as zeros
        d[10 * w + 11] = 0.0;
        d[12 * w + 20] = f32::INFINITY; // diagonal pixels: two holes (4-connectivity)
        d[13 * w + 21] = f32::NAN;
        d[19 * w + 3] = f32::NAN; // on the border
        assert_eq!(count_enclosed_holes(&d, w, h, 50), 4);
        // A large region (the background beyond range) is no hole.
        for r in 2..9 {
            for c in 15..25 {
                d[r * w + c] = f32::NAN;
            }
        }
        assert_eq!(count_enclosed_holes(&d, w, h, 50), 4);
        assert_eq!(count_enclosed_holes(&d, w, h, 70), 5);
        assert_eq!(count_enclosed_holes(&d, w, h + 1, 50), 0, "wrong size");
    }
}
