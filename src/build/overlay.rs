//! Burned-in overlays (a frame counter, a caption, a channel bug that comes and goes) told apart
//! from the figure on the classic path, beyond the paper (issue 10).
//!
//! An overlay that never changes is part of the clip-median background and never differs from
//! it. One that appears, counts or fades does differ, and the difference mask cuts it out beside
//! the figure. What gives it away is that it is drawn on the screen, not filmed: while it shows,
//! its strokes' edges stay on the same pixels frame after frame. Its colours do not (compression
//! moves a caption's pixels by about as many codes as a person's), but its edges do not move at
//! all, where a filmed person's outline shifts by a pixel or more within a few frames even when
//! he stands still, and his insides are mostly away from edges.
//!
//! So, per pixel, the run of consecutive frames through the current one in which it is an edge
//! (luma gradient `|I(x+1) − I(x−1)| + |I(y+1) − I(y−1)|` of at least [`EDGE`] codes) is counted;
//! a run of at least [`MIN_RUN`] frames makes it a *static edge*. A component of the difference
//! mask at least [`STATIC_SHARE`] of whose pixels lie near static edges (within one pixel per 240
//! rows of the frame, so strokes scale with the footage) is thin and pinned to the screen: an
//! overlay, dropped before the figure is chosen. Thick parts of a figure that stands still keep
//! their insides away from edges and stay; a thin limb held perfectly still for as long can go
//! too.

use super::segment;

/// Luma gradient, in 8-bit codes summed over x and y, that makes a pixel an edge.
pub const EDGE: i32 = 48;
/// Frames an edge must stay on one pixel to be drawn on the screen rather than filmed.
pub const MIN_RUN: u8 = 16;
/// Share of a component's pixels near static edges that makes it an overlay.
pub const STATIC_SHARE: f64 = 0.6;

/// The edge pixels of an RGB8 frame (Rec. 601 luma), as 0/1.
fn edges(rgb: &[u8], w: usize, h: usize) -> Vec<u8> {
    let luma: Vec<i32> = rgb.chunks_exact(3).map(|p| (299 * i32::from(p[0]) + 587 * i32::from(p[1]) + 114 * i32::from(p[2])) / 1000).collect();
    let mut e = vec![0u8; w * h];
    for y in 1..h.saturating_sub(1) {
        for x in 1..w.saturating_sub(1) {
            let i = y * w + x;
            let g = (luma[i + 1] - luma[i - 1]).abs() + (luma[i + w] - luma[i - w]).abs();
            e[i] = u8::from(g >= EDGE);
        }
    }
    e
}

/// The static edges of each frame of a clip, in frame order: runs counted backwards once (one byte
/// per pixel and frame), forwards as the frames are asked for.
#[derive(Debug)]
pub struct StaticEdges {
    w: usize,
    h: usize,
    /// Per frame, per pixel: frames from it to the end of its edge run (capped at 255).
    backward: Vec<Vec<u8>>,
    /// Per pixel: frames from the start of its edge run to the last frame given.
    forward: Vec<u8>,
    next: usize,
}

impl StaticEdges {
    /// Counts the backward runs of `frames` (`w × h` RGB8 each).
    #[must_use]
    pub fn new(frames: &[Vec<u8>], w: usize, h: usize) -> StaticEdges {
        let mut backward = vec![Vec::new(); frames.len()];
        let mut run = vec![0u8; w * h];
        for (t, f) in frames.iter().enumerate().rev() {
            let e = if f.len() == w * h * 3 { edges(f, w, h) } else { vec![0; w * h] };
            for (r, &v) in run.iter_mut().zip(&e) {
                *r = if v == 1 { r.saturating_add(1) } else { 0 };
            }
            backward[t] = run.clone();
        }
        StaticEdges { w, h, backward, forward: vec![0; w * h], next: 0 }
    }

    /// The next frame's pixels near a static edge (255: within one pixel per 240 rows) or not (0);
    /// `None` past the last frame.
    pub fn next_near(&mut self) -> Option<Vec<u8>> {
        let back = self.backward.get(self.next)?;
        let mut stat = vec![0u8; self.w * self.h];
        for ((f, &b), s) in self.forward.iter_mut().zip(back).zip(stat.iter_mut()) {
            // An edge now has b ≥ 1; the run through now is the forward part plus b.
            *f = if b > 0 { f.saturating_add(1) } else { 0 };
            if b > 0 && u16::from(*f) + u16::from(b) > u16::from(MIN_RUN) {
                *s = 255;
            }
        }
        self.next += 1;
        Some(segment::dilate(&stat, self.w, self.h, (self.h as f64 / 240.0).round().max(1.0) as usize))
    }
}

/// The figure `mask` chosen by [`segment::main_figure`] without the overlays beside it: its pixels
/// in `near` away from its core go ([`unpinned`]), then every component but the largest that is
/// pinned to the screen ([`without_overlays`]) and thin (nothing of it survives an erosion by
/// [`STROKE`]: a limb held still is thicker than a caption's strokes). The largest stays whatever it is, so no frame
/// loses its figure; a mask that would lose more than [`MOST_STRIPPED`] of its pixels is itself
/// mostly still edges (a person standing still, half absorbed by the background) and is returned
/// whole. Also returns the new box (x, y, w, h) and the components dropped.
#[must_use]
pub fn strip(mask: &[u8], near: &[u8], w: usize, h: usize, min_area: usize) -> (Vec<u8>, [usize; 4], usize) {
    let whole = |m: &[u8]| bounds(m, w).map(|b| (m.to_vec(), b, 0));
    let u = unpinned(mask, near, w, h);
    let (labels, comps) = segment::components(&u, w, h);
    let Some(largest) = comps.iter().max_by_key(|c| c.area).map(|c| c.label) else {
        return whole(mask).unwrap_or((mask.to_vec(), [0, 0, 0, 0], 0));
    };
    let mut total = vec![0usize; comps.len() + 1];
    let mut pinned = vec![0usize; comps.len() + 1];
    let mut thick = vec![false; comps.len() + 1];
    // What survives an erosion by STROKE: a limb does, a caption's strokes do not.
    let inverse: Vec<u8> = u.iter().map(|&v| if v == 0 { 255 } else { 0 }).collect();
    let eroded = segment::dilate(&inverse, w, h, stroke(h));
    for ((&l, &n), &e) in labels.iter().zip(near).zip(&eroded) {
        total[l as usize] += 1;
        pinned[l as usize] += usize::from(n != 0);
        thick[l as usize] |= e == 0;
    }
    let drop: Vec<bool> = (0..=comps.len()).map(|l| l > 0 && l as u32 != largest && !thick[l] && total[l] >= min_area && pinned[l] as f64 >= STATIC_SHARE * total[l] as f64).collect();
    let out: Vec<u8> = u.iter().zip(&labels).map(|(&m, &l)| if drop[l as usize] { 0 } else { m }).collect();
    let dropped = drop.iter().filter(|d| **d).count();
    let (before, after) = (mask.iter().filter(|v| **v != 0).count(), out.iter().filter(|v| **v != 0).count());
    match bounds(&out, w) {
        Some(b) if (after as f64) >= (1.0 - MOST_STRIPPED) * before as f64 => (out, b, dropped),
        _ => whole(mask).unwrap_or((mask.to_vec(), [0, 0, 0, 0], 0)),
    }
}

/// The largest share of a figure's pixels [`strip`] takes as overlays.
pub const MOST_STRIPPED: f64 = 0.25;

/// The box (x, y, w, h) of a mask's pixels; `None` when it has none.
fn bounds(mask: &[u8], w: usize) -> Option<[usize; 4]> {
    let (mut x0, mut y0, mut x1, mut y1) = (usize::MAX, usize::MAX, 0, 0);
    for (i, _) in mask.iter().enumerate().filter(|(_, v)| **v != 0) {
        let (x, y) = (i % w, i / w);
        (x0, y0, x1, y1) = (x0.min(x), y0.min(y), x1.max(x), y1.max(y));
    }
    (x0 != usize::MAX).then(|| [x0, y0, x1 - x0 + 1, y1 - y0 + 1])
}

/// `mask` without its components of at least `min_area` pixels of which at least
/// [`STATIC_SHARE`] of the pixels are in `near` (from [`StaticEdges::next_near`]), and how many
/// were dropped. Smaller specks are left to the figure's own selection.
#[must_use]
pub fn without_overlays(mask: &[u8], near: &[u8], w: usize, h: usize, min_area: usize) -> (Vec<u8>, usize) {
    let (labels, comps) = segment::components(mask, w, h);
    let mut total = vec![0usize; comps.len() + 1];
    let mut pinned = vec![0usize; comps.len() + 1];
    for (&l, &n) in labels.iter().zip(near) {
        if l != 0 {
            total[l as usize] += 1;
            pinned[l as usize] += usize::from(n != 0);
        }
    }
    let drop: Vec<bool> = (0..=comps.len()).map(|l| l > 0 && total[l] >= min_area && pinned[l] as f64 >= STATIC_SHARE * total[l].max(1) as f64).collect();
    let out = mask.iter().zip(&labels).map(|(&m, &l)| if drop[l as usize] { 0 } else { m }).collect();
    (out, drop.iter().filter(|d| **d).count())
}

/// `mask` without its pixels in `near` that lie farther than [`RIM`] from its other pixels (its
/// core): a caption touching the figure comes apart from it, while the figure keeps its rim where
/// it passes by the scene's static edges.
#[must_use]
pub fn unpinned(mask: &[u8], near: &[u8], w: usize, h: usize) -> Vec<u8> {
    let core: Vec<u8> = mask.iter().zip(near).map(|(&m, &n)| if n != 0 { 0 } else { m }).collect();
    let reach = segment::dilate(&core, w, h, rim(h));
    mask.iter().zip(near).zip(&reach).map(|((&m, &n), &r)| if n != 0 && r == 0 { 0 } else { m }).collect()
}

/// Half the widest stroke an overlay is drawn with, per 240 rows of the frame: a component with
/// a pixel farther than this inside it is a limb, not a caption.
pub const STROKE: f64 = 2.0;

/// [`STROKE`] in pixels of a frame `h` rows high.
fn stroke(h: usize) -> usize {
    (STROKE * h as f64 / 240.0).round().max(1.0) as usize
}

/// [`RIM`] in pixels of a frame `h` rows high.
fn rim(h: usize) -> usize {
    (RIM * h as f64 / 240.0).round().max(1.0) as usize
}

/// Pixels from the figure within which static edges may be its own rim, per 240 rows of the
/// frame.
pub const RIM: f64 = 3.0;

/// The pixels of `near` farther than [`RIM`] from the figure `mask`: static edges that are the
/// scene's or an overlay's, never the figure's (255), for GrabCut's sure background.
#[must_use]
pub fn away_from(near: &[u8], mask: &[u8], w: usize, h: usize) -> Vec<u8> {
    let rim = segment::dilate(mask, w, h, rim(h));
    near.iter().zip(&rim).map(|(&n, &r)| if n != 0 && r == 0 { 255 } else { 0 }).collect()
}

#[cfg(test)]
mod tests {
    use super::*;

    /// A `w × h` frame: noise-free grey ground, a "7"-like stroke drawn at a fixed place from
    /// frame 5 on, and a thick block (a figure) that stands still, then moves a pixel a frame.
    fn frame(t: usize, w: usize, h: usize) -> Vec<u8> {
        let mut f = vec![100u8; w * h * 3];
        let mut put = |x: usize, y: usize, v: u8| f[(y * w + x) * 3..(y * w + x) * 3 + 3].copy_from_slice(&[v, v, v]);
        if t >= 5 {
            for x in 40..52 {
                for y in 5..8 {
                    put(x, y, 250);
                }
            }
            for y in 8..20 {
                for x in 48..51 {
                    put(x, y, 250);
                }
            }
        }
        let x0 = 5 + t.saturating_sub(20);
        for y in 10..30 {
            for x in x0..x0 + 12 {
                put(x, y, 30);
            }
        }
        f
    }

    #[test]
    fn a_stroke_pinned_to_the_screen_is_dropped_and_a_figure_standing_still_stays() {
        let (w, h) = (64, 40);
        let frames: Vec<Vec<u8>> = (0..40).map(|t| frame(t, w, h)).collect();
        let mut st = StaticEdges::new(&frames, w, h);
        for (t, f) in frames.iter().enumerate() {
            let near = st.next_near().unwrap();
            // The difference mask against the ground: the stroke and the block.
            let mask: Vec<u8> = f.chunks_exact(3).map(|p| if p[0] != 100 { 255 } else { 0 }).collect();
            let (kept, dropped) = without_overlays(&mask, &near, w, h, 4);
            let stroke = kept[6 * w + 45];
            let block = kept[20 * w + 10 + t.saturating_sub(20)];
            assert_eq!(block, 255, "frame {t}: the block is a figure, still or moving");
            if t >= 5 {
                assert_eq!((stroke, dropped), (0, 1), "frame {t}: the stroke is on the screen for 35 frames");
            }
        }
        assert!(st.next_near().is_none());
    }

    #[test]
    fn a_short_lived_stroke_stays() {
        // A stroke shown for fewer than MIN_RUN frames is not told from a still limb.
        let (w, h) = (64, 40);
        let frames: Vec<Vec<u8>> = (0..40).map(|t| if (5..5 + usize::from(MIN_RUN) - 2).contains(&t) { frame(t, w, h) } else { frame(0, w, h) }).collect();
        let mut st = StaticEdges::new(&frames, w, h);
        for f in &frames {
            let near = st.next_near().unwrap();
            let mask: Vec<u8> = f.chunks_exact(3).map(|p| if p[0] != 100 { 255 } else { 0 }).collect();
            assert_eq!(without_overlays(&mask, &near, w, h, 4).1, 0);
        }
    }
}
