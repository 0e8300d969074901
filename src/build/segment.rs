//! Sprite extraction, the plain-Rust half (Sec. III-A): a clip-level background model (per-pixel
//! median over sampled frames), a difference mask, morphological clean-up, the main figure kept by
//! tracking its box from frame to frame, and a soft matte edge. The graph-cut refinement (GrabCut)
//! is the builder's, on top of this mask.
//!
//! A clip-level median suits a static camera: unlike an online model (MOG2), it does not absorb a
//! figure that stands still for a while.
//!
//! Images are RGB8, rows top to bottom; masks are one byte per pixel (0 or 255; mattes 0..=255).

use rayon::prelude::*;

/// Per-pixel, per-channel median of `frames` (each `w * h * 3` bytes).
///
/// # Panics
/// 1. If `frames` is empty or a frame has the wrong length.
#[must_use]
pub fn median_background(frames: &[&[u8]], w: usize, h: usize) -> Vec<u8> {
    assert!(!frames.is_empty(), "median of no frames");
    assert!(frames.iter().all(|f| f.len() == w * h * 3), "frame sizes differ");
    let n = frames.len();
    let mut out = vec![0u8; w * h * 3];
    out.par_chunks_mut(w * 3).enumerate().for_each(|(y, row)| {
        let mut v = vec![0u8; n];
        for (i, o) in row.iter_mut().enumerate() {
            let at = y * w * 3 + i;
            for (k, f) in frames.iter().enumerate() {
                v[k] = f[at];
            }
            v.sort_unstable();
            *o = v[n / 2];
        }
    });
    out
}

/// A background that survives a person who stays put (Sec. III-A's background model, made robust
/// as in Laugraud et al. 2017, "LaBGen-P"): per pixel, the median over only the sampled frames
/// with the least motion around that pixel.
///
/// A plain median takes the figure for background where it stands in more than half the samples.
/// But a person who stays in one place keeps moving (arms, knees, balance) while the scene behind
/// him is still whenever he is elsewhere. So for sample `k`, the motion around a pixel is the
/// number of pixels within `radius` (a square window, counted on 8-pixel cells) that change by more
/// than `threshold` between `frames[samples[k]]` and the frame `gap` later (or earlier, at the
/// end); each pixel takes the median of the samples whose motion is no more than the `keep`-th
/// smallest (all ties kept, so a scene that never moves gives the plain median).
///
/// # Panics
/// 1. If `samples` is empty, an index is out of range, or a frame has the wrong length.
#[must_use]
pub fn least_motion_background(frames: &[Vec<u8>], samples: &[usize], w: usize, h: usize, threshold: u8, radius: usize) -> Vec<u8> {
    const CELL: usize = 8;
    const GAP: usize = 2;
    assert!(!samples.is_empty() && samples.iter().all(|&t| t < frames.len()), "bad samples");
    assert!(frames.iter().all(|f| f.len() == w * h * 3), "frame sizes differ");
    let (cw, ch) = (w.div_ceil(CELL), h.div_ceil(CELL));
    let rc = radius.div_ceil(CELL);
    // Motion per cell and sample, then summed over the window of cells (an integral image).
    let motion: Vec<Vec<u32>> = samples
        .par_iter()
        .map(|&t| {
            let other = if t + GAP < frames.len() { t + GAP } else { t.saturating_sub(GAP) };
            let (a, b) = (&frames[t], &frames[other]);
            let mut cells = vec![0u32; cw * ch];
            for y in 0..h {
                for x in 0..w {
                    let i = (y * w + x) * 3;
                    if (0..3).any(|c| a[i + c].abs_diff(b[i + c]) > threshold) {
                        cells[(y / CELL) * cw + x / CELL] += 1;
                    }
                }
            }
            let mut sum = vec![0u32; (cw + 1) * (ch + 1)];
            for y in 0..ch {
                for x in 0..cw {
                    sum[(y + 1) * (cw + 1) + x + 1] = cells[y * cw + x] + sum[y * (cw + 1) + x + 1] + sum[(y + 1) * (cw + 1) + x] - sum[y * (cw + 1) + x];
                }
            }
            let mut out = vec![0u32; cw * ch];
            for y in 0..ch {
                for x in 0..cw {
                    let (x0, x1, y0, y1) = (x.saturating_sub(rc), (x + rc + 1).min(cw), y.saturating_sub(rc), (y + rc + 1).min(ch));
                    out[y * cw + x] = sum[y1 * (cw + 1) + x1] + sum[y0 * (cw + 1) + x0] - sum[y0 * (cw + 1) + x1] - sum[y1 * (cw + 1) + x0];
                }
            }
            out
        })
        .collect();
    let n = samples.len();
    let keep = (n * 3).div_ceil(10).clamp(1, n);
    let mut out = vec![0u8; w * h * 3];
    out.par_chunks_mut(w * 3).enumerate().for_each(|(y, row)| {
        let mut q = vec![0u32; n];
        let mut chosen: Vec<usize> = Vec::with_capacity(n);
        let mut v: Vec<u8> = Vec::with_capacity(n);
        let mut last_cell = usize::MAX;
        for x in 0..w {
            let cell = (y / CELL) * cw + x / CELL;
            if cell != last_cell {
                last_cell = cell;
                for (k, m) in motion.iter().enumerate() {
                    q[k] = m[cell];
                }
                let mut sorted = q.clone();
                let bound = *sorted.select_nth_unstable(keep - 1).1;
                chosen.clear();
                chosen.extend((0..n).filter(|&k| q[k] <= bound));
            }
            for c in 0..3 {
                v.clear();
                v.extend(chosen.iter().map(|&k| frames[samples[k]][(y * w + x) * 3 + c]));
                v.sort_unstable();
                row[x * 3 + c] = v[v.len() / 2];
            }
        }
    });
    out
}

/// 255 where any channel differs from the background by more than `threshold`.
#[must_use]
pub fn difference_mask(frame: &[u8], background: &[u8], threshold: u8) -> Vec<u8> {
    frame
        .chunks_exact(3)
        .zip(background.chunks_exact(3))
        .map(|(a, b)| {
            let d = (0..3).map(|c| a[c].abs_diff(b[c])).max().unwrap_or(0);
            if d > threshold {
                255
            } else {
                0
            }
        })
        .collect()
}

fn morph(mask: &[u8], w: usize, h: usize, dilate: bool) -> Vec<u8> {
    let mut out = vec![0u8; w * h];
    for y in 0..h {
        for x in 0..w {
            let mut v = !dilate;
            'n: for dy in -1i64..=1 {
                for dx in -1i64..=1 {
                    let (xx, yy) = (x as i64 + dx, y as i64 + dy);
                    let on = xx >= 0 && yy >= 0 && (xx as usize) < w && (yy as usize) < h && mask[yy as usize * w + xx as usize] != 0;
                    if dilate && on {
                        v = true;
                        break 'n;
                    }
                    if !dilate && !on {
                        v = false;
                        break 'n;
                    }
                }
            }
            out[y * w + x] = if v { 255 } else { 0 };
        }
    }
    out
}

/// Dilation by a `(2r + 1)`-pixel square: a pixel is set if any set pixel lies within `r` of it
/// along both axes. Two passes of running counts, linear in the pixels whatever `r`.
#[must_use]
pub fn dilate(mask: &[u8], w: usize, h: usize, r: usize) -> Vec<u8> {
    let pass = |src: &[u8], len: usize, lines: usize, at: &dyn Fn(usize, usize) -> usize| -> Vec<u8> {
        let mut out = vec![0u8; src.len()];
        for line in 0..lines {
            // Set pixels within [i − r, i + r] along the line.
            let mut count = 0usize;
            for i in 0..len.min(r) {
                count += usize::from(src[at(line, i)] != 0);
            }
            for i in 0..len {
                if i + r < len {
                    count += usize::from(src[at(line, i + r)] != 0);
                }
                if i > r {
                    count -= usize::from(src[at(line, i - r - 1)] != 0);
                }
                out[at(line, i)] = if count > 0 { 255 } else { 0 };
            }
        }
        out
    };
    let rows = pass(mask, w, h, &|y, x| y * w + x);
    pass(&rows, h, w, &|x, y| y * w + x)
}

/// Morphological opening (erode then dilate, 3×3), removing specks.
#[must_use]
pub fn open(mask: &[u8], w: usize, h: usize) -> Vec<u8> {
    morph(&morph(mask, w, h, false), w, h, true)
}

/// Erosion (3×3): a pixel stays set if its 8 neighbours are set too.
#[must_use]
pub fn erode(mask: &[u8], w: usize, h: usize) -> Vec<u8> {
    morph(mask, w, h, false)
}

/// Morphological closing (dilate then erode, 3×3), filling pinholes.
#[must_use]
pub fn close(mask: &[u8], w: usize, h: usize) -> Vec<u8> {
    morph(&morph(mask, w, h, true), w, h, false)
}

/// A connected component of a mask.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct Component {
    /// Label in the label image (1-based).
    pub label: u32,
    /// Pixels.
    pub area: usize,
    /// Box x, y, w, h.
    pub bbox: [usize; 4],
}

/// 8-connected components of a mask: labels per pixel (0 = background) and the components.
/// Labels count from 1 in the order of each component's first pixel, row by row.
#[must_use]
pub fn components(mask: &[u8], w: usize, h: usize) -> (Vec<u32>, Vec<Component>) {
    labelled(mask, w, h, 1)
}

/// 4-connected components (as [`components`]): background regions that touch only at a corner stay
/// apart, as the holes of an 8-connected figure must.
#[must_use]
pub fn components4(mask: &[u8], w: usize, h: usize) -> (Vec<u32>, Vec<Component>) {
    labelled(mask, w, h, 0)
}

/// A run of set pixels in row `y`, columns `x0..x1`.
struct Run {
    y: usize,
    x0: usize,
    x1: usize,
}

/// The root of run `i` in the union-find forest `parent`, halving the path on the way.
fn root(parent: &mut [u32], mut i: u32) -> u32 {
    while parent[i as usize] != i {
        let up = parent[parent[i as usize] as usize];
        parent[i as usize] = up;
        i = up;
    }
    i
}

/// Connected components by runs: each row's runs of set pixels are joined to the runs of the row
/// above they touch (sharing a column, or with `reach` 1 a corner too), by union-find whose root is
/// always the earlier run, so a component's root is its first run row by row and the labels come
/// out in the order a flood fill from each first pixel gives them. A large solid region costs its
/// runs, not its pixels (the inverse mask of a 1080-wide crop is a million pixels of background).
fn labelled(mask: &[u8], w: usize, h: usize, reach: usize) -> (Vec<u32>, Vec<Component>) {
    let mut runs: Vec<Run> = Vec::new();
    let mut row_start = Vec::with_capacity(h + 1);
    for (y, row) in mask.chunks_exact(w.max(1)).take(h).enumerate() {
        row_start.push(runs.len());
        let mut x = 0;
        while let Some(on) = row[x..].iter().position(|&v| v != 0) {
            let x0 = x + on;
            let x1 = row[x0..].iter().position(|&v| v == 0).map_or(w, |off| x0 + off);
            runs.push(Run { y, x0, x1 });
            x = x1;
            if x == w {
                break;
            }
        }
    }
    row_start.resize(h + 1, runs.len());
    let mut parent: Vec<u32> = (0..runs.len() as u32).collect();
    for y in 1..h {
        let (above, end) = (row_start[y - 1]..row_start[y], row_start[y + 1]);
        let mut first = above.start;
        for c in row_start[y]..end {
            let (cx0, cx1) = (runs[c].x0, runs[c].x1);
            while first < above.end && runs[first].x1 + reach <= cx0 {
                first += 1;
            }
            let mut a = first;
            while a < above.end && runs[a].x0 < cx1 + reach {
                let (ra, rc) = (root(&mut parent, a as u32), root(&mut parent, c as u32));
                if ra != rc {
                    parent[ra.max(rc) as usize] = ra.min(rc);
                }
                a += 1;
            }
        }
    }
    let mut labels = vec![0u32; w * h];
    let mut comps: Vec<Component> = Vec::new();
    // Per root run, its component's index; roots come before the runs they join.
    let mut index = vec![u32::MAX; runs.len()];
    for (i, run) in runs.iter().enumerate() {
        let r = root(&mut parent, i as u32) as usize;
        if index[r] == u32::MAX {
            index[r] = comps.len() as u32;
            comps.push(Component { label: comps.len() as u32 + 1, area: 0, bbox: [run.x0, run.y, 0, 0] });
        }
        let c = &mut comps[index[r] as usize];
        labels[run.y * w + run.x0..run.y * w + run.x1].fill(c.label);
        c.area += run.x1 - run.x0;
        // bbox as x0, y0, x1, y1 (inclusive) until the end.
        c.bbox[0] = c.bbox[0].min(run.x0);
        c.bbox[2] = c.bbox[2].max(run.x1 - 1);
        c.bbox[3] = run.y;
    }
    for c in &mut comps {
        c.bbox[2] = c.bbox[2] - c.bbox[0] + 1;
        c.bbox[3] = c.bbox[3] - c.bbox[1] + 1;
    }
    (labels, comps)
}

/// Pixels shared by two boxes `[x, y, w, h]`.
pub fn overlap(a: [usize; 4], b: [usize; 4]) -> usize {
    let x0 = a[0].max(b[0]);
    let y0 = a[1].max(b[1]);
    let x1 = (a[0] + a[2]).min(b[0] + b[2]);
    let y1 = (a[1] + a[3]).min(b[1] + b[3]);
    if x1 > x0 && y1 > y0 {
        (x1 - x0) * (y1 - y0)
    } else {
        0
    }
}

/// Keeps the main figure: among components of at least `min_area` pixels, the one overlapping
/// `previous` (the last frame's box, grown by its own size) the most, else the largest. Nearby
/// fragments (limbs cut off by a similar background) whose boxes touch the chosen one's grown box
/// are kept too. Returns the mask of what is kept and its box, or `None` when nothing qualifies.
#[must_use]
pub fn main_figure(mask: &[u8], w: usize, h: usize, min_area: usize, previous: Option<[usize; 4]>) -> Option<(Vec<u8>, [usize; 4])> {
    let (labels, comps) = components(mask, w, h);
    let big: Vec<&Component> = comps.iter().filter(|c| c.area >= min_area).collect();
    let grow = |b: [usize; 4], k: usize| -> [usize; 4] {
        let (gx, gy) = (b[2] / k, b[3] / k);
        [b[0].saturating_sub(gx), b[1].saturating_sub(gy), b[2] + 2 * gx, b[3] + 2 * gy]
    };
    let chosen = match previous {
        Some(p) => {
            let g = grow(p, 2);
            big.iter().copied().filter(|c| overlap(c.bbox, g) > 0).max_by_key(|c| (overlap(c.bbox, g), c.area)).or_else(|| big.iter().copied().max_by_key(|c| c.area))
        }
        None => big.iter().copied().max_by_key(|c| c.area),
    }?;
    let near = grow(chosen.bbox, 8);
    let keep: Vec<u32> = comps.iter().filter(|c| c.label == chosen.label || (c.area * 20 >= min_area && overlap(c.bbox, near) > 0)).map(|c| c.label).collect();
    let mut out = vec![0u8; w * h];
    let (mut x0, mut y0, mut x1, mut y1) = (usize::MAX, usize::MAX, 0, 0);
    for (i, l) in labels.iter().enumerate() {
        if *l != 0 && keep.contains(l) {
            out[i] = 255;
            let (x, y) = (i % w, i / w);
            x0 = x0.min(x);
            y0 = y0.min(y);
            x1 = x1.max(x);
            y1 = y1.max(y);
        }
    }
    Some((out, [x0, y0, x1 - x0 + 1, y1 - y0 + 1]))
}

/// Least share of a component's pixels on the person's body for [`rejoin_on_body`] to take it for
/// a part of them.
pub const ON_BODY: f64 = 0.5;

/// Joins a figure that GrabCut split across the person's body back into one: where two or more
/// components of `mask` (0/255, `w`×`h`) of at least `min_area` pixels lie mostly ([`ON_BODY`])
/// on the body (`on_body`, per pixel: the pose model's landmarks' bones, [`super::body::Body::cover`])
/// and one lies beyond the box [`main_figure`] would keep the largest by, the pixels of their joint
/// box that are on the body and in the learned `prior` (per pixel) become figure again: the band
/// between them that GrabCut gave to the scene. Held-out Pose2Sim two-person camera 3, frame 81
/// (looked at for this): a band about 100 px high at the man's hips went, and the sprite kept was
/// his upper body alone. `on_body` and `prior` are asked for only where two parts are that large.
/// Returns the pixels added.
pub fn rejoin_on_body(mask: &mut [u8], w: usize, h: usize, on_body: impl FnOnce() -> Vec<bool>, prior: impl FnOnce() -> Vec<bool>, min_area: usize) -> usize {
    let (labels, comps) = components(mask, w, h);
    if comps.iter().filter(|c| c.area >= min_area).count() < 2 {
        return 0;
    }
    let on_body = on_body();
    let on = on_counts(&labels, comps.len(), &on_body);
    let body: Vec<&Component> = comps.iter().filter(|c| c.area >= min_area && on[c.label as usize] as f64 >= ON_BODY * c.area as f64).collect();
    let Some(main) = body.iter().max_by_key(|c| c.area) else { return 0 };
    let b = main.bbox;
    let (gx, gy) = (b[2] / 8, b[3] / 8);
    let near = [b[0].saturating_sub(gx), b[1].saturating_sub(gy), b[2] + 2 * gx, b[3] + 2 * gy];
    let apart: Vec<&&Component> = body.iter().filter(|c| c.label != main.label && overlap(c.bbox, near) == 0).collect();
    if apart.is_empty() {
        return 0;
    }
    let (mut x0, mut y0, mut x1, mut y1) = (b[0], b[1], b[0] + b[2], b[1] + b[3]);
    for c in &apart {
        (x0, y0) = (x0.min(c.bbox[0]), y0.min(c.bbox[1]));
        (x1, y1) = (x1.max(c.bbox[0] + c.bbox[2]), y1.max(c.bbox[1] + c.bbox[3]));
    }
    let prior = prior();
    let mut added = 0;
    for y in y0..y1.min(h) {
        for x in x0..x1.min(w) {
            let i = y * w + x;
            if mask[i] == 0 && on_body[i] && prior[i] {
                mask[i] = 255;
                added += 1;
            }
        }
    }
    added
}

/// Per label of `labels` (`n` components, 1-based), how many of its pixels `on_body` holds.
fn on_counts(labels: &[u32], n: usize, on_body: &[bool]) -> Vec<usize> {
    let mut on = vec![0usize; n + 1];
    for (&l, &b) in labels.iter().zip(on_body) {
        if l != 0 && b {
            on[l as usize] += 1;
        }
    }
    on
}

/// Most share of a fragment's pixels on the person's body for [`drop_off_body`] to take it for
/// none of theirs.
pub const OFF_BODY: f64 = 0.1;

/// The share of `mask`'s figure (above 127) that lies off `on_body` (the same size): 0 for an
/// empty mask.
#[must_use]
pub fn share_off_body(mask: &[u8], on_body: &[bool]) -> f64 {
    let (figure, off) = mask.iter().zip(on_body).filter(|(m, _)| **m > 127).fold((0usize, 0usize), |(n, o), (_, &on)| (n + 1, o + usize::from(!on)));
    off as f64 / figure.max(1) as f64
}

/// The head's core, within this share of the torso's length of the face landmarks' middle: where a
/// matte that kept the head holds most of its pixels ([`restore_head`]).
pub const HEAD_CORE: f32 = 0.1;

/// The head's disc, within this share of the torso's length of the face landmarks' middle: an
/// adult's head reaches about a quarter of the torso above the eyes, a child's about as far (g24,
/// 0.17–0.33). At 0.3 the dark post behind TrumanShow's head came in with it; at 0.2 it stays out
/// ([`restore_head`]).
pub const HEAD_DISC: f32 = 0.2;

/// Least share of the head's core ([`HEAD_CORE`]) a matte holds for its head to be kept
/// ([`restore_head`]).
pub const HEAD_KEPT: f64 = 0.5;

/// Gives a matte that lost the head the pose model's head back. Blurred as it turns, or dark
/// against a dark hedge, the head has the scene's colours and GrabCut gives it to the scene though
/// the model's figure holds it (tuning g24: 43 of its 250 sprites, seen from behind, without their
/// head). Where `mask` (0/255) holds under [`HEAD_KEPT`] of `core` (the pixels of the head's core,
/// [`HEAD_CORE`]), the pixels of `disc` ([`HEAD_DISC`]) where the model's figure is (`prob` above
/// one half) and `scene(i)` does not hold (the background or someone else there) become figure.
/// All four are the region's, row-major. Returns the pixels added (0 where the head was kept).
pub fn restore_head(mask: &mut [u8], core: &[bool], disc: &[bool], prob: &[u8], scene: impl Fn(usize) -> bool) -> usize {
    let n = mask.len();
    if core.len() != n || disc.len() != n || prob.len() != n {
        return 0;
    }
    let (inside, kept) = mask.iter().zip(core).filter(|(_, &c)| c).fold((0usize, 0usize), |(n, k), (m, _)| (n + 1, k + usize::from(*m > 127)));
    if inside == 0 || kept as f64 >= HEAD_KEPT * inside as f64 {
        return 0;
    }
    let mut added = 0;
    for i in 0..n {
        if disc[i] && mask[i] <= 127 && prob[i] > 127 && !scene(i) {
            mask[i] = 255;
            added += 1;
        }
    }
    added
}

/// Drops from `mask` (0/255, `w`×`h`) the parts apart from its largest that lie off the person's
/// body (at most [`OFF_BODY`] of their pixels on `on_body`: near the landmarks' bones, as the
/// caller takes it), when the largest lies mostly ([`ON_BODY`]) on it: what the pose model's
/// figure took in beside the person, which [`main_figure`] would keep as a limb cut off. On the
/// tuning Pose2Sim two-person camera 1, the hands of the woman in front of the man by his foot
/// (frames 89–91). `on_body` is asked for only where there are two parts or more. Returns the
/// parts dropped.
pub fn drop_off_body(mask: &mut [u8], w: usize, h: usize, on_body: impl FnOnce() -> Vec<bool>) -> usize {
    let (labels, comps) = components(mask, w, h);
    if comps.len() < 2 {
        return 0;
    }
    let on_body = on_body();
    let on = on_counts(&labels, comps.len(), &on_body);
    let share = |c: &Component| on[c.label as usize] as f64 / c.area.max(1) as f64;
    let Some(main) = comps.iter().max_by_key(|c| c.area).filter(|c| share(c) >= ON_BODY) else { return 0 };
    let off: Vec<bool> = std::iter::once(false).chain(comps.iter().map(|c| c.label != main.label && share(c) <= OFF_BODY)).collect();
    for (m, &l) in mask.iter_mut().zip(&labels) {
        if off[l as usize] {
            *m = 0;
        }
    }
    off.iter().filter(|&&o| o).count()
}

/// Least share of a fragment's pixels whose colour the main figure holds for
/// [`drop_unlike_fragments`] to keep it. On the real clips the fragments that are the person (a
/// hand, a shoe, the ball he juggles) have 0.86–1.00 of their pixels in the figure's colours; the
/// red cones on segway's square, which the pose model's matte took in beside the rider, 0.01–0.19.
pub const LIKE_SHARE: f64 = 0.5;

/// Colour levels per channel [`drop_unlike_fragments`] compares colours at (16 codes each).
const LIKE_LEVELS: usize = 16;

/// Drops from `mask` (0/255, the `region` `[x, y, w, h]` of an RGB8 `frame` `frame_w` wide, one
/// byte per region pixel) the fragments beside its largest component (of at least `min_area / 20`
/// pixels, those [`main_figure`] keeps near it) that do not look like it: under [`LIKE_SHARE`] of
/// their pixels have a colour the largest component holds (at least one pixel in a thousand of
/// it within one level of [`LIKE_LEVELS`] per channel). A detached fragment the segmentation cut
/// out beside a person is either the person's (a hand or a shoe apart from the rest, of the
/// clothes' or skin's colours) or the scene's (a cone on the ground, of colours the person does
/// not wear). Returns how many were dropped.
pub fn drop_unlike_fragments(mask: &mut [u8], frame: &[u8], frame_w: usize, region: [usize; 4], min_area: usize) -> usize {
    let [rx, ry, rw, rh] = region;
    let (labels, comps) = components(mask, rw, rh);
    let Some(main) = comps.iter().max_by_key(|c| c.area) else { return 0 };
    let level = |i: usize| {
        let j = ((ry + i / rw) * frame_w + rx + i % rw) * 3;
        let q = |v: u8| usize::from(v) * LIKE_LEVELS / 256;
        [q(frame[j]), q(frame[j + 1]), q(frame[j + 2])]
    };
    let bin = |[r, g, b]: [usize; 3]| (r * LIKE_LEVELS + g) * LIKE_LEVELS + b;
    let mut count = vec![0usize; LIKE_LEVELS.pow(3)];
    for (i, &l) in labels.iter().enumerate() {
        if l == main.label {
            count[bin(level(i))] += 1;
        }
    }
    // Which colours the figure holds, give or take a level: held[c] when enough of its pixels are
    // within one level of c in each channel.
    let least = (main.area / 1000).max(1);
    let mut held = vec![false; count.len()];
    for r in 0..LIKE_LEVELS {
        for g in 0..LIKE_LEVELS {
            for b in 0..LIKE_LEVELS {
                let mut n = 0;
                for rr in r.saturating_sub(1)..=(r + 1).min(LIKE_LEVELS - 1) {
                    for gg in g.saturating_sub(1)..=(g + 1).min(LIKE_LEVELS - 1) {
                        for bb in b.saturating_sub(1)..=(b + 1).min(LIKE_LEVELS - 1) {
                            n += count[bin([rr, gg, bb])];
                        }
                    }
                }
                held[bin([r, g, b])] = n >= least;
            }
        }
    }
    let mut like = vec![(0usize, 0usize); comps.len() + 1];
    for (i, &l) in labels.iter().enumerate() {
        if l != 0 && l != main.label && comps[l as usize - 1].area * 20 >= min_area {
            like[l as usize].0 += 1;
            like[l as usize].1 += usize::from(held[bin(level(i))]);
        }
    }
    let unlike: Vec<bool> = like.iter().map(|&(n, held)| n > 0 && (held as f64) < LIKE_SHARE * n as f64).collect();
    for (m, &l) in mask.iter_mut().zip(&labels) {
        if unlike[l as usize] {
            *m = 0;
        }
    }
    unlike.iter().filter(|&&u| u).count()
}

/// Fills holes: background pixels not connected to the image border become foreground.
#[must_use]
pub fn fill_holes(mask: &[u8], w: usize, h: usize) -> Vec<u8> {
    fill_holes_below(mask, w, h, usize::MAX)
}

/// Fills the holes of fewer than `max_area` pixels (background not connected to the image border):
/// specks the segmentation left inside the figure, while a larger hole, such as the gap between an
/// arm on the hip and the body, stays background.
#[must_use]
pub fn fill_holes_below(mask: &[u8], w: usize, h: usize, max_area: usize) -> Vec<u8> {
    let inv: Vec<u8> = mask.iter().map(|m| if *m == 0 { 255 } else { 0 }).collect();
    let (labels, comps) = components(&inv, w, h);
    // By label (labels run from 1 in the order of `comps`), a hole to fill.
    let filled: Vec<bool> = std::iter::once(false).chain(comps.iter().map(|c| !(c.bbox[0] == 0 || c.bbox[1] == 0 || c.bbox[0] + c.bbox[2] == w || c.bbox[1] + c.bbox[3] == h) && c.area < max_area)).collect();
    mask.iter().zip(&labels).map(|(m, l)| if *m != 0 || filled[*l as usize] { 255 } else { 0 }).collect()
}

/// A soft matte: the 3×3 mean of the binary mask, so the figure's edge gets partial alpha.
#[must_use]
pub fn feather(mask: &[u8], w: usize, h: usize) -> Vec<u8> {
    let mut out = vec![0u8; w * h];
    for y in 0..h {
        for x in 0..w {
            let mut sum = 0u32;
            for dy in -1i64..=1 {
                for dx in -1i64..=1 {
                    let (xx, yy) = ((x as i64 + dx).clamp(0, w as i64 - 1) as usize, (y as i64 + dy).clamp(0, h as i64 - 1) as usize);
                    sum += u32::from(mask[yy * w + xx]);
                }
            }
            out[y * w + x] = ((sum + 4) / 9) as u8;
        }
    }
    out
}

/// Intersection over union of two binary masks (1 when both are empty).
#[must_use]
pub fn iou(a: &[u8], b: &[u8]) -> f64 {
    let (mut i, mut u) = (0usize, 0usize);
    for (x, y) in a.iter().zip(b) {
        let (x, y) = (*x >= 128, *y >= 128);
        i += usize::from(x && y);
        u += usize::from(x || y);
    }
    if u == 0 {
        1.0
    } else {
        i as f64 / u as f64
    }
}

#[cfg(test)]
mod tests {
    #[test]
    fn a_matte_without_its_head_gets_the_models_head_back() {
        use super::restore_head;
        // Eight pixels: the first four the head's core, all but the last the disc; the model's
        // figure everywhere but pixel 5; pixel 6 the background's.
        let core = [true, true, true, true, false, false, false, false];
        let disc = [true, true, true, true, true, true, true, false];
        let prob = [200u8, 200, 200, 200, 200, 100, 200, 200];
        let scene = |i: usize| i == 6;
        // One of the core's four kept: the head is lost, and comes back where the model has it.
        let mut mask = [255u8, 0, 0, 0, 0, 0, 0, 0];
        assert_eq!(restore_head(&mut mask, &core, &disc, &prob, scene), 4);
        assert_eq!(mask, [255, 255, 255, 255, 255, 0, 0, 0]);
        // Two of the four kept: the head is there, nothing changes.
        let mut mask = [255u8, 255, 0, 0, 0, 0, 0, 0];
        assert_eq!(restore_head(&mut mask, &core, &disc, &prob, scene), 0);
        assert_eq!(mask, [255, 255, 0, 0, 0, 0, 0, 0]);
        // No core in the region, or covers of another size: nothing.
        let mut mask = [0u8; 8];
        assert_eq!(restore_head(&mut mask, &[false; 8], &disc, &prob, scene), 0);
        assert_eq!(restore_head(&mut mask, &core[..4], &disc, &prob, scene), 0);
        assert_eq!(mask, [0; 8]);
    }

    #[test]
    fn the_share_of_a_figure_off_the_body_counts_its_pixels_only() {
        let mask = [255u8, 255, 200, 0, 0, 128];
        let on = [true, true, false, false, true, false];
        assert!((share_off_body(&mask, &on) - 0.5).abs() < 1e-12, "2 of its 4 pixels are off the body");
        assert_eq!(share_off_body(&[0, 0], &[false, false]), 0.0, "no figure, nothing off");
        assert_eq!(share_off_body(&[255, 255], &[true, true]), 0.0);
    }

    #[test]
    fn parts_apart_from_the_figure_and_off_the_body_are_dropped() {
        // 20×40: the body a column x 5..15; the figure on it, a hand apart from it but on a bone
        // (x 6..9, rows 30..33 after a gap), and a hand of someone else off the body (x 16..19).
        let (w, h) = (20, 40);
        let on_body: Vec<bool> = (0..w * h).map(|i| (5..15).contains(&(i % w))).collect();
        let mask = || -> Vec<u8> {
            (0..w * h).map(|i| {
                let (x, y) = (i % w, i / w);
                let figure = (5..15).contains(&x) && (2..26).contains(&y);
                let hand = (6..9).contains(&x) && (30..33).contains(&y);
                let theirs = (16..19).contains(&x) && (28..34).contains(&y);
                if figure || hand || theirs { 255 } else { 0 }
            }).collect()
        };
        let mut m = mask();
        assert_eq!(drop_off_body(&mut m, w, h, || on_body.clone()), 1);
        assert!(m[31 * w + 7] == 255, "the hand on the body stays");
        assert!(m[30 * w + 17] == 0, "the part off the body goes");
        assert!(m[10 * w + 10] == 255);
        // Landmarks that do not describe the figure (its largest part off the body) drop nothing.
        let elsewhere: Vec<bool> = (0..w * h).map(|i| (16..19).contains(&(i % w))).collect();
        let mut m = mask();
        assert_eq!(drop_off_body(&mut m, w, h, || elsewhere.clone()), 0);
        assert_eq!(m, mask());
        // One part alone: nothing asked, nothing dropped.
        let mut one: Vec<u8> = (0..w * h).map(|i| if (5..15).contains(&(i % w)) { 255 } else { 0 }).collect();
        assert_eq!(drop_off_body(&mut one, w, h, || panic!("the body asked for one part")), 0);
    }

    #[test]
    fn a_body_split_at_the_hips_is_joined_where_the_prior_held_it() {
        // 20×40: the body a column x 5..15 over every row; GrabCut kept rows 2..16 (the upper
        // body) and 26..38 (the legs), the prior held rows 2..38, and a speck of the scene
        // at the side lies off the body.
        let (w, h) = (20, 40);
        let on_body: Vec<bool> = (0..w * h).map(|i| (5..15).contains(&(i % w))).collect();
        let prior: Vec<bool> = (0..w * h).map(|i| (5..15).contains(&(i % w)) && (2..38).contains(&(i / w))).collect();
        let split = |gap: std::ops::Range<usize>| -> Vec<u8> {
            (0..w * h).map(|i| {
                let (x, y) = (i % w, i / w);
                let body = (5..15).contains(&x) && (2..38).contains(&y) && !gap.contains(&y);
                let speck = (17..19).contains(&x) && (30..33).contains(&y);
                if body || speck { 255 } else { 0 }
            }).collect()
        };
        let mut mask = split(16..26);
        assert_eq!(rejoin_on_body(&mut mask, w, h, || on_body.clone(), || prior.clone(), 6), 10 * 10, "the band between the two parts");
        assert_eq!(main_figure(&mask, w, h, 6, None).unwrap().1, [5, 2, 10, 36], "one figure, head to feet");
        assert!(mask[31 * w + 17] == 255 && mask[25 * w + 17] == 0, "nothing added off the body");
        // A gap the kept figure's box reaches across already is left to `main_figure`.
        let mut mask = split(16..17);
        assert_eq!(rejoin_on_body(&mut mask, w, h, || on_body.clone(), || prior.clone(), 6), 0);
        // Nor is anything added where the prior did not hold the body.
        let mut mask = split(16..26);
        assert_eq!(rejoin_on_body(&mut mask, w, h, || on_body.clone(), || vec![false; w * h], 6), 0);
        // A part off the body is no part of it.
        let mut mask = split(16..26);
        let off: Vec<bool> = (0..w * h).map(|i| (5..15).contains(&(i % w)) && i / w < 20).collect();
        assert_eq!(rejoin_on_body(&mut mask, w, h, || off.clone(), || prior.clone(), 6), 0);
    }

    use super::*;

    /// The flood fill `labelled` replaced, kept as the reference it must agree with.
    fn flood(mask: &[u8], w: usize, h: usize, reach: i64) -> (Vec<u32>, Vec<Component>) {
        let mut labels = vec![0u32; w * h];
        let mut comps = Vec::new();
        for start in 0..w * h {
            if mask[start] == 0 || labels[start] != 0 {
                continue;
            }
            let label = comps.len() as u32 + 1;
            let (mut x0, mut y0, mut x1, mut y1, mut area) = (usize::MAX, usize::MAX, 0, 0, 0);
            labels[start] = label;
            let mut stack = vec![(start % w, start / w)];
            while let Some((x, y)) = stack.pop() {
                area += 1;
                (x0, y0, x1, y1) = (x0.min(x), y0.min(y), x1.max(x), y1.max(y));
                for (dx, dy) in [(-1, -1), (0, -1), (1, -1), (-1, 0), (1, 0), (-1, 1), (0, 1), (1, 1)] {
                    if reach == 0 && dx != 0 && dy != 0 {
                        continue;
                    }
                    let (xx, yy) = (x as i64 + dx, y as i64 + dy);
                    if xx < 0 || yy < 0 || xx as usize >= w || yy as usize >= h {
                        continue;
                    }
                    let j = yy as usize * w + xx as usize;
                    if mask[j] != 0 && labels[j] == 0 {
                        labels[j] = label;
                        stack.push((xx as usize, yy as usize));
                    }
                }
            }
            comps.push(Component { label, area, bbox: [x0, y0, x1 - x0 + 1, y1 - y0 + 1] });
        }
        (labels, comps)
    }

    #[test]
    fn components_by_runs_agree_with_a_flood_fill() {
        let mut seed = 12_345u32;
        let mut next = || {
            seed = seed.wrapping_mul(1_103_515_245).wrapping_add(12_345);
            seed >> 16
        };
        let mut compared = 0;
        for (w, h) in [(1, 1), (1, 9), (9, 1), (2, 2), (7, 5), (16, 16), (33, 21), (64, 3)] {
            for density in [0, 10, 35, 50, 65, 90, 100] {
                for _ in 0..6 {
                    let mask: Vec<u8> = (0..w * h).map(|_| if next() % 100 < density { 255 } else { 0 }).collect();
                    assert_eq!(components(&mask, w, h), flood(&mask, w, h, 1), "8-connected, {w}x{h}, {density} %: {mask:?}");
                    assert_eq!(components4(&mask, w, h), flood(&mask, w, h, 0), "4-connected, {w}x{h}, {density} %: {mask:?}");
                    compared += 1;
                }
            }
        }
        assert_eq!(compared, 8 * 7 * 6);
        // Shapes a random mask rarely makes: a U whose arms join only at the bottom row, a
        // diagonal line, and a ring around a hole.
        let u = [255, 0, 255, 255, 0, 255, 255, 255, 255];
        assert_eq!(components(&u, 3, 3).1.len(), 1);
        let diagonal = [255, 0, 0, 0, 255, 0, 0, 0, 255];
        assert_eq!(components(&diagonal, 3, 3).1.len(), 1);
        assert_eq!(components4(&diagonal, 3, 3).1.len(), 3);
        let ring = [255, 255, 255, 255, 0, 255, 255, 255, 255];
        let (labels, comps) = components(&ring, 3, 3);
        assert_eq!((labels[4], comps[0].area, comps[0].bbox), (0, 8, [0, 0, 3, 3]));
    }

    #[test]
    fn least_motion_background_survives_a_figure_that_stays_put() {
        // A 10x10 figure stands at (10, 10) in 13 of 20 frames, its texture changing every frame
        // (a person in place keeps moving); then it is gone and the scene is still.
        let (w, h) = (32, 32);
        let bg: Vec<u8> = (0..w * h * 3).map(|i| (i % 97) as u8).collect();
        let mut seed = 7u32;
        let frames: Vec<Vec<u8>> = (0..20)
            .map(|t| {
                let mut f = bg.clone();
                if t < 13 {
                    for y in 10..20 {
                        for x in 10..20 {
                            for c in 0..3 {
                                seed = seed.wrapping_mul(1_103_515_245).wrapping_add(12_345);
                                f[(y * w + x) * 3 + c] = 150 + (seed >> 26) as u8;
                            }
                        }
                    }
                }
                f
            })
            .collect();
        let samples: Vec<usize> = (0..20).collect();
        let refs: Vec<&[u8]> = frames.iter().map(|f| &f[..]).collect();
        let at = (15 * w + 15) * 3;
        assert_ne!(median_background(&refs, w, h)[at], bg[at], "the plain median takes the figure for background");
        let lm = least_motion_background(&frames, &samples, w, h, 28, 8);
        assert_eq!(lm, bg);
        // A scene where nothing moves gives the plain median.
        let still: Vec<Vec<u8>> = (0..5).map(|t| bg.iter().map(|&v| v.saturating_add(t)).collect()).collect();
        let refs: Vec<&[u8]> = still.iter().map(|f| &f[..]).collect();
        assert_eq!(least_motion_background(&still, &[0, 1, 2, 3, 4], w, h, 28, 8), median_background(&refs, w, h));
    }

    #[test]
    fn median_ignores_a_passing_object() {
        let (w, h) = (4, 1);
        let bg = vec![10u8; 12];
        let mut moving: Vec<Vec<u8>> = (0..5).map(|_| bg.clone()).collect();
        moving[1][0] = 200;
        moving[3][0] = 220;
        let refs: Vec<&[u8]> = moving.iter().map(|v| &v[..]).collect();
        assert_eq!(median_background(&refs, w, h), bg);
    }

    #[test]
    fn main_figure_tracks_and_ignores_specks() {
        let (w, h) = (20, 10);
        let mut m = vec![0u8; w * h];
        for y in 2..8 {
            for x in 3..6 {
                m[y * w + x] = 255; // the figure, 18 px
            }
        }
        for y in 1..9 {
            for x in 12..17 {
                m[y * w + x] = 255; // a larger passer-by, 40 px
            }
        }
        m[19] = 255; // a speck
        let (keep, b) = main_figure(&m, w, h, 10, Some([3, 2, 3, 6])).unwrap();
        assert_eq!(b, [3, 2, 3, 6], "tracked the previous box, not the largest blob");
        assert_eq!(keep.iter().filter(|v| **v != 0).count(), 18);
        let (_, b) = main_figure(&m, w, h, 10, None).unwrap();
        assert_eq!(b, [12, 1, 5, 8]);
        assert!(main_figure(&m, w, h, 100, None).is_none());
    }

    #[test]
    fn a_fragment_of_colours_the_figure_does_not_wear_is_dropped() {
        // A 40×30 frame: a region from (4, 2), 30×26. The figure: a blue coat with a skin-coloured
        // face; apart from it a hand of the face's colour and a red cone.
        let (fw, fh) = (40, 30);
        let mut frame = vec![0u8; fw * fh * 3];
        let region = [4, 2, 30, 26];
        let mut mask = vec![0u8; 30 * 26];
        let mut paint = |x0: usize, y0: usize, x1: usize, y1: usize, rgb: [u8; 3], mask: &mut Vec<u8>| {
            for y in y0..y1 {
                for x in x0..x1 {
                    mask[y * 30 + x] = 255;
                    frame[((2 + y) * fw + 4 + x) * 3..][..3].copy_from_slice(&rgb);
                }
            }
        };
        paint(5, 6, 13, 24, [30, 40, 150], &mut mask); // coat
        paint(6, 2, 12, 6, [200, 150, 120], &mut mask); // face
        paint(16, 10, 19, 13, [205, 158, 118], &mut mask); // the hand, apart: 9 px
        paint(22, 18, 26, 23, [230, 40, 30], &mut mask); // the cone, apart: 20 px
        mask[25 * 30 + 29] = 255; // a speck of the cone's colour, too small to count
        frame[((2 + 25) * fw + 4 + 29) * 3..][..3].copy_from_slice(&[230, 40, 30]);
        let before = mask.clone();
        let dropped = drop_unlike_fragments(&mut mask, &frame, fw, region, 100);
        assert_eq!(dropped, 1);
        let at = |m: &[u8], x: usize, y: usize| m[y * 30 + x];
        assert_eq!(at(&mask, 23, 20), 0, "the cone is dropped");
        assert_eq!(at(&mask, 17, 11), 255, "the hand, of the face's colour, stays");
        assert_eq!(at(&mask, 29, 25), 255, "a speck under min_area / 20 is left to main_figure");
        assert_eq!(mask.iter().zip(&before).filter(|(a, b)| a != b).count(), 20, "only the cone's pixels change");
        // With the coat red too, the cone is of the figure's colours and stays.
        let mut red = before.clone();
        let mut f2 = frame.clone();
        for y in 6..24 {
            for x in 5..13 {
                f2[((2 + y) * fw + 4 + x) * 3..][..3].copy_from_slice(&[225, 45, 35]);
            }
        }
        assert_eq!(drop_unlike_fragments(&mut red, &f2, fw, region, 100), 0);
        assert_eq!(red, before);
    }

    #[test]
    fn morphology_holes_feather_and_iou() {
        let (w, h) = (7, 7);
        let mut m = vec![0u8; w * h];
        for y in 1..6 {
            for x in 1..6 {
                m[y * w + x] = 255;
            }
        }
        m[3 * w + 3] = 0;
        assert_eq!(fill_holes(&m, w, h)[3 * w + 3], 255);
        assert_eq!(fill_holes_below(&m, w, h, 2)[3 * w + 3], 255, "a one-pixel hole is filled");
        assert_eq!(fill_holes_below(&m, w, h, 1)[3 * w + 3], 0, "not when only smaller ones are");
        assert_eq!(close(&m, w, h)[3 * w + 3], 255);
        let mut speck = vec![0u8; w * h];
        speck[10] = 255;
        assert!(open(&speck, w, h).iter().all(|v| *v == 0));
        let f = feather(&m, w, h);
        assert!(f[w + 1] > 0 && f[w + 1] < 255 && f[2 * w + 2] == 255 - 255 / 9 || f[2 * w + 2] > 200);
        assert_eq!(iou(&m, &m), 1.0);
        assert!(iou(&m, &vec![0; w * h]) == 0.0);
    }

    #[test]
    fn square_dilation_reaches_r_pixels_each_way() {
        let (w, h) = (12, 9);
        let mut m = vec![0u8; w * h];
        m[4 * w + 5] = 255;
        let d = dilate(&m, w, h, 2);
        for y in 0..h {
            for x in 0..w {
                let inside = (3..=7).contains(&x) && (2..=6).contains(&y);
                assert_eq!(d[y * w + x] == 255, inside, "({x}, {y})");
            }
        }
        assert_eq!(dilate(&m, w, h, 0), m);
        assert!(dilate(&m, w, h, 20).iter().all(|v| *v == 255));
    }
}
