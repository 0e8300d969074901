//! The fine stage of Sec. III-B and the crossover attributes of Sec. III-C: template-matching
//! alignment of two sprites normalised to the same height (so the scale ratio is
//! `s_{i,j} = h_i / h_j`), the aligned colour difference `D_t` of Eq. (4), and the displacement
//! `d_{i,j}` of the anchor that the alignment implies.
//!
//! Reference: J. Kobayashi, C. Bi, S. Takahashi, "Sophisticated Construction and Search of 2D
//! Motion Graphs for Synthesizing Videos", Eq. (4) and Sec. III-C.

use crate::core::mirror::Mirror;

/// A sprite resampled to a fixed matching height: colour in 0..1 and a binary mask.
#[derive(Debug, Clone)]
pub struct MatchSprite {
    /// Width after resampling.
    pub w: usize,
    /// Height after resampling (the matching height).
    pub h: usize,
    /// Factor from full-resolution sprite pixels to matching pixels (`h / sprite height`).
    pub factor: f32,
    /// RGB per pixel.
    pub rgb: Vec<[f32; 3]>,
    /// Inside the figure.
    pub mask: Vec<bool>,
    /// Pixels inside, |S|.
    pub area: usize,
}

impl MatchSprite {
    /// Resamples an RGBA8 straight-alpha sprite (`w × h`) to height `target_h` by box averaging
    /// (alpha ≥ ½ is inside). `mirror` flips it left-right.
    #[must_use]
    pub fn new(rgba: &[u8], w: usize, h: usize, target_h: usize, mirror: bool) -> MatchSprite {
        let factor = target_h as f32 / h as f32;
        let tw = ((w as f32 * factor).round() as usize).max(1);
        let th = target_h.max(1);
        let mut rgb = vec![[0.0f32; 3]; tw * th];
        let mut mask = vec![false; tw * th];
        let mut area = 0;
        let flip = Mirror::new(w as u32);
        for ty in 0..th {
            let y0 = (ty as f32 / factor) as usize;
            let y1 = (((ty + 1) as f32 / factor) as usize).clamp(y0 + 1, h);
            for tx in 0..tw {
                let x0 = (tx as f32 / factor) as usize;
                let x1 = (((tx + 1) as f32 / factor) as usize).clamp(x0 + 1, w);
                let (mut acc, mut a, mut n) = ([0.0f32; 3], 0.0f32, 0.0f32);
                for y in y0..y1.min(h) {
                    for x in x0..x1.min(w) {
                        let sx = if mirror { flip.column(x) } else { x };
                        let p = &rgba[(y * w + sx) * 4..(y * w + sx) * 4 + 4];
                        let al = f32::from(p[3]) / 255.0;
                        for c in 0..3 {
                            acc[c] += f32::from(p[c]) / 255.0 * al;
                        }
                        a += al;
                        n += 1.0;
                    }
                }
                let i = ty * tw + tx;
                if n > 0.0 && a / n >= 0.5 {
                    mask[i] = true;
                    area += 1;
                    rgb[i] = [acc[0] / a, acc[1] / a, acc[2] / a];
                }
            }
        }
        MatchSprite { w: tw, h: th, factor, rgb, mask, area }
    }

    fn inside(&self, x: i64, y: i64) -> bool {
        x >= 0 && y >= 0 && (x as usize) < self.w && (y as usize) < self.h && self.mask[y as usize * self.w + x as usize]
    }
}

/// The result of aligning `b` onto `a`.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Alignment {
    /// Offset of `b`'s top-left corner from `a`'s, in matching pixels.
    pub offset: [i64; 2],
    /// Overlapping inside pixels.
    pub overlap: usize,
    /// Eq. (4) at that offset.
    pub dt: f64,
}

fn overlap_at(a: &MatchSprite, b: &MatchSprite, ox: i64, oy: i64) -> usize {
    let mut n = 0;
    for y in 0..b.h as i64 {
        let ay = y + oy;
        if ay < 0 || ay >= a.h as i64 {
            continue;
        }
        for x in 0..b.w as i64 {
            if b.mask[y as usize * b.w + x as usize] && a.inside(x + ox, ay) {
                n += 1;
            }
        }
    }
    n
}

/// Eq. (4): `D_t = Σ_{(x,y) ∈ S_i ∪ S_j} ‖p_i(x,y) − p_j(x,y)‖ / (|S_i| + |S_j|)` with `b` placed at
/// `offset` over `a`; a pixel outside one sprite counts as black for it.
#[must_use]
pub fn colour_dissimilarity(a: &MatchSprite, b: &MatchSprite, offset: [i64; 2]) -> f64 {
    let (ox, oy) = (offset[0], offset[1]);
    let x0 = 0.min(ox);
    let y0 = 0.min(oy);
    let x1 = (a.w as i64).max(ox + b.w as i64);
    let y1 = (a.h as i64).max(oy + b.h as i64);
    let mut sum = 0.0f64;
    for y in y0..y1 {
        for x in x0..x1 {
            let pa = if a.inside(x, y) { Some(a.rgb[y as usize * a.w + x as usize]) } else { None };
            let pb = if b.inside(x - ox, y - oy) { Some(b.rgb[(y - oy) as usize * b.w + (x - ox) as usize]) } else { None };
            let (p, q) = match (pa, pb) {
                (None, None) => continue,
                (p, q) => (p.unwrap_or([0.0; 3]), q.unwrap_or([0.0; 3])),
            };
            sum += f64::from(((p[0] - q[0]).powi(2) + (p[1] - q[1]).powi(2) + (p[2] - q[2]).powi(2)).sqrt());
        }
    }
    let n = (a.area + b.area).max(1) as f64;
    sum / n
}

/// Aligns `b` onto `a` by template matching: the offset with the largest mask overlap, searched
/// within `radius` matching pixels around bottom-centre alignment, then scores it by Eq. (4).
#[must_use]
pub fn align(a: &MatchSprite, b: &MatchSprite, radius: i64) -> Alignment {
    let base = [(a.w as i64 - b.w as i64) / 2, a.h as i64 - b.h as i64];
    let mut best = (0usize, base);
    // Coarse pass on a 2-pixel lattice, then the 3×3 neighbourhood of the best.
    for oy in (-radius..=radius).step_by(2) {
        for ox in (-radius..=radius).step_by(2) {
            let o = [base[0] + ox, base[1] + oy];
            let n = overlap_at(a, b, o[0], o[1]);
            if n > best.0 {
                best = (n, o);
            }
        }
    }
    let c = best.1;
    for oy in -1..=1 {
        for ox in -1..=1 {
            let o = [c[0] + ox, c[1] + oy];
            let n = overlap_at(a, b, o[0], o[1]);
            if n > best.0 {
                best = (n, o);
            }
        }
    }
    Alignment { offset: best.1, overlap: best.0, dt: colour_dissimilarity(a, b, best.1) }
}

/// Sec. III-C: the crossover attributes from an alignment of `S_j` (`b`) onto `S_i` (`a`):
/// `s_{i,j} = h_i / h_j` and the displacement `d_{i,j}` of the anchor, in `S_i`'s pixels
/// (y down): `d = o + s·A_j − A_i`, with `o` the alignment offset in `S_i`'s pixels.
#[must_use]
pub fn crossover_attributes(h_i: u32, h_j: u32, anchor_i: [f32; 2], anchor_j: [f32; 2], a: &MatchSprite, al: &Alignment) -> ([f32; 2], f32) {
    let s = h_i as f32 / h_j as f32;
    let o = [al.offset[0] as f32 / a.factor, al.offset[1] as f32 / a.factor];
    ([o[0] + s * anchor_j[0] - anchor_i[0], o[1] + s * anchor_j[1] - anchor_i[1]], s)
}

#[cfg(test)]
mod tests {
    use super::*;

    /// A textured disc sprite, `size` wide and tall, with the disc centred at `cx`.
    fn disc(size: usize, cx: f32, shade: u8) -> Vec<u8> {
        let mut v = Vec::new();
        for y in 0..size {
            for x in 0..size {
                let d = ((x as f32 + 0.5 - cx).powi(2) + (y as f32 + 0.5 - size as f32 / 2.0).powi(2)).sqrt();
                let inside = d < size as f32 * 0.3;
                v.extend_from_slice(&[shade, (x * 9) as u8, (y * 7) as u8, if inside { 255 } else { 0 }]);
            }
        }
        v
    }

    #[test]
    fn alignment_finds_the_shift_and_scores_similarity() {
        let a = MatchSprite::new(&disc(40, 20.0, 100), 40, 40, 40, false);
        let b = MatchSprite::new(&disc(40, 26.0, 100), 40, 40, 40, false);
        let al = align(&a, &b, 10);
        assert_eq!(al.offset, [-6, 0], "b's disc sits 6 px right of a's");
        assert!(al.overlap as f64 > 0.95 * a.area as f64);
        let other = MatchSprite::new(&disc(40, 20.0, 250), 40, 40, 40, false);
        assert!(align(&a, &other, 10).dt > al.dt + 0.1, "a different colour scores worse");
        assert_eq!(colour_dissimilarity(&a, &a, [0, 0]), 0.0);
    }

    #[test]
    fn attributes_scale_and_displacement() {
        // Same shape at half the height: s = 2, anchors bottom-centre coincide → d = 0.
        let big = MatchSprite::new(&disc(40, 20.0, 100), 40, 40, 40, false);
        let small = MatchSprite::new(&disc(20, 10.0, 100), 20, 20, 40, false);
        let al = align(&big, &small, 6);
        let (d, s) = crossover_attributes(40, 20, [20.0, 40.0], [10.0, 20.0], &big, &al);
        assert_eq!(s, 2.0);
        assert!(d[0].abs() <= 1.0 && d[1].abs() <= 1.0, "{d:?}");
    }
}
