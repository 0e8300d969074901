//! The left-right mirror of a video sprite, the one place the flip is written: the paper doubles
//! its sprites with their mirror images (Sec. VI, Table I), and everything that belongs to a
//! sprite flips with it — its pixels, its box in the frame, its anchor, its feature points and the
//! displacements of its edges.
//!
//! One coordinate convention, continuous pixel coordinates: x right, y down; pixel column `i`
//! covers `[i, i + 1)` and its centre is `i + ½`; a sprite `w` pixels wide spans `[0, w]`.
//! Mirroring about that span maps `x ↦ w − x`; so pixel column `i` ↦ `w − 1 − i` (its centre
//! `i + ½` ↦ `w − i − ½`), a box `[x, x + bw)` of a frame `W` wide ↦ `[W − x − bw, W − x)`, and a
//! displacement `(dx, dy)` ↦ `(−dx, dy)`. Flipping twice is the identity. Points measured at
//! pixel centres the OpenCV way (column `i` at `x = i`) are converted at that edge
//! ([`from_pixel_centres`], [`to_pixel_centres`]) so nothing else needs to know.

/// A left-right flip about a span `[0, width]` (a sprite's width, or a frame's for boxes).
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct Mirror {
    width: u32,
}

impl Mirror {
    /// The flip of a span `width` pixels wide.
    #[must_use]
    pub const fn new(width: u32) -> Mirror {
        Mirror { width }
    }

    /// The width of the span.
    #[must_use]
    pub const fn width(self) -> u32 {
        self.width
    }

    /// A point in continuous coordinates: `(x, y) ↦ (w − x, y)`.
    #[must_use]
    pub fn point(self, p: [f32; 2]) -> [f32; 2] {
        [self.width as f32 - p[0], p[1]]
    }

    /// Every point of a set.
    #[must_use]
    pub fn points(self, points: &[[f32; 2]]) -> Vec<[f32; 2]> {
        points.iter().map(|&p| self.point(p)).collect()
    }

    /// A sprite's body landmarks (`[x, y, presence]`, [`LANDMARKS`](crate::core::graph::LANDMARKS)
    /// of them) as its mirror image has them: each flipped, and left and right swapped
    /// ([`LANDMARK_MIRROR`](crate::core::graph::LANDMARK_MIRROR)), so the mirror's left wrist is
    /// where the original's right wrist lands. Empty unless all are given.
    #[must_use]
    pub fn landmarks(self, landmarks: &[[f32; 3]]) -> Vec<[f32; 3]> {
        use crate::core::graph::LANDMARK_MIRROR;
        if landmarks.len() != LANDMARK_MIRROR.len() {
            return Vec::new();
        }
        LANDMARK_MIRROR
            .iter()
            .map(|&j| {
                let l = landmarks[j];
                let p = self.point([l[0], l[1]]);
                [p[0], p[1], l[2]]
            })
            .collect()
    }

    /// A pixel column: `i ↦ w − 1 − i`.
    ///
    /// # Panics
    /// 1. In debug builds, if `i` is not a column of the span.
    #[must_use]
    pub fn column(self, i: usize) -> usize {
        debug_assert!(i < self.width as usize, "column {i} outside a span of {}", self.width);
        self.width as usize - 1 - i
    }

    /// The left edge of a box `[x, x + w)` inside the span: `x ↦ W − x − w`.
    #[must_use]
    pub fn box_x(self, x: i32, w: u32) -> i32 {
        self.width as i32 - x - w as i32
    }

    /// A row-major image of `channels` bytes per pixel, `width` pixels wide, flipped.
    ///
    /// # Panics
    /// 1. If `pixels.len()` is not a multiple of `width × channels`.
    #[must_use]
    pub fn image(self, pixels: &[u8], channels: usize) -> Vec<u8> {
        let row = self.width as usize * channels;
        assert!(row > 0 && pixels.len().is_multiple_of(row), "image is not {} pixels wide", self.width);
        let mut out = vec![0u8; pixels.len()];
        for (src, dst) in pixels.chunks_exact(row).zip(out.chunks_exact_mut(row)) {
            for x in 0..self.width as usize {
                let m = self.column(x);
                dst[x * channels..(x + 1) * channels].copy_from_slice(&src[m * channels..(m + 1) * channels]);
            }
        }
        out
    }
}

/// A displacement between mirrored sprites: `(dx, dy) ↦ (−dx, dy)` (the span does not matter).
#[must_use]
pub fn displacement(d: [f32; 2]) -> [f32; 2] {
    [-d[0], d[1]]
}

/// A point measured at pixel centres (column `i` at `x = i`, as OpenCV measures) in continuous
/// coordinates (`x + ½`).
#[must_use]
pub fn from_pixel_centres(p: [f32; 2]) -> [f32; 2] {
    [p[0] + 0.5, p[1] + 0.5]
}

/// The inverse of [`from_pixel_centres`].
#[must_use]
pub fn to_pixel_centres(p: [f32; 2]) -> [f32; 2] {
    [p[0] - 0.5, p[1] - 0.5]
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn pixels_boxes_and_points_agree() {
        let m = Mirror::new(10);
        // Column 2's centre (2.5) lands on column 7's centre.
        assert_eq!(m.column(2), 7);
        assert_eq!(m.point([2.5, 4.0]), [7.5, 4.0]);
        // A box [3, 7) of a 10-wide frame becomes [3, 7) mirrored: [10 − 3 − 4, 10 − 3) = [3, 7).
        assert_eq!(m.box_x(3, 4), 3);
        assert_eq!(m.box_x(0, 2), 8);
        assert_eq!(displacement([3.0, -2.0]), [-3.0, -2.0]);
        assert_eq!(to_pixel_centres(from_pixel_centres([1.0, 2.0])), [1.0, 2.0]);
    }

    #[test]
    fn image_flip() {
        let m = Mirror::new(3);
        let img = [1u8, 2, 3, 4, 5, 6];
        assert_eq!(m.image(&img, 1), vec![3, 2, 1, 6, 5, 4]);
    }
}

#[cfg(test)]
mod proptests {
    use super::*;
    use proptest::prelude::*;

    proptest! {
        #[test]
        fn flipping_twice_is_the_identity(w in 1u32..500, x in -1000.0f32..1000.0, y in -10.0f32..10.0, bx in -50i32..500, bw in 1u32..100) {
            let m = Mirror::new(w);
            let p = m.point(m.point([x, y]));
            prop_assert!((p[0] - x).abs() <= 1e-3 && p[1] == y);
            prop_assert_eq!(m.box_x(m.box_x(bx, bw), bw), bx);
            prop_assert_eq!(displacement(displacement([x, y])), [x, y]);
            let col = (x.abs() as u32 % w) as usize;
            prop_assert_eq!(m.column(m.column(col)), col);
        }

        #[test]
        fn a_mirrored_sprites_points_sit_on_the_same_pixels(w in 1u32..40, h in 1usize..10, seed in any::<u64>(), fx in 0.01f32..0.99, fy in 0.0f32..0.99, col in 0u32..40, row in 0usize..10) {
            // A sprite, a feature point inside one of its pixels; flip both: the point's pixel in
            // the mirrored sprite holds the same colour as in the original.
            let (col, row) = (col % w, row % h);
            let mut state = seed;
            let rgba: Vec<u8> = (0..w as usize * h * 4).map(|_| { state = state.wrapping_mul(6364136223846793005).wrapping_add(1442695040888963407); (state >> 56) as u8 }).collect();
            let m = Mirror::new(w);
            let flipped = m.image(&rgba, 4);
            let p = [col as f32 + fx, row as f32 + fy];
            let q = m.point(p);
            let at = |img: &[u8], x: f32, y: f32| { let i = (y.floor() as usize * w as usize + x.floor() as usize) * 4; img[i..i + 4].to_vec() };
            prop_assert_eq!(at(&rgba, p[0], p[1]), at(&flipped, q[0], q[1]));
        }

        #[test]
        fn a_mirrored_point_lands_on_the_mirrored_pixel(w in 1u32..300, col in 0u32..300, fx in 0.0f32..1.0) {
            // A point inside pixel column `col` lands inside the column the image flip moves it to.
            let col = col % w;
            let m = Mirror::new(w);
            let q = m.point([col as f32 + fx, 0.0]);
            let lands = q[0].floor() as usize;
            // On the shared edge (fx = 0) the point sits on a column boundary; either side is exact.
            prop_assert!(lands == m.column(col as usize) || (fx == 0.0 && lands == m.column(col as usize) + 1));
        }
    }
}
