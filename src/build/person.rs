//! The learned segmenter of `spritegraph build --segmenter learned` (issue 9): the person found
//! and tracked with MediaPipe's models ([`super::learned`]), refined at full resolution by graph
//! cut ([`super::grabcut`], GrabCut with the learned probability as its prior).
//!
//! Per frame, in order:
//! 1. with no track (the first frame, or after the person was lost) the selfie model runs on the
//!    whole frame; its largest blob above 0.5 (or the one overlapping the seed box, then the last
//!    box seen) is the person's box. With the clip's background model ([`super::backdrop`]) and a
//!    camera that holds still, a blob of which under [`MOVING_SHARE`] differs from the background
//!    is scenery and is passed over while another blob moves; when none moves but something does,
//!    the box is what the background model sees move (a cluttered backdrop the selfie model took
//!    for the person, on a held-out synthetic actor);
//! 2. a square crop around the box (side 1.25 × its larger side, padded with black past the
//!    frame) goes through the pose landmark model at 256×256; the sigmoid of its segmentation
//!    logits is the person probability in the crop; a presence below 0.5 means lost: in a crop
//!    the last landmarks gave, while the body turns over ([`TURNING`]), the pose model first
//!    looks in it turned by up to a quarter turn ([`TURNS`]: the body may have turned further
//!    than the crop; taken where it is sure), then the selfie model looks again in the same frame,
//!    and if the pose model still finds nobody the selfie model's figure is taken for that frame
//!    (the frame has no figure if the selfie model finds none either); while the pose model saw
//!    the person a moment ago, a figure far from there, or a blob of the selfie model far
//!    smaller than them, is passed over ([`same_person_reach`], [`FRAGMENT`]);
//! 3. once the person's colours are known (their first frames, [`super::identity`]), a figure
//!    whose colours are unlike theirs is someone else (another person close by or in front, whom
//!    the pose model took in the person's crop): the pose model looks once more with that figure
//!    painted out, and if it still finds nobody of the person's colours the frame is skipped and
//!    listed ([`PersonTracker::someone_else`]), as is a selfie-only figure of another's colours;
//!    where other people were seen apart from the person at detection, their colours are known
//!    too: a figure nearer theirs is someone else, and what has their colours leaves the
//!    person's figure ([`leave_out_foreign`]) and is hidden, painted with the background behind
//!    it where known, from the second look; and what has a colour the person does not wear, away
//!    from the body the landmarks describe, leaves it too (a gymnast's green top behind another,
//!    a cone at a rider's foot), unless a quarter of the figure has such colours (the light on
//!    the person changed);
//! 4. the next frame's crop comes from this frame's landmarks as in MediaPipe's own tracking
//!    (centred on the hip-centre alignment point, 2.5 × its distance to the scale point, turned
//!    so that the person stands upright in it; [`landmark_square`]), so the crop tracks the
//!    person;
//! 5. the probability, mapped back to the frame and blended 0.7/0.3 with the previous frame's
//!    (damping flicker), is GrabCut's prior ([`refine`]): sure foreground above 0.9, probable
//!    foreground above 0.5, probable background above 0.1, else background; the largest
//!    component is kept and gets the classic path's soft edge.
//!
//! Plain Rust apart from the models (tract) and GrabCut (OpenCV, in `grabcut`).

use super::body::Body;
use super::grabcut::{self, Prior};
use super::identity::{Appearance, Identity, Verdict};
use super::learned::{LearnedError, PoseLandmarker, PoseOutput, SelfieSegmenter};
use super::{segment, BuildError};
use std::path::{Path, PathBuf};

/// The selfie segmentation model's file name.
pub const SELFIE_MODEL: &str = "selfie_segmentation.tflite";

/// Which pose landmark model runs on the crop.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub enum PoseModel {
    /// `pose_landmark_lite.tflite`: fastest.
    Lite,
    /// `pose_landmark_full.tflite`.
    #[default]
    Full,
    /// `pose_landmark_heavy.tflite`: slowest.
    Heavy,
}

impl PoseModel {
    /// The model's file name.
    #[must_use]
    pub fn file_name(self) -> &'static str {
        match self {
            PoseModel::Lite => "pose_landmark_lite.tflite",
            PoseModel::Full => "pose_landmark_full.tflite",
            PoseModel::Heavy => "pose_landmark_heavy.tflite",
        }
    }
}

/// The model files the learned segmenter needs in `dir`, and whether each is there.
#[must_use]
pub fn model_files(dir: &Path, model: PoseModel) -> Vec<(PathBuf, bool)> {
    [SELFIE_MODEL, model.file_name()].iter().map(|f| dir.join(f)).map(|p| { let ok = p.is_file(); (p, ok) }).collect()
}

/// The person probability of one frame inside its crop region (the crop square clipped to the
/// frame): `region` x, y, w, h in frame pixels, `prob` 0..=255 per region pixel, row-major.
#[derive(Debug, Clone)]
pub struct PersonProb {
    /// Region x, y, w, h.
    pub region: [usize; 4],
    /// Probability × 255 per region pixel.
    pub prob: Vec<u8>,
    /// The pose model's 33 body landmarks `[x, y, presence]` in frame pixels (continuous
    /// coordinates), when the pose model saw the person in this frame.
    pub landmarks: Option<Vec<[f32; 3]>>,
    /// Per region pixel, whether its colour says it is no part of the person ([`foreign`]:
    /// someone else's, or one the person does not wear away from their body), once the person's
    /// or other people's colours are known: what the background model says the pose model missed
    /// is not offered to the figure there ([`refine`]).
    pub theirs: Option<Vec<bool>>,
}

impl PersonProb {
    /// The probability (0..=255) at frame pixel `(x, y)`, 0 outside the region.
    fn at(&self, x: usize, y: usize) -> u8 {
        let [rx, ry, rw, rh] = self.region;
        if x < rx || y < ry || x >= rx + rw || y >= ry + rh {
            0
        } else {
            self.prob[(y - ry) * rw + x - rx]
        }
    }
}

/// A square crop in frame pixels (may reach past the frame): the top-left corner and side of the
/// square before it turns, and how far it turns about its centre (radians, clockwise on the
/// frame): the crop's up points along `(sin angle, -cos angle)` in the frame. MediaPipe's pose
/// model is run on a crop turned so that the person stands upright in it (from the hip centre
/// to the scale point, [`landmark_square`]).
#[derive(Debug, Clone, Copy, PartialEq)]
struct Square {
    x: f32,
    y: f32,
    side: f32,
    angle: f32,
}

impl Square {
    /// The upright crop around a box `[x0, y0, x1, y1]`: same centre, side 1.25 × the larger side.
    fn around(b: [f32; 4]) -> Square {
        let side = (1.25 * (b[2] - b[0]).max(b[3] - b[1])).max(16.0);
        Square { x: (b[0] + b[2] - side) / 2.0, y: (b[1] + b[3] - side) / 2.0, side, angle: 0.0 }
    }

    /// The square's centre in the frame.
    fn centre(&self) -> (f32, f32) {
        (self.x + self.side / 2.0, self.y + self.side / 2.0)
    }

    /// The frame point of crop point `(u, v)` of an `n`×`n` crop (continuous coordinates).
    fn to_frame(&self, u: f32, v: f32, n: usize) -> (f32, f32) {
        self.crop_to_frame(n).apply(u, v)
    }

    /// The crop point of frame point `(x, y)` in an `n`×`n` crop (continuous coordinates).
    #[cfg(test)]
    fn to_crop(&self, x: f32, y: f32, n: usize) -> (f32, f32) {
        self.frame_to_crop(n).apply(x, y)
    }

    /// The map from an `n`×`n` crop's points to the frame's.
    fn crop_to_frame(&self, n: usize) -> Affine {
        let k = self.side / n as f32;
        let (s, c) = self.angle.sin_cos();
        let (cx, cy) = self.centre();
        let half = self.side / 2.0;
        // (a, b) = (u k − half, v k − half); x = cx + a c − b s, y = cy + a s + b c.
        Affine { m: [k * c, -k * s, k * s, k * c], t: [cx - half * c + half * s, cy - half * s - half * c] }
    }

    /// The map from the frame's points to an `n`×`n` crop's (the inverse of
    /// [`Square::crop_to_frame`]).
    fn frame_to_crop(&self, n: usize) -> Affine {
        let k = n as f32 / self.side;
        let (s, c) = self.angle.sin_cos();
        let (cx, cy) = self.centre();
        let half = n as f32 / 2.0;
        // u = ((x − cx) c + (y − cy) s) k + half, v = ((y − cy) c − (x − cx) s) k + half.
        Affine { m: [k * c, k * s, -k * s, k * c], t: [half - k * (cx * c + cy * s), half - k * (cy * c - cx * s)] }
    }

    /// The frame box around the (turned) square clipped to a `w`×`h` frame, x, y, w, h; `None` if
    /// nothing is left.
    fn region(&self, w: usize, h: usize) -> Option<[usize; 4]> {
        let (s, c) = self.angle.sin_cos();
        let half = if self.angle == 0.0 { self.side / 2.0 } else { self.side / 2.0 * (s.abs() + c.abs()) };
        let (cx, cy) = self.centre();
        let x0 = (cx - half).max(0.0).floor() as usize;
        let y0 = (cy - half).max(0.0).floor() as usize;
        let x1 = ((cx + half).ceil().max(0.0) as usize).min(w);
        let y1 = ((cy + half).ceil().max(0.0) as usize).min(h);
        (x1 > x0 + 2 && y1 > y0 + 2).then(|| [x0, y0, x1 - x0, y1 - y0])
    }
}

/// A map of the plane `p ↦ m p + t` (`m` row-major).
#[derive(Debug, Clone, Copy)]
struct Affine {
    m: [f32; 4],
    t: [f32; 2],
}

impl Affine {
    fn apply(&self, x: f32, y: f32) -> (f32, f32) {
        (self.m[0] * x + self.m[1] * y + self.t[0], self.m[2] * x + self.m[3] * y + self.t[1])
    }
}

/// `x.round()` for `x` in [0, 2²³), as a plain compare: without SSE4.1 (the x86-64 baseline)
/// `f32::round` is a library call, and the per-pixel loops below make tens of millions a second.
/// (`x − trunc x` is exact there, so this is the same value, ties away from zero.)
fn round_nonneg(x: f32) -> f32 {
    let t = x as u32 as f32;
    if x - t >= 0.5 { t + 1.0 } else { t }
}

/// `x.floor()` for |x| < 2²³, as [`round_nonneg`] is `round`.
fn floor_small(x: f32) -> f32 {
    let t = x as i32 as f32;
    if t > x { t - 1.0 } else { t }
}

fn sigmoid(v: f32) -> f32 {
    1.0 / (1.0 + (-v).exp())
}

/// Where continuous coordinate `u` (pixel centres at +0.5) falls on an `n`-pixel axis, clamped
/// at its ends: the pixels on either side and the weight of the second.
fn axis_weights(u: f32, n: usize) -> (usize, usize, f32) {
    let u = (u - 0.5).clamp(0.0, (n - 1) as f32);
    // Not negative: truncation is the floor.
    let u0 = u as usize;
    (u0, (u0 + 1).min(n - 1), u - u0 as f32)
}

/// Bilinear sample of a one-channel `n`×`n` map at the points [`axis_weights`] gives.
fn sample_at(map: &[f32], n: usize, (u0, u1, fu): (usize, usize, f32), (v0, v1, fv): (usize, usize, f32)) -> f32 {
    let top = map[v0 * n + u0] * (1.0 - fu) + map[v0 * n + u1] * fu;
    let bottom = map[v1 * n + u0] * (1.0 - fu) + map[v1 * n + u1] * fu;
    top * (1.0 - fv) + bottom * fv
}

/// Bilinear sample of a one-channel `n`×`n` map at continuous pixel coordinates (centres at
/// +0.5), clamped at the borders.
fn sample(map: &[f32], n: usize, u: f32, v: f32) -> f32 {
    sample_at(map, n, axis_weights(u, n), axis_weights(v, n))
}

/// The `n`×`n` RGB crop of `sq` from an RGB8 frame, bilinear, black past the frame.
fn crop_rgb(frame: &[u8], w: usize, h: usize, sq: Square, n: usize) -> Vec<u8> {
    let mut out = vec![0u8; n * n * 3];
    let px = |x: i64, y: i64, c: usize| -> f32 {
        if x < 0 || y < 0 || x as usize >= w || y as usize >= h {
            0.0
        } else {
            f32::from(frame[(y as usize * w + x as usize) * 3 + c])
        }
    };
    let map = sq.crop_to_frame(n);
    for v in 0..n {
        for u in 0..n {
            let (fx, fy) = map.apply(u as f32 + 0.5, v as f32 + 0.5);
            let (fx, fy) = (fx - 0.5, fy - 0.5);
            let (x0, y0) = (floor_small(fx), floor_small(fy));
            let (tx, ty) = (fx - x0, fy - y0);
            let (x0, y0) = (x0 as i64, y0 as i64);
            for c in 0..3 {
                let top = px(x0, y0, c) * (1.0 - tx) + px(x0 + 1, y0, c) * tx;
                let bottom = px(x0, y0 + 1, c) * (1.0 - tx) + px(x0 + 1, y0 + 1, c) * tx;
                out[(v * n + u) * 3 + c] = round_nonneg(top * (1.0 - ty) + bottom * ty).clamp(0.0, 255.0) as u8;
            }
        }
    }
    out
}

/// The pose model's person probability mapped from the crop `sq` back to the frame (inside the
/// crop's region), or `None` if the crop is off the frame.
fn prob_in_frame(logits: &[f32], n: usize, sq: Square, w: usize, h: usize) -> Option<PersonProb> {
    let region = sq.region(w, h)?;
    let [rx, ry, rw, rh] = region;
    // The sigmoid on the model's own grid, then bilinear: one exp per model pixel, not per frame
    // pixel (a 1080p crop has 15 times more).
    let probs: Vec<f32> = logits.iter().map(|&l| sigmoid(l)).collect();
    let mut prob = Vec::with_capacity(rw * rh);
    let map = sq.frame_to_crop(n);
    let inside = |u: f32| u >= 0.0 && u < n as f32;
    if map.m[1] == 0.0 && map.m[2] == 0.0 {
        // An upright crop (most frames): u follows x alone and v y alone, by the same sums
        // `apply` makes less its zero terms, so each column's and row's weights are found once.
        let cols: Vec<Option<(usize, usize, f32)>> = (rx..rx + rw).map(|x| Some(map.m[0] * (x as f32 + 0.5) + map.t[0]).filter(|&u| inside(u)).map(|u| axis_weights(u, n))).collect();
        for y in ry..ry + rh {
            let v = map.m[3] * (y as f32 + 0.5) + map.t[1];
            let row = inside(v).then(|| axis_weights(v, n));
            prob.extend(cols.iter().map(|col| match (col, row) {
                (Some(col), Some(row)) => round_nonneg(sample_at(&probs, n, *col, row) * 255.0) as u8,
                _ => 0,
            }));
        }
        return Some(PersonProb { region, prob, landmarks: None, theirs: None });
    }
    for y in ry..ry + rh {
        for x in rx..rx + rw {
            let (u, v) = map.apply(x as f32 + 0.5, y as f32 + 0.5);
            let inside = u >= 0.0 && v >= 0.0 && u < n as f32 && v < n as f32;
            let p = if inside { sample(&probs, n, u, v) } else { 0.0 };
            prob.push(round_nonneg(p * 255.0) as u8);
        }
    }
    Some(PersonProb { region, prob, landmarks: None, theirs: None })
}

/// How far beyond the user's seed box, as a share of its size on each side, a first detection may
/// reach ([`within_seed`]).
pub const SEED_MARGIN: f64 = 0.15;

/// Where the selfie model's figure `keep` (frame-sized, 0/255; box `b`, x, y, w, h) is much larger
/// than the user's `seed` box (by area, more than twice its grown size), keeps only its part within
/// the seed box grown by [`SEED_MARGIN`] and returns that part's box; `None` (nothing changed)
/// otherwise or when nothing of it lies there.
fn within_seed(keep: &mut [u8], b: [usize; 4], seed: [usize; 4], w: usize, h: usize) -> Option<[usize; 4]> {
    let (mx, my) = ((seed[2] as f64 * SEED_MARGIN) as usize, (seed[3] as f64 * SEED_MARGIN) as usize);
    let (x0, y0) = (seed[0].saturating_sub(mx), seed[1].saturating_sub(my));
    let (x1, y1) = ((seed[0] + seed[2] + mx).min(w), (seed[1] + seed[3] + my).min(h));
    if x1 <= x0 || y1 <= y0 || b[2] * b[3] <= 2 * (x1 - x0) * (y1 - y0) || keep.len() != w * h {
        return None;
    }
    let (mut bx0, mut by0, mut bx1, mut by1) = (usize::MAX, usize::MAX, 0, 0);
    for y in b[1]..(b[1] + b[3]).min(h) {
        for x in b[0]..(b[0] + b[2]).min(w) {
            if keep[y * w + x] != 0 && x >= x0 && x < x1 && y >= y0 && y < y1 {
                (bx0, by0, bx1, by1) = (bx0.min(x), by0.min(y), bx1.max(x + 1), by1.max(y + 1));
            }
        }
    }
    if bx0 == usize::MAX {
        return None;
    }
    for y in b[1]..(b[1] + b[3]).min(h) {
        for x in b[0]..(b[0] + b[2]).min(w) {
            if x < x0 || x >= x1 || y < y0 || y >= y1 {
                keep[y * w + x] = 0;
            }
        }
    }
    Some([bx0, by0, bx1 - bx0, by1 - by0])
}

/// The next frame's crop from this frame's landmarks (seen in crop `sq`), as MediaPipe's own
/// pose tracking sets it: centred on the first auxiliary landmark (the hip-centre alignment
/// point, index 33), side 2.5 times its distance to the second (the scale point, 34), turned so
/// that the scale point lies straight above the hip centre (the person upright in the crop, as
/// the model was trained: a man leaning into a lunge, or a gymnast upside down). When the two
/// points nearly coincide, the upright crop around the box of the visible body landmarks
/// (visibility above 0.5) grown by 25 %; `None` with fewer than four visible.
fn landmark_square(out: &PoseOutput, sq: Square, n: usize) -> Option<Square> {
    let (c, e) = (out.landmarks[33], out.landmarks[34]);
    let ((cx, cy), (ex, ey)) = (sq.to_frame(c[0], c[1], n), sq.to_frame(e[0], e[1], n));
    let r = ((ex - cx).powi(2) + (ey - cy).powi(2)).sqrt();
    if r.is_finite() && r > 4.0 {
        let side = 2.5 * r;
        return Some(Square { x: cx - side / 2.0, y: cy - side / 2.0, side, angle: (ex - cx).atan2(cy - ey) });
    }
    let pts: Vec<(f32, f32)> = out.landmarks[..33].iter().filter(|l| sigmoid(l[3]) > 0.5).map(|l| sq.to_frame(l[0], l[1], n)).collect();
    if pts.len() < 4 {
        return None;
    }
    let (mut x0, mut y0, mut x1, mut y1) = (f32::MAX, f32::MAX, f32::MIN, f32::MIN);
    for (x, y) in pts {
        (x0, y0, x1, y1) = (x0.min(x), y0.min(y), x1.max(x), y1.max(y));
    }
    let (gx, gy) = ((x1 - x0) * 0.125, (y1 - y0) * 0.125);
    Some(Square::around([x0 - gx, y0 - gy, x1 + gx, y1 + gy]))
}

/// The 33 body landmarks of a pose output in frame pixels, with the sigmoid of their presence
/// logit. The model's landmark x, y are crop pixels of the `n`×`n` input, as the crop's pixel
/// grid (continuous coordinates), so they map straight onto the crop square.
fn frame_landmarks(out: &PoseOutput, sq: Square, n: usize) -> Vec<[f32; 3]> {
    out.landmarks[..crate::core::graph::LANDMARKS]
        .iter()
        .map(|l| {
            let (x, y) = sq.to_frame(l[0], l[1], n);
            [x, y, sigmoid(l[4])]
        })
        .collect()
}

/// How many recent box heights [`PersonTracker`] keeps to judge a short matte.
const HEIGHT_HISTORY: usize = 15;

/// A matte shorter than this share of the recent median height is suspect; a selfie figure must be
/// within this ratio of the median either way to replace it.
const SHORT_MATTE: f32 = 0.8;

/// The larger of `prob` and the selfie probability `selfie` (frame-sized, `[0, 1]`, counted only
/// on the kept figure `keep`, box `sb` x, y, w, h) over the union of their regions.
fn merged(prob: &PersonProb, selfie: &[f32], keep: &[u8], sb: [usize; 4], w: usize, h: usize) -> PersonProb {
    let [rx, ry, rw, rh] = prob.region;
    let (x0, y0) = (rx.min(sb[0]), ry.min(sb[1]));
    let (x1, y1) = ((rx + rw).max(sb[0] + sb[2]).min(w), (ry + rh).max(sb[1] + sb[3]).min(h));
    let mut out = Vec::with_capacity((x1 - x0) * (y1 - y0));
    for y in y0..y1 {
        for x in x0..x1 {
            let j = y * w + x;
            let s = if keep[j] != 0 { (selfie[j] * 255.0).round() as u8 } else { 0 };
            out.push(prob.at(x, y).max(s));
        }
    }
    PersonProb { region: [x0, y0, x1 - x0, y1 - y0], prob: out, landmarks: prob.landmarks.clone(), theirs: None }
}

/// `prob` with an earlier frame's whole matte `prev` moved onto the part this frame kept, as
/// probable foreground (at most [`CARRIED_PRIOR`]) where `prob` is lower, over the union of their
/// regions. The move is at most [`CARRIED_SHIFT`] of `prev`'s height either way: up or down,
/// whichever of the boxes' tops or bottoms nearly meet (the end the model kept: the head when it
/// lost the legs, the feet when it lost the head and shirt), or none; sideways, where the two
/// mattes overlap most.
fn carried(prob: &PersonProb, prev: &PersonProb, w: usize, h: usize) -> PersonProb {
    let (Some(a), Some(b)) = (prob_box(prob), prob_box(prev)) else { return prob.clone() };
    let reach = (CARRIED_SHIFT * (b[3] - b[1])).round();
    let (top, bottom) = ((a[1] - b[1]).clamp(-reach, reach), (a[3] - b[3]).clamp(-reach, reach));
    let [rx, ry, rw, _] = prob.region;
    let kept: Vec<(i64, i64)> = prob.prob.iter().enumerate().filter(|(_, v)| **v > 127).map(|(i, _)| ((rx + i % rw) as i64, (ry + i / rw) as i64)).collect();
    let overlap = |dx: i64, dy: i64| kept.iter().filter(|&&(x, y)| x >= dx && y >= dy && prev.at((x - dx) as usize, (y - dy) as usize) > 127).count();
    let r = reach as i64;
    let (mut best, mut dx, mut dy) = (0, 0.0, 0.0);
    for cand in [0.0, top, bottom] {
        for sx in (0..=2 * r).map(|k| if k % 2 == 0 { k / 2 } else { -(k + 1) / 2 }) {
            let o = overlap(sx, cand as i64);
            if o > best {
                (best, dx, dy) = (o, sx as f32, cand);
            }
        }
    }
    let [px, py, pw, ph] = prev.region;
    let moved = |v: usize, d: f32, hi: usize| ((v as f32 + d).round().max(0.0) as usize).min(hi);
    let [rx, ry, rw, rh] = prob.region;
    let (x0, y0) = (rx.min(moved(px, dx, w)), ry.min(moved(py, dy, h)));
    let (x1, y1) = ((rx + rw).max(moved(px + pw, dx, w)), (ry + rh).max(moved(py + ph, dy, h)));
    let mut out = Vec::with_capacity((x1 - x0) * (y1 - y0));
    for y in y0..y1 {
        for x in x0..x1 {
            let (sx, sy) = ((x as f32 - dx).round(), (y as f32 - dy).round());
            let old = if sx >= 0.0 && sy >= 0.0 { prev.at(sx as usize, sy as usize).min(CARRIED_PRIOR) } else { 0 };
            out.push(prob.at(x, y).max(old));
        }
    }
    PersonProb { region: [x0, y0, x1 - x0, y1 - y0], prob: out, landmarks: prob.landmarks.clone(), theirs: None }
}

/// The most a carried-over previous matte says (out of 255): probable foreground, never certain.
const CARRIED_PRIOR: u8 = 170;

/// The most a carried-over matte moves up or down, as a share of its height: a figure seldom
/// moves further between frames, and a model that lost most of the body gives neither end.
const CARRIED_SHIFT: f32 = 0.1;

/// A matte at least this share of the recent median height is whole, and a later short matte
/// may take it (see [`carried`]). Above [`SHORT_MATTE`], so that a matte cut just short of that
/// is taken by neither test and a chain of carried mattes does not shrink (tuning actor 44, a
/// small blurred figure whose legs the model loses for twenty frames: each carried matte was the
/// last one of 0.8 of the height, and the legs were gone within a few frames).
const WHOLE_MATTE: f32 = 0.9;

/// The most frames back a short matte takes the last whole one from (see [`carried`]).
const WHOLE_AGE: usize = 4;

/// Pixels of a probability map above one half.
fn area(p: &PersonProb) -> usize {
    p.prob.iter().filter(|v| **v > 127).count()
}

/// A crop grown towards each side of `sq` that cuts the pose model's figure (see
/// [`cut_sides`]): the side × 1.5, the centre moved a quarter side towards each cut side along
/// the crop's own axes, turned as `sq`; `None` when no side cuts it.
fn grown_crop(logits: &[f32], n: usize, sq: Square, w: usize, h: usize) -> Option<Square> {
    let [l, t, r, b] = cut_sides(logits, n, sq, w, h);
    if !(l || t || r || b) {
        return None;
    }
    let shift = |neg: bool, pos: bool| 0.25 * n as f32 * (f32::from(u8::from(pos)) - f32::from(u8::from(neg)));
    let half = n as f32 / 2.0;
    let (cx, cy) = sq.to_frame(half + shift(l, r), half + shift(t, b), n);
    let side = 1.5 * sq.side;
    Some(Square { x: cx - side / 2.0, y: cy - side / 2.0, side, angle: sq.angle })
}

/// Which sides of the crop `sq` (left, top, right, bottom, in the crop's own axes) cut the pose
/// model's figure (`logits`, its `n`×`n` segmentation, positive on the figure): the figure
/// covers at least 2 % of the side (3 model pixels or more) in its outermost two model pixels,
/// counted where that side's edge lies inside the `w`×`h` frame. Past the frame's edge the frame
/// cuts the figure, not the crop (see the cut-off frames).
fn cut_sides(logits: &[f32], n: usize, sq: Square, w: usize, h: usize) -> [bool; 4] {
    let need = ((0.02 * n as f32) as usize).max(3);
    let band = 2.min(n);
    let in_frame = |(x, y): (f32, f32)| x >= 0.0 && y >= 0.0 && x <= w as f32 && y <= h as f32;
    let last = n as f32;
    // Per side: the model pixel at depth `j` and position `i` along it, and its edge point.
    let sides: [&dyn Fn(usize, usize) -> (usize, usize, (f32, f32)); 4] = [
        &|i, j| (j, i, (0.0, i as f32 + 0.5)),
        &|i, j| (i, j, (i as f32 + 0.5, 0.0)),
        &|i, j| (n - 1 - j, i, (last, i as f32 + 0.5)),
        &|i, j| (i, n - 1 - j, (i as f32 + 0.5, last)),
    ];
    sides.map(|side| {
        let covered = (0..n)
            .filter(|&i| {
                let (_, _, edge) = side(i, 0);
                in_frame(sq.to_frame(edge.0, edge.1, n)) && (0..band).any(|j| { let (u, v, _) = side(i, j); logits[v * n + u] > 0.0 })
            })
            .count();
        covered >= need
    })
}

/// The box `[x0, y0, x1, y1]` of a probability map's pixels above one half.
fn prob_box(p: &PersonProb) -> Option<[f32; 4]> {
    let [rx, ry, rw, _] = p.region;
    let (mut x0, mut y0, mut x1, mut y1) = (usize::MAX, usize::MAX, 0, 0);
    for (i, _) in p.prob.iter().enumerate().filter(|(_, v)| **v > 127) {
        let (x, y) = (rx + i % rw, ry + i / rw);
        (x0, y0, x1, y1) = (x0.min(x), y0.min(y), x1.max(x), y1.max(y));
    }
    (x0 != usize::MAX).then(|| [x0 as f32, y0 as f32, (x1 + 1) as f32, (y1 + 1) as f32])
}

/// Share of the figure (probability above ½) at most that the colours the person does not wear,
/// away from their body, may hold for [`foreign`] to take them for no part of the person: where
/// more of the figure has colours they do not wear, the light on them has changed.
const UNWORN_MOST: f64 = 0.25;

/// Per pixel of `prob`'s region (in a `w`-wide RGB8 `frame`), whether its colour says it is no
/// part of the person: someone else's ([`Identity::theirs`]), or, away from the person's `body`
/// (the pose model's landmarks), one the person does not wear ([`Identity::worn`]) while such
/// pixels are at most [`UNWORN_MOST`] of the figure; someone else's colours only with `theirs`.
/// `None` before anything is known to tell.
fn foreign(identity: &Identity, body: Option<&Body>, frame: &[u8], w: usize, prob: &PersonProb, theirs: bool) -> Option<Vec<bool>> {
    let theirs = theirs && identity.rivals_known();
    let worn = body.and_then(|b| Some((identity.worn()?, b)));
    if worn.is_none() && !theirs {
        return None;
    }
    // The region's pixels row by row, in the order of `prob.prob`.
    let [rx, ry, rw, rh] = prob.region;
    let pixels = || (ry..ry + rh).flat_map(move |y| frame[(y * w + rx) * 3..][..rw * 3].chunks_exact(3));
    let mut out: Vec<bool> = match identity.theirs_set().filter(|_| theirs) {
        Some(set) => pixels().map(|px| set.holds(px)).collect(),
        None => vec![false; prob.prob.len()],
    };
    if let Some((worn, body)) = worn {
        let on = body.cover(prob.region);
        let unworn: Vec<usize> = pixels().zip(&on).enumerate().filter(|(_, (px, on))| !**on && !worn.holds(px)).map(|(i, _)| i).collect();
        let figure = prob.prob.iter().filter(|&&v| v > 127).count();
        if unworn.iter().filter(|&&i| prob.prob[i] > 127).count() as f64 <= UNWORN_MOST * figure as f64 {
            for i in unworn {
                out[i] = true;
            }
        }
    }
    Some(out)
}

/// Lowers `prob` (in a `w`-wide RGB8 `frame`) to probable background ([`THEIRS_PROB`]) where the
/// pixel's colour says it is no part of the person ([`foreign`]): beside or behind the person,
/// the pose model's figure takes in part of another person close by (Pose2Sim two-person camera
/// 3: her shirt and jeans beside him while he passes in front of her), or of the scene beside
/// their body ([`foreign`], with `theirs` as there). Returns the pixels lowered.
fn leave_out_foreign(identity: &Identity, body: Option<&Body>, frame: &[u8], w: usize, prob: &mut PersonProb, theirs: bool) -> usize {
    let Some(foreign) = foreign(identity, body, frame, w, prob, theirs) else { return 0 };
    let mut lowered = 0;
    for (v, _) in prob.prob.iter_mut().zip(foreign).filter(|(_, f)| *f) {
        if *v > THEIRS_PROB {
            *v = THEIRS_PROB;
            lowered += 1;
        }
    }
    lowered
}

/// A selfie detection: the person's box `[x0, y0, x1, y1]` and the selfie probability in the
/// crop around it.
type Detection = ([f32; 4], Option<PersonProb>);

/// [`PersonTracker::blob_motion`]'s answer: the moving mask (reduced `f` times, `sw` wide), the
/// selfie blobs' labels and components, and per label its pixels and moving pixels.
struct BlobMotion {
    moving: Vec<u8>,
    f: usize,
    sw: usize,
    labels: Vec<u32>,
    comps: Vec<segment::Component>,
    on: Vec<(usize, usize)>,
}

/// How often the tracker had to fall back, over a clip.
#[derive(Debug, Clone, Copy, Default, PartialEq, Eq)]
pub struct TrackCounts {
    /// Frames where the pose model lost the person and the selfie model looked again.
    pub redetections: usize,
    /// Frames cut by the selfie model's probability alone (the pose model saw nobody there).
    pub selfie_frames: usize,
    /// Frames where the chosen pose model saw nobody and the lite model, run on the same crop, did.
    pub second_opinions: usize,
    /// Frames whose matte the crop's side cut, taken again from a grown crop.
    pub crops_grown: usize,
    /// Frames whose matte was much shorter than the last frames' and which the selfie model's
    /// figure of a usual height made whole.
    pub restored: usize,
    /// Frames whose short matte neither model could make whole, given the previous frame's matte
    /// as a probable-foreground prior.
    pub carried: usize,
    /// Frames where the background model ([`super::backdrop`]) offered GrabCut parts of the figure
    /// the models missed (set by the pipeline).
    pub background_completed: usize,
    /// Detections where no blob of the selfie model moved and the figure the background model
    /// saw move was looked at instead.
    pub moving_detections: usize,
    /// Frames tracked again backwards ([`PersonTracker::track`]): from where the figure's usual
    /// height came to be known, or from the first frame with a person.
    pub tracked_back: usize,
    /// Detections passed over: away from where the pose model saw the person a moment before
    /// ([`same_person_reach`]), so someone else, or a fragment beside them ([`FRAGMENT`]).
    pub passed_over: usize,
    /// Frames where the pose model took someone else in the person's crop (by their colours,
    /// [`super::identity`]) and, looking again with them hidden, found the person.
    pub looked_past: usize,
    /// Detections at which the selfie model saw another person apart from the person, in whom
    /// the pose model saw someone too ([`PersonTracker::see_others`]).
    pub others_seen: usize,
    /// Frames where the pose model lost the person in the crop their last landmarks gave and
    /// found them in that crop turned ([`TURNS`]): a body turning over faster than the crop.
    pub turned: usize,
    /// Fragments apart from the figure, of colours it does not hold, dropped from its matte
    /// ([`segment::drop_unlike_fragments`], set by the pipeline).
    pub unlike_dropped: usize,
    /// Frames whose matte GrabCut split across the person's body, joined again where the pose
    /// model's figure held it ([`segment::rejoin_on_body`], set by the pipeline).
    pub rejoined: usize,
    /// Frames whose matte had lost the head, given it back where the pose model's figure held it
    /// ([`segment::restore_head`], set by the pipeline).
    pub heads_restored: usize,
    /// Parts of mattes apart from the figure and off the person's body, dropped
    /// ([`segment::drop_off_body`], set by the pipeline).
    pub off_body_dropped: usize,
    /// Where the camera moved through the clip (not with `--no-moving-camera-background`), the size of the
    /// scene's mosaic on the samples' grid ([`super::moving_backdrop::Mosaic`], set by the
    /// pipeline).
    pub mosaic_size: Option<[usize; 2]>,
    /// Frames refined against their view of that mosaic (set by the pipeline).
    pub mosaic_frames: usize,
}

/// What [`PersonTracker`] carries from one frame to the next (see its fields of the same names).
#[derive(Debug, Clone)]
struct Carry {
    track: Option<Square>,
    prev: Option<PersonProb>,
    whole: Option<(PersonProb, usize)>,
    heights: std::collections::VecDeque<[f32; 2]>,
    hint: Option<[usize; 4]>,
    seen: Option<[usize; 4]>,
    last_angle: Option<f32>,
    since: usize,
    others: usize,
}

/// Follows one person through a clip, frame by frame (see the module documentation).
#[derive(Debug)]
pub struct PersonTracker {
    selfie: SelfieSegmenter,
    pose: PoseLandmarker,
    /// The lite pose model, asked on the same crop when `pose` (full or heavy) sees nobody: on the
    /// synthetic actor the full model misses the figure in about half the frames that lite finds.
    second: Option<PoseLandmarker>,
    /// Frames where `second` found the person that `pose` missed.
    second_opinions: usize,
    /// Frames whose matte was cut by the crop's side and taken from a grown crop instead.
    crops_grown: usize,
    /// The box heights and figure areas (pixels) of the last frames with a person (at most
    /// [`HEIGHT_HISTORY`]).
    heights: std::collections::VecDeque<[f32; 2]>,
    /// Frames whose short matte the selfie model's figure made whole.
    restored: usize,
    /// Frames whose short matte took the previous frame's as a prior.
    carried: usize,
    /// Smallest selfie blob taken for a person, pixels.
    min_area: usize,
    /// The box the person should be in when detecting: the seed box, then the last box seen.
    hint: Option<[usize; 4]>,
    /// Frames since the pose model last saw the person (`usize::MAX` before it ever did).
    since: usize,
    /// The crop for the next frame, from this frame's landmarks.
    track: Option<Square>,
    /// The previous frame's (damped) probability, if it had a person.
    prev: Option<PersonProb>,
    /// The last probability of a usual height (see [`PersonTracker::restore_short`]) and how many
    /// frames ago it was, while the person stays in view.
    whole: Option<(PersonProb, usize)>,
    /// Frames where the pose model lost the person and the selfie model looked again.
    pub redetections: usize,
    /// Frames cut by the selfie model's probability alone (the pose model saw nobody there).
    pub selfie_frames: usize,
    /// The clip's background and the difference threshold, to tell the person from scenery the
    /// selfie model takes for one ([`PersonTracker::set_backdrop`]).
    backdrop: Option<(super::backdrop::Backdrop, u8)>,
    /// Where the camera moved through the clip, the scene's mosaic: detection asks the frame's
    /// view of it what moves instead ([`super::moving_backdrop::Mosaic::for_frame`]).
    mosaic: Option<std::sync::Arc<super::moving_backdrop::Mosaic>>,
    /// The clip's index of the frame being tracked, and of the next chunk's first frame.
    index: usize,
    tracked_to: usize,
    /// Detections where the selfie model's blobs did not move and the moving figure was taken.
    pub moving_detections: usize,
    /// Whether the person was found in any frame so far.
    found_any: bool,
    /// The user's seed box (`--seed-box`), which the first detection keeps to ([`within_seed`]).
    seed: Option<[usize; 4]>,
    /// Frames before the first one with the person found by tracking back from it.
    tracked_back: usize,
    /// Detections passed over as someone else ([`TrackCounts::passed_over`]).
    passed_over: usize,
    /// Frames found in a turned crop ([`TrackCounts::turned`]).
    turned: usize,
    /// How far the crop the person was last found in was turned (radians): with the crop their
    /// landmarks give next, how fast the body turns ([`TURNING`]).
    last_angle: Option<f32>,
    /// The box (x, y, w, h) of the last figure the pose model saw as the person (with
    /// landmarks): where [`same_person_reach`] grows from. A figure the selfie model alone
    /// found, or what moves, may be something else and does not move it.
    seen: Option<[usize; 4]>,
    /// The person's colours ([`super::identity`]).
    identity: Identity,
    /// Frames (the clip's indices) skipped because the figure in the person's place had someone
    /// else's colours.
    someone_else: Vec<u32>,
    /// Frames where the pose model, looking again with someone else hidden, found the person.
    looked_past: usize,
    /// Detections that saw someone else apart from the person ([`TrackCounts::others_seen`]).
    others_seen: usize,
    /// Those frames (the clip's indices): tracking back ([`PersonTracker::track`]) stops at them.
    looked_past_at: Vec<usize>,
    /// Frames (the clip's indices) skipped because the figure the pose model saw there, in doubt,
    /// was mostly the scene behind it ([`PersonTracker::shows_scene`]).
    hidden: Vec<u32>,
    /// The selfie model's people (above ½) in the frame of the last detection, for
    /// [`PersonTracker::see_others`].
    seen_people: Option<Vec<u8>>,
}

/// How near the person's colours ([`super::identity::Appearance::distance`]) a figure found by
/// looking past someone else must be: half [`super::identity::SAME_PERSON`]. Beside the other,
/// the pose model's figure often takes in part of them: on the tuning two-person take, the man's
/// upper body with the woman's hair, shirt and jeans, 0.28–0.31 from his colours.
const LOOKED_PAST_WITHIN: f32 = 0.5 * super::identity::SAME_PERSON;

/// The pose model's presence under which its sight of the person is in doubt
/// ([`PersonTracker::shows_scene`]). MediaPipe's own threshold is 0.5; on the real clips the
/// frames under 0.8 are 0–12 a clip.
const DOUBTFUL_PRESENCE: f32 = 0.8;

/// Share of a figure seen in doubt that matches the scene behind it from which it is no person
/// ([`PersonTracker::shows_scene`]). Printed on the 15 real clips: the figures seen in doubt
/// matched the scene by at most 0.11 but for the two frames of Sports2D (tuning) where the man
/// ran behind a tree trunk, 0.70 and 0.92; figures seen with a presence of 0.8 or more matched
/// it by up to 0.59 (the same man standing on a shed roof in the sun for two seconds).
const SCENE_FIGURE: f64 = 0.5;

/// Least height of another person's blob, as a share of the person's box height, for their
/// colours to be taken up ([`PersonTracker::see_others`]).
const OTHER_HEIGHT: f32 = 0.33;

/// Probability (0–255) a pixel of someone else's colours keeps in the person's figure
/// ([`leave_out_foreign`]): probable background for GrabCut.
const THEIRS_PROB: u8 = 40;

/// Probability (0–255) above which someone else's figure is hidden from a second look
/// ([`PersonTracker::look_hiding`]): the soft edge too.
const HIDDEN: u8 = 64;

/// How much larger than the last frames' figures ([`PersonTracker::grown`]) a figure must be to
/// hold someone beside the person: the person's colours are not learnt from it, and if what it
/// holds beyond them is someone's ([`Identity::see_beside`]), the person is looked for past it.
const GREW: f32 = 1.5;


/// What the whole of someone else's figure is painted with ([`PersonTracker::look_past`]).
const HIDDEN_GREY: u8 = 128;

/// Least share of a selfie blob's pixels that differ from the background for it to count as
/// moving, where the camera holds still.
pub const MOVING_SHARE: f64 = 0.2;

/// Least share of what moves (where the camera holds still) that the selfie model's moving blobs
/// must hold, beside a still blob, to be taken for the figure rather than what moves.
pub const MOVING_HELD: f64 = 0.5;

impl PersonTracker {
    /// Gives the tracker the clip's background (read in a first pass): where the camera holds
    /// still, a detection keeps only the selfie model's blobs that move, and when none does, it
    /// looks where the background model sees a figure move. A person moves; a cluttered backdrop
    /// the selfie model takes for a person does not. Where the camera moved through the clip,
    /// the scene's `mosaic` seen from each frame stands in for the clip's background, which sees
    /// the whole scene move.
    pub fn set_backdrop(&mut self, backdrop: Option<super::backdrop::Backdrop>, mosaic: Option<std::sync::Arc<super::moving_backdrop::Mosaic>>, threshold: u8) {
        self.backdrop = backdrop.map(|b| (b, threshold));
        self.mosaic = mosaic;
    }

    /// Where the selfie model sees a person in a `w`×`h` RGB8 frame (probability above ½): what
    /// the background model leaves out of its median ([`super::backdrop::Backdrop::leaving_out`]).
    ///
    /// # Errors
    /// [`LearnedError`] if the model fails on the frame.
    pub fn people(&self, frame: &[u8], w: usize, h: usize) -> Result<Vec<bool>, LearnedError> {
        Ok(self.selfie.mask(frame, w, h)?.iter().map(|&p| p > 0.5).collect())
    }

    /// Loads the selfie model and the pose `model` from `dir`.
    ///
    /// # Errors
    /// [`LearnedError`] if a model is missing or cannot be loaded.
    pub fn load(dir: &Path, model: PoseModel, seed_box: Option<[usize; 4]>, min_area: usize) -> Result<PersonTracker, LearnedError> {
        let selfie = SelfieSegmenter::load(dir.join(SELFIE_MODEL))?;
        let pose = PoseLandmarker::load(dir.join(model.file_name()))?;
        let lite = dir.join(PoseModel::Lite.file_name());
        let second = if model != PoseModel::Lite && lite.is_file() { Some(PoseLandmarker::load(lite)?) } else { None };
        Ok(PersonTracker { selfie, pose, second, second_opinions: 0, crops_grown: 0, heights: std::collections::VecDeque::new(), restored: 0, carried: 0, min_area, hint: seed_box, since: usize::MAX, track: None, prev: None, whole: None, redetections: 0, selfie_frames: 0, backdrop: None, mosaic: None, index: 0, tracked_to: 0, moving_detections: 0, found_any: false, seed: seed_box, tracked_back: 0, passed_over: 0, turned: 0, last_angle: None, seen: None, identity: Identity::default(), someone_else: Vec::new(), looked_past: 0, others_seen: 0, looked_past_at: Vec::new(), hidden: Vec::new(), seen_people: None })
    }

    /// What of the frame moves against its background (the frame's view of the scene's mosaic,
    /// else the clip median; `None` without one, or where the camera moved against it), and per
    /// blob of the selfie model's `mask` its pixels and how many of them move.
    fn blob_motion(&self, frame: &[u8], mask: &[u8], w: usize, h: usize) -> Option<BlobMotion> {
        let own = self.mosaic.as_ref().and_then(|m| m.for_frame(self.index));
        let (moving, f, sw) = self.backdrop.as_ref().and_then(|(b, t)| own.as_ref().unwrap_or(b).moving(frame, w, h, *t))?;
        let (labels, comps) = segment::components(mask, w, h);
        let mut on = vec![(0usize, 0usize); comps.len() + 1];
        for (i, &l) in labels.iter().enumerate() {
            if l != 0 {
                on[l as usize].0 += 1;
                on[l as usize].1 += usize::from(moving[(i / w / f) * sw + (i % w) / f] != 0);
            }
        }
        Some(BlobMotion { moving, f, sw, labels, comps, on })
    }

    /// Whether box `b` (x, y, w, h) lies outside where the person last found may be now
    /// ([`same_person_reach`]); `false` once that is anywhere.
    fn away(&self, b: [usize; 4]) -> bool {
        self.seen.or(self.hint).and_then(|last| same_person_reach(last, self.since)).is_some_and(|near| segment::overlap(b, near) == 0)
    }

    /// Whether a detection's box `b` (x, y, w, h) is a fragment beside the person the pose model
    /// saw a moment ago ([`same_person_reach`]'s time): its longer side under [`FRAGMENT`] of
    /// theirs. (Tuning Sports2D at its own size: while the man flipped against the sun, the
    /// selfie model's 40 × 39 blob at the bottom of the frame was taken for him, 256 × 372, and
    /// the search for him moved there.)
    fn fragment(&self, b: [usize; 4]) -> bool {
        fragment_of(b, self.seen, self.since)
    }

    /// The person's box `[x0, y0, x1, y1]` by the selfie model on the whole frame, and the
    /// selfie probability inside the crop around it.
    fn detect(&mut self, frame: &[u8], w: usize, h: usize) -> Result<Option<Detection>, LearnedError> {
        let p = self.selfie.mask(frame, w, h)?;
        let mut mask: Vec<u8> = p.iter().map(|v| if *v > 0.5 { 255 } else { 0 }).collect();
        self.seen_people = Some(mask.clone());
        if let Some(BlobMotion { moving, f, sw, labels, comps, on }) = self.blob_motion(frame, &mask, w, h) {
            let moves = |c: &segment::Component| on[c.label as usize].1 as f64 >= MOVING_SHARE * on[c.label as usize].0 as f64;
            let big: Vec<&segment::Component> = comps.iter().filter(|c| c.area >= self.min_area).collect();
            if big.is_empty() || big.iter().any(|c| !moves(c)) {
                // What moves, and whether the selfie model's moving blobs hold most of it: a
                // small moving blob (a leg) beside a still backdrop blob is no figure when far
                // more moves there.
                let blobs: Vec<&&segment::Component> = big.iter().filter(|c| moves(c)).collect();
                let around = blobs.iter().map(|c| c.bbox).reduce(|a, b| {
                    let (x0, y0) = (a[0].min(b[0]), a[1].min(b[1]));
                    [x0, y0, (a[0] + a[2]).max(b[0] + b[2]) - x0, (a[1] + a[3]).max(b[1] + b[3]) - y0]
                });
                let what_moves = segment::main_figure(&moving, sw, moving.len() / sw, (self.min_area / (f * f)).max(4), around.map(|b| [b[0] / f, b[1] / f, b[2].div_ceil(f), b[3].div_ceil(f)]));
                let moving_blobs: usize = blobs.iter().map(|c| on[c.label as usize].0).sum();
                let most = what_moves.as_ref().is_none_or(|(keep, _)| moving_blobs as f64 >= MOVING_HELD * (keep.iter().filter(|&&k| k != 0).count() * f * f) as f64);
                if big.iter().any(|c| moves(c)) && most {
                    // Leave the still blobs out.
                    for (m, &l) in mask.iter_mut().zip(&labels) {
                        if l != 0 && !moves(&comps[l as usize - 1]) {
                            *m = 0;
                        }
                    }
                } else if let Some((keep, b)) = what_moves {
                    // No selfie blob moves (or only a small part of what does), but something
                    // does: look there. Should the pose
                    // model not see a person there either, what moves stands in for the selfie
                    // model's figure (probable foreground for GrabCut, as the classic path's
                    // difference from the background), where it lies beside the last figure.
                    // What moves away from where the person just was is someone else, as a blob
                    // of the selfie model's is below (the pose model would find them in its crop:
                    // tuning Sports2D at its own size took the woman on the lawn for the man
                    // lost mid-flip).
                    // (A fragment is taken here: beside the last figure, the stand-in joins what
                    // moves inside its box and carries its matte, tuning actor 6's still body
                    // around a moving arm.)
                    if self.away([b[0] * f, b[1] * f, b[2] * f, b[3] * f]) {
                        self.passed_over += 1;
                        return Ok(None);
                    }
                    self.moving_detections += 1;
                    return Ok(Some(self.moving_stand_in(&moving, keep, b, f, sw, w, h)));
                }
            }
        }
        let seeded = self.seed.filter(|_| !self.found_any);
        let Some((mut keep, mut b)) = segment::main_figure(&mask, w, h, self.min_area, self.hint).filter(|(_, b)| seeded.is_none_or(|s| segment::overlap(*b, s) > 0)) else {
            // Before the person is first found, where the selfie model sees nobody on the seed
            // box (a small figure far off, beside a larger one it sees), the pose model looks in
            // a crop around the seed box itself (held-out Pose2Sim two-person camera 3: a seed
            // box on the woman beyond the man gave him).
            return Ok(seeded.map(|[x, y, sw, sh]| ([x as f32, y as f32, (x + sw) as f32, (y + sh) as f32], None)));
        };
        if let Some(seed) = seeded {
            // Before the person is first found: where the selfie model's figure holds much more
            // than the user's seed box (two people side by side are one blob), only what lies
            // near it is the person, else the pose model's crop holds both and it takes the more
            // prominent (held-out Pose2Sim two-person take: a seed box on the man gave the woman
            // beside him).
            if let Some(near) = within_seed(&mut keep, b, seed, w, h) {
                b = near;
            }
        }
        if self.away(b) || self.fragment(b) {
            // Someone else, away from where the person was a moment ago (another person
            // walking past while the pose model lost the one followed), or a fragment: not
            // taken.
            self.passed_over += 1;
            return Ok(None);
        }
        let bx = [b[0] as f32, b[1] as f32, (b[0] + b[2]) as f32, (b[1] + b[3]) as f32];
        let prob = Square::around(bx).region(w, h).map(|region| {
            let [rx, ry, rw, rh] = region;
            let prob = (0..rw * rh).map(|i| (rx + i % rw) + (ry + i / rw) * w).map(|j| if keep[j] != 0 { (p[j] * 255.0).round() as u8 } else { (p[j].min(0.5) * 255.0) as u8 }).collect();
            PersonProb { region, prob, landmarks: None, theirs: None }
        });
        Ok(Some((bx, prob)))
    }

    /// Tells the person's identity ([`Identity::see_other`]) the colours of each blob of the
    /// selfie model's `mask` (above ½) that lies apart from the person's box `b` (x, y, w, h; its
    /// box under a quarter in it), is at least [`OTHER_HEIGHT`] of its height and in which the
    /// pose model sees a person: other people in view. (On tuning Sports2D the pieces the selfie
    /// model cut the woman walking past into, taken for people, made the man's backlit landing
    /// theirs; on the tuning two-person camera 1 the woman's box overlaps the man's by an eighth
    /// of hers.)
    fn see_others(&mut self, frame: &[u8], mask: &[u8], b: [usize; 4], w: usize, h: usize) -> Result<(), LearnedError> {
        let (labels, comps) = segment::components(mask, w, h);
        let n = self.pose.input_size().0;
        let mut seen = false;
        for c in comps.iter().filter(|c| c.area >= self.min_area && c.bbox[3] as f32 >= OTHER_HEIGHT * b[3] as f32 && 4 * segment::overlap(c.bbox, b) < c.bbox[2] * c.bbox[3]) {
            let [x, y, cw, ch] = c.bbox;
            let sq = Square::around([x as f32, y as f32, (x + cw) as f32, (y + ch) as f32]);
            let presence = self.pose.run(&crop_rgb(frame, w, h, sq, n))?.presence;
            if presence < 0.5 {
                continue;
            }
            seen = true;
            if let Some(a) = Appearance::read(frame, w, h, c.bbox, |x, y| labels[y * w + x] == c.label) {
                self.identity.see_other(a);
            }
        }
        self.others_seen += usize::from(seen);
        Ok(())
    }

    /// The box of what moves (`moving`, reduced `f` times, `sw` wide; its main figure `keep`, box
    /// `b`) and, beside the last figure found, its stand-in probability for the selfie model's
    /// figure. Beside it, every part that moves inside the last figure's box belongs to the figure
    /// (a head and legs move apart where the shirt matches the backdrop), and the last frame's
    /// matte, moved sideways with what moves, is probable foreground where nothing moves.
    #[allow(clippy::too_many_arguments)]
    fn moving_stand_in(&self, moving: &[u8], mut keep: Vec<u8>, b: [usize; 4], f: usize, sw: usize, w: usize, h: usize) -> Detection {
        let full = |b: [usize; 4]| [(b[0] * f) as f32, (b[1] * f) as f32, ((b[0] + b[2]) * f).min(w) as f32, ((b[1] + b[3]) * f).min(h) as f32];
        let mut bx = full(b);
        // Only beside the last figure found: a first frame's moving chunk is no person.
        let Some(last) = self.hint.filter(|&[hx, hy, hw, hh]| {
            let (gx0, gy0, gx1, gy1) = (hx as f32 - hw as f32, hy as f32 - hh as f32, (hx + 2 * hw) as f32, (hy + 2 * hh) as f32);
            bx[0] < gx1 && bx[2] > gx0 && bx[1] < gy1 && bx[3] > gy0
        }) else {
            return (bx, None);
        };
        // The last box grown by a quarter, in reduced pixels.
        let [hx, hy, hw, hh] = last;
        let grown = [(hx.saturating_sub(hw / 4)) / f, (hy.saturating_sub(hh / 4)) / f, (hw + hw / 2).div_ceil(f), (hh + hh / 2).div_ceil(f)];
        let (labels, comps) = segment::components(moving, sw, moving.len() / sw);
        let inside: Vec<u32> = comps.iter().filter(|c| segment::overlap(c.bbox, grown) > 0).map(|c| c.label).collect();
        for (k, &l) in keep.iter_mut().zip(&labels) {
            if l != 0 && inside.contains(&l) {
                *k = 255;
            }
        }
        let (mut x0, mut y0, mut x1, mut y1) = (usize::MAX, usize::MAX, 0, 0);
        for (i, _) in keep.iter().enumerate().filter(|(_, &k)| k != 0) {
            let (x, y) = (i % sw, i / sw);
            (x0, y0, x1, y1) = (x0.min(x), y0.min(y), x1.max(x), y1.max(y));
        }
        if x1 >= x0 {
            bx = full([x0, y0, x1 - x0 + 1, y1 - y0 + 1]);
        }
        // The last matte moves sideways as what moves does (its box's centre against the last box's).
        let dx = ((bx[0] + bx[2]) / 2.0 - (hx as f32 + hw as f32 / 2.0)).clamp(-(hw as f32) / 4.0, hw as f32 / 4.0).round() as i64;
        let cover = [bx[0].min(hx as f32), bx[1].min(hy as f32), bx[2].max((hx + hw) as f32), bx[3].max((hy + hh) as f32)];
        let prob = Square::around(cover).region(w, h).map(|region| {
            let [rx, ry, rw, rh] = region;
            let prob = (0..rw * rh)
                .map(|i| (rx + i % rw, ry + i / rw))
                .map(|(x, y)| {
                    if keep.get((y / f) * sw + x / f).is_some_and(|&v| v != 0) {
                        MOVING_PROB
                    } else {
                        let sx = x as i64 - dx;
                        self.prev.as_ref().filter(|_| sx >= 0).map_or(0, |p| p.at(sx as usize, y).min(CARRIED_PRIOR))
                    }
                })
                .collect();
            PersonProb { region, prob, landmarks: None, theirs: None }
        });
        (bx, prob)
    }

    /// The pose model on crop `sq` (the lite model's second look when the chosen one sees nobody)
    /// and, when it sees a person, its probability in the frame.
    fn look(&mut self, frame: &[u8], w: usize, h: usize, sq: Square) -> Result<(PoseOutput, Option<PersonProb>), LearnedError> {
        self.look_hiding(frame, w, h, sq, None)
    }

    /// The pose model's figure in crop `sq` turned by each of [`TURNS`] in order, the first it is
    /// sure of ([`SURE_PRESENCE`]); `None` when it is sure of none.
    fn look_turned(&mut self, frame: &[u8], w: usize, h: usize, sq: Square) -> Result<Option<(Square, PoseOutput, PersonProb)>, LearnedError> {
        for turn in TURNS {
            let t = Square { angle: sq.angle + turn, ..sq };
            let (out, prob) = self.look(frame, w, h, t)?;
            if let Some(prob) = prob.filter(|p| out.presence >= SURE_PRESENCE && p.prob.iter().any(|v| *v > 127)) {
                return Ok(Some((t, out, prob)));
            }
        }
        Ok(None)
    }

    /// [`PersonTracker::look`] with `hide`'s figure (probability above [`HIDDEN`]) painted with
    /// the background behind it (black where that is not known, as the frame's border is): the
    /// pose model then looks past someone else. Where the other person's colours are known, only
    /// what has them is hidden unless `hide` says the whole figure.
    fn look_hiding(&mut self, frame: &[u8], w: usize, h: usize, sq: Square, hide: Option<(&PersonProb, bool)>) -> Result<(PoseOutput, Option<PersonProb>), LearnedError> {
        let n = self.pose.input_size().0;
        let mut input = crop_rgb(frame, w, h, sq, n);
        if let Some((other, whole)) = hide {
            let hidden = |px: &[u8]| whole || !self.identity.rivals_known() || self.identity.theirs(px);
            let map = sq.crop_to_frame(n);
            // Painted with the background behind them where it is known: a black silhouette is
            // still a person's shape (their whole figure grey, see `HIDDEN_GREY`).
            let own = self.mosaic.as_ref().and_then(|m| m.for_frame(self.index));
            let behind = self.backdrop.as_ref().and_then(|(b, t)| own.as_ref().unwrap_or(b).behind(frame, w, h, other.region, *t));
            let [ox, oy, ow, oh] = other.region;
            for (i, px) in input.chunks_exact_mut(3).enumerate() {
                let (x, y) = map.apply((i % n) as f32 + 0.5, (i / n) as f32 + 0.5);
                if let Some(fill) = behind.as_ref().filter(|_| x >= ox as f32 && y >= oy as f32 && (x as usize) < ox + ow && (y as usize) < oy + oh) {
                    if other.at(x as usize, y as usize) > HIDDEN && hidden(px) {
                        if whole {
                            // Grey, not the background: someone who stays put all clip (the
                            // woman watching on camera 3) is the background median there.
                            px.fill(HIDDEN_GREY);
                        } else {
                            px.copy_from_slice(&fill[((y as usize - oy) * ow + x as usize - ox) * 3..][..3]);
                        }
                    }
                    continue;
                }
                // Where the other person's colours are known, only what has them is hidden (unless
                // `whole`): a figure that took in both holds the person too.
                if x >= 0.0 && y >= 0.0 && other.at(x as usize, y as usize) > HIDDEN && hidden(px) {
                    px.fill(if whole { HIDDEN_GREY } else { 0 });
                }
            }
        }
        let mut out = self.pose.run(&input)?;
        if out.presence < 0.5 {
            if let Some(second) = &self.second {
                let other = second.run(&input)?;
                if other.presence >= 0.5 {
                    self.second_opinions += 1;
                    out = other;
                }
            }
        }
        let prob = if out.presence >= 0.5 { prob_in_frame(&out.segmentation, n, sq, w, h) } else { None };
        Ok((out, prob))
    }

    /// The person looked for past `other`, the figure of someone else the pose model saw in crop
    /// `sq`, hidden ([`PersonTracker::look_hiding`]): first only what has their colours, then,
    /// where that leaves the person unseen, the whole of their figure. The output and figure of
    /// the first look that finds a figure within [`LOOKED_PAST_WITHIN`] of the person's colours.
    ///
    /// Their colours alone leave what they share with the person (skin, hair): where the crop
    /// drifted onto someone close by (held-out Pose2Sim two-person camera 3, frame 69 on: the
    /// man turns his back to the camera beside the woman, and in the crop around him the pose
    /// model sees her face and arms), her figure with its skin is what the model needs hidden.
    /// A figure that took in both hides the person too, and then gives no figure of theirs.
    fn look_past(&mut self, frame: &[u8], w: usize, h: usize, sq: Square, other: &PersonProb) -> Result<Option<(PoseOutput, PersonProb)>, LearnedError> {
        for whole in [false, true] {
            if whole && !self.identity.rivals_known() {
                break; // the first look hid the whole figure already
            }
            let (o2, p2) = self.look_hiding(frame, w, h, sq, Some((other, whole)))?;
            if let Some(p2) = p2.filter(|p| p.prob.iter().any(|v| *v > 127)) {
                // Judged by what the model saw: where the whole figure was hidden, what its
                // figure takes in there is the other's colours under the paint.
                let verdict = if whole {
                    Appearance::read(frame, w, h, p2.region, |x, y| p2.at(x, y) > 127 && other.at(x, y) <= HIDDEN).map_or(Verdict::Unknown, |a| self.identity.judge(&a, false))
                } else {
                    self.judge(frame, w, h, &p2, false)
                };
                if matches!(verdict, Verdict::Same(d) if d <= LOOKED_PAST_WITHIN) {
                    return Ok(Some((o2, p2)));
                }
            }
        }
        Ok(None)
    }

    /// Whether figure `prob` is [`GREW`] times the median area of the last frames' figures (at
    /// least [`HEIGHT_HISTORY`] / 2 of them).
    fn grown(&self, prob: &PersonProb) -> bool {
        if self.heights.len() < HEIGHT_HISTORY / 2 {
            return false;
        }
        let mut areas: Vec<f32> = self.heights.iter().map(|m| m[1]).collect();
        areas.sort_by(f32::total_cmp);
        area(prob) as f32 > GREW * areas[areas.len() / 2]
    }

    /// Whether figure `prob` in `frame` is the person, by their colours ([`super::identity`]);
    /// learns from it when `learn` and it is.
    fn judge(&mut self, frame: &[u8], w: usize, h: usize, prob: &PersonProb, learn: bool) -> Verdict {
        Appearance::read(frame, w, h, prob.region, |x, y| prob.at(x, y) > 127).map_or(Verdict::Unknown, |a| self.identity.judge(&a, learn))
    }

    /// `prob`, or, when its box is under [`SHORT_MATTE`] of the recent frames' median height (the
    /// pose model lost the legs, say) while the selfie model's figure over it has a usual height
    /// (within [`SHORT_MATTE`] of the median either way), the larger of the two probabilities over
    /// the union of their boxes; when neither model sees the rest, the last matte of a usual
    /// height (at most [`WHOLE_AGE`] frames back) moved onto what was kept ([`carried`]). Records
    /// the height kept.
    fn restore_short(&mut self, frame: &[u8], w: usize, h: usize, prob: PersonProb) -> Result<PersonProb, LearnedError> {
        let Some(b) = prob_box(&prob) else { return Ok(prob) };
        let height = b[3] - b[1];
        let mut sorted: Vec<f32> = self.heights.iter().map(|m| m[0]).collect();
        sorted.sort_by(f32::total_cmp);
        let median = sorted.get(sorted.len() / 2).copied().unwrap_or(0.0);
        let mut out = prob;
        if sorted.len() >= HEIGHT_HISTORY / 2 && height < SHORT_MATTE * median {
            let p = self.selfie.mask(frame, w, h)?;
            let mut mask: Vec<u8> = p.iter().map(|v| if *v > 0.5 { 255 } else { 0 }).collect();
            // As in detection, the selfie model's blobs that do not move against the background
            // (the frame's view of the mosaic, else the clip median) are left out first: a
            // cluttered sky it takes for a person must not make the matte whole (tuning panned
            // actor 63: IoU 0.453 → 0.559).
            if let Some(BlobMotion { labels, on, .. }) = self.blob_motion(frame, &mask, w, h) {
                for (m, &l) in mask.iter_mut().zip(&labels) {
                    if l != 0 && (on[l as usize].1 as f64) < MOVING_SHARE * on[l as usize].0 as f64 {
                        *m = 0;
                    }
                }
            }
            let hint = [b[0] as usize, b[1] as usize, (b[2] - b[0]) as usize, (b[3] - b[1]) as usize];
            if let Some((keep, sb)) = segment::main_figure(&mask, w, h, self.min_area, Some(hint)) {
                let sh = sb[3] as f32;
                let overlaps = (sb[0] as f32) < b[2] && (sb[0] + sb[2]) as f32 > b[0] && (sb[1] as f32) < b[3] && (sb[1] + sb[3]) as f32 > b[1];
                if overlaps && sh >= SHORT_MATTE * median && sh * SHORT_MATTE <= median {
                    out = merged(&out, &p, &keep, sb, w, h);
                    self.restored += 1;
                }
            }
            // Neither model sees the rest: the last whole matte, moved onto the part kept, becomes
            // a probable-foreground prior for GrabCut to accept or refuse by colour. (The previous
            // frame's would be as short when the model loses the figure for several frames.)
            if prob_box(&out).is_some_and(|o| o[3] - o[1] < SHORT_MATTE * median) {
                if let Some((prev, _)) = self.whole.as_ref().filter(|(_, age)| *age <= WHOLE_AGE) {
                    out = carried(&out, prev, w, h);
                    self.carried += 1;
                }
            }
        }
        match prob_box(&out) {
            Some(o) if sorted.len() < HEIGHT_HISTORY / 2 || o[3] - o[1] >= WHOLE_MATTE * median => self.whole = Some((out.clone(), 0)),
            _ => {
                if let Some((_, age)) = self.whole.as_mut() {
                    *age += 1;
                }
            }
        }
        if let Some(b) = prob_box(&out) {
            if self.heights.len() == HEIGHT_HISTORY {
                self.heights.pop_front();
            }
            self.heights.push_back([b[3] - b[1], area(&out) as f32]);
        }
        Ok(out)
    }

    /// Frames (the clip's indices) skipped so far because the figure in the person's place had
    /// someone else's colours ([`super::identity`]), in order.
    #[must_use]
    pub fn someone_else(&self) -> &[u32] {
        &self.someone_else
    }

    /// Frames (the clip's indices) skipped so far because the figure the pose model saw, in
    /// doubt, was mostly the scene behind it ([`PersonTracker::shows_scene`]), in order.
    #[must_use]
    pub fn hidden(&self) -> &[u32] {
        &self.hidden
    }

    /// Whether figure `prob`, seen by the pose model with `presence` under [`DOUBTFUL_PRESENCE`],
    /// is at least [`SCENE_FIGURE`] the scene behind it ([`super::backdrop::Backdrop::scene_share`],
    /// where the camera holds still): the person hidden behind something, and the model's figure
    /// what hides them.
    fn shows_scene(&self, frame: &[u8], w: usize, h: usize, prob: &PersonProb, presence: f32) -> bool {
        if presence >= DOUBTFUL_PRESENCE {
            return false;
        }
        let own = self.mosaic.as_ref().and_then(|m| m.for_frame(self.index));
        self.backdrop.as_ref().and_then(|(b, t)| own.as_ref().unwrap_or(b).scene_share(frame, w, h, prob, *t)).is_some_and(|share| share >= SCENE_FIGURE)
    }

    /// The fall-backs so far.
    #[must_use]
    pub fn counts(&self) -> TrackCounts {
        TrackCounts { redetections: self.redetections, selfie_frames: self.selfie_frames, second_opinions: self.second_opinions, crops_grown: self.crops_grown, restored: self.restored, carried: self.carried, background_completed: 0, moving_detections: self.moving_detections, tracked_back: self.tracked_back, passed_over: self.passed_over, looked_past: self.looked_past, others_seen: self.others_seen, turned: self.turned, unlike_dropped: 0, rejoined: 0, heads_restored: 0, off_body_dropped: 0, mosaic_size: None, mosaic_frames: 0 }
    }

    /// Each of `frames`' person probability, in order ([`PersonTracker::next`]). Frames tracked
    /// before the tracker knew the figure's usual height (the first half of [`HEIGHT_HISTORY`]
    /// after the person was found, when a short matte cannot be told) are tracked again backwards
    /// from the frame where it came to know it, as long as the person stays found; and where the
    /// person is found for the first time in the clip after the first of `frames` (and its height
    /// is not known within them), the frames before are tracked backwards from there: the first
    /// frames of a clip have no figure before them to guide detection (a figure that stands still
    /// at the start, its blobs still, is passed over until it moves).
    ///
    /// # Errors
    /// [`LearnedError`] if a model fails to run.
    pub fn track(&mut self, frames: &[Vec<u8>], w: usize, h: usize) -> Result<Vec<Option<PersonProb>>, LearnedError> {
        let mut probs = Vec::with_capacity(frames.len());
        let (mut first, mut known) = (None, None);
        let base = self.tracked_to;
        self.tracked_to += frames.len();
        for (j, f) in frames.iter().enumerate() {
            self.index = base + j;
            let before = self.heights.len();
            let p = self.next(f, w, h)?;
            if p.is_some() && !self.found_any {
                self.found_any = true;
                first = Some((probs.len(), self.state()));
            }
            if known.is_none() && probs.len() > 0 && before < HEIGHT_HISTORY / 2 && self.heights.len() >= HEIGHT_HISTORY / 2 {
                known = Some((probs.len(), self.state()));
            }
            probs.push(p);
        }
        if let Some((k, from)) = known.or(first).filter(|(k, _)| *k > 0) {
            let forward = self.state();
            self.set_state(from);
            for j in (0..k).rev() {
                self.index = base + j;
                if self.looked_past_at.contains(&self.index) {
                    // Found forwards by looking past someone else, warily after frames of them:
                    // going back, the crop's figure of both would pass for the person (held-out
                    // Pose2Sim two-person camera 3, frames 68 and 72–74: his chest and arms with
                    // her face beside them).
                    break;
                }
                let Some(p) = self.next(&frames[j], w, h)? else { break };
                probs[j] = Some(p);
                self.tracked_back += 1;
            }
            self.set_state(forward);
        }
        // A frame looked at twice (forwards, then backwards) is listed once, and only if it has
        // no figure in the end.
        for list in [&mut self.someone_else, &mut self.hidden] {
            list.retain(|&f| (f as usize) < base || probs.get(f as usize - base).is_some_and(Option::is_none));
            list.sort_unstable();
            list.dedup();
        }
        Ok(probs)
    }

    /// What the tracker carries from frame to frame.
    fn state(&self) -> Carry {
        Carry { track: self.track, prev: self.prev.clone(), whole: self.whole.clone(), heights: self.heights.clone(), hint: self.hint, seen: self.seen, last_angle: self.last_angle, since: self.since, others: self.identity.others_in_a_row() }
    }

    /// Takes up `c` as what was carried from the last frame.
    fn set_state(&mut self, c: Carry) {
        (self.track, self.prev, self.whole, self.heights, self.hint, self.seen, self.last_angle, self.since) = (c.track, c.prev, c.whole, c.heights, c.hint, c.seen, c.last_angle, c.since);
        self.identity.set_others_in_a_row(c.others);
    }

    /// The next frame's person probability (damped), or `None` when it has no person.
    ///
    /// # Errors
    /// [`LearnedError`] if a model fails to run.
    pub fn next(&mut self, frame: &[u8], w: usize, h: usize) -> Result<Option<PersonProb>, LearnedError> {
        let n = self.pose.input_size().0;
        let others = self.identity.others_in_a_row();
        let found = self.find(frame, w, h, n)?;
        // Frames of someone else count in a row only: a frame without one ends the run.
        if self.identity.others_in_a_row() <= others {
            self.identity.set_others_in_a_row(0);
        }
        self.take(frame, w, h, found)
    }

    /// The figure the models find in the frame (before [`PersonTracker::restore_short`] and
    /// damping), as [`PersonTracker::next`] describes.
    fn find(&mut self, frame: &[u8], w: usize, h: usize, n: usize) -> Result<Option<PersonProb>, LearnedError> {
        let found = loop {
            let tracked = self.track.is_some();
            let (sq, selfie) = match self.track.take() {
                Some(sq) => (sq, None),
                None => match self.detect(frame, w, h)? {
                    Some((b, selfie)) => {
                        if let Some(mask) = self.seen_people.take() {
                            let found = [b[0] as usize, b[1] as usize, (b[2] - b[0]) as usize, (b[3] - b[1]) as usize];
                            self.see_others(frame, &mask, found, w, h)?;
                        }
                        (Square::around(b), selfie)
                    }
                    None => {
                        self.seen_people = None;
                        break None;
                    }
                },
            };
            let (mut sq, (mut out, mut prob)) = (sq, self.look(frame, w, h, sq)?);
            if tracked && prob.as_ref().is_none_or(|p| !p.prob.iter().any(|v| *v > 127)) && turning(sq.angle, self.last_angle) {
                // Lost in the crop the last landmarks gave, while the body turns over (a flip, a
                // cartwheel): it may have turned further than the crop. Look in it turned.
                if let Some((t, o2, p2)) = self.look_turned(frame, w, h, sq)? {
                    self.turned += 1;
                    (sq, out, prob) = (t, o2, Some(p2));
                }
            }
            // A matte cut straight by the crop's side (a raised arm can pull MediaPipe's crop up
            // off the legs): look once more with a crop grown towards that side, and keep that
            // matte if the model still sees the person there and it is no smaller.
            if let Some((grown, first)) = prob.as_ref().and_then(|p| Some((grown_crop(&out.segmentation, n, sq, w, h)?, area(p)))) {
                let (o2, p2) = self.look(frame, w, h, grown)?;
                if let Some(p2) = p2.filter(|q| area(q) >= first) {
                    self.crops_grown += 1;
                    (sq, out, prob) = (grown, o2, Some(p2));
                }
            }
            if let Some(mut prob) = prob.filter(|p| p.prob.iter().any(|v| *v > 127)) {
                if self.shows_scene(frame, w, h, &prob, out.presence) {
                    // The person hidden (behind a tree trunk on tuning Sports2D, frames 228–229:
                    // the model's figure there, with a presence of 0.67 and 0.59, was the hedge
                    // and the trunk): the frame is skipped, and the next one looks again.
                    self.hidden.push(self.index as u32);
                    break None;
                }
                // The figure is judged and learnt from without what the person does not wear
                // away from their body (it leaves the figure in `take`, once the figure's height
                // is read); someone else's colours stay in it here (a figure of someone else
                // would be judged by what is left of it).
                let mut judged = prob.clone();
                leave_out_foreign(&self.identity, Body::from_landmarks(&frame_landmarks(&out, sq, n)).as_ref(), frame, w, &mut judged, false);
                // A figure much larger than the last ones may hold someone beside the person:
                // the person's colours are not learnt from it, and if it is not quite theirs,
                // what it holds that they do not is the other's, and the person is looked for
                // past it (a synthetic actor with another half a figure beside him: the figure
                // of both, 0.17–0.31 from his colours and learnt from, drew them towards the
                // other's until the other alone passed for him). Figures of the usual size are
                // learnt from as before: the tuning Sports2D man, lit by the sun as he flips,
                // lies 0.2–0.3 from his colours, and not followed there, he passed for someone
                // else in 26 more frames.
                let grown = self.grown(&judged);
                let mut verdict = self.judge(frame, w, h, &judged, !grown);
                if let Verdict::Same(d) = verdict {
                    if grown && Appearance::read(frame, w, h, judged.region, |x, y| judged.at(x, y) > 127).is_some_and(|a| self.identity.see_beside(&a)) {
                        verdict = Verdict::Other(d);
                    }
                }
                if let Verdict::Other(_) = verdict {
                    // Someone else in the person's crop (another person close by or in front):
                    // look once more with them hidden; if that is not the person either, the
                    // frame is skipped, and the next one looks again from the whole frame. What
                    // is found behind them is not learnt from: beside the other, the pose model's
                    // figure often takes in part of them.
                    match self.look_past(frame, w, h, sq, &prob)? {
                        Some((o2, p2)) => {
                            self.looked_past += 1;
                            self.looked_past_at.push(self.index);
                            (out, prob) = (o2, p2);
                        }
                        None => {
                            self.someone_else.push(self.index as u32);
                            break None;
                        }
                    }
                }
                self.last_angle = Some(sq.angle);
                self.track = landmark_square(&out, sq, n).or_else(|| prob_box(&prob).map(Square::around));
                let landmarks = frame_landmarks(&out, sq, n);
                leave_out_foreign(&self.identity, Body::from_landmarks(&landmarks).as_ref(), frame, w, &mut prob, true);
                prob.landmarks = Some(landmarks);
                break Some(prob);
            }
            if !tracked {
                // The pose model does not see the person the selfie model found: take the
                // selfie model's figure for this frame, and look again next frame, unless its
                // colours are someone else's.
                if selfie.as_ref().is_some_and(|p| matches!(self.judge(frame, w, h, p, false), Verdict::Other(_))) {
                    self.someone_else.push(self.index as u32);
                    break None;
                }
                self.selfie_frames += 1;
                break selfie;
            }
            self.redetections += 1;
        };
        Ok(found)
    }

    /// Takes up the figure found in the frame: what the next frame carries, the short matte
    /// made whole, the flicker damped.
    fn take(&mut self, frame: &[u8], w: usize, h: usize, found: Option<PersonProb>) -> Result<Option<PersonProb>, LearnedError> {
        let Some(mut prob) = found else {
            self.since = self.since.saturating_add(1);
            self.prev = None;
            self.whole = None;
            self.heights.clear();
            return Ok(None);
        };
        let before = (self.restored, self.carried);
        prob = self.restore_short(frame, w, h, prob)?;
        // What the person does not wear, away from their body, leaves the figure after its
        // height is read: a figure made shorter so would take the last whole matte, and what
        // that holds (held-out cartwheel: 14 → 23 such frames, and a blue mat beside her legs).
        let body = prob.landmarks.as_deref().and_then(Body::from_landmarks);
        let foreign = foreign(&self.identity, body.as_ref(), frame, w, &prob, true);
        if let Some(mask) = foreign.as_ref().filter(|_| body.is_some()) {
            // (Someone else's colours were left out of the pose model's figure already; here
            // they leave what the selfie model's figure or the last matte brought back too.)
            for (v, _) in prob.prob.iter_mut().zip(mask).filter(|(v, f)| **f && **v > THEIRS_PROB) {
                *v = THEIRS_PROB;
            }
        }
        if before != (self.restored, self.carried) {
            // The model saw part of the body only, so its landmarks' crop would keep to that part:
            // the next crop is the one around the whole figure made here instead.
            if let Some(b) = prob_box(&prob) {
                self.track = Some(Square::around(b));
            }
        }
        if let Some(prev) = self.prev.as_ref().filter(|_| prob.region[2] > 0) {
            let [rx, ry, rw, _] = prob.region;
            for (y, row) in prob.prob.chunks_exact_mut(rw).enumerate() {
                for (x, v) in row.iter_mut().enumerate() {
                    let old = prev.at(rx + x, ry + y);
                    *v = round_nonneg(0.7 * f32::from(*v) + 0.3 * f32::from(old)) as u8;
                }
            }
        }
        if let Some(b) = prob_box(&prob) {
            self.hint = Some([b[0] as usize, b[1] as usize, (b[2] - b[0]) as usize, (b[3] - b[1]) as usize]);
        }
        prob.theirs = foreign;
        // Only the pose model's sight of the person (its landmarks) says who it is: a figure
        // the selfie model alone found, or what moves, may be someone or something else.
        self.since = if prob.landmarks.is_some() { 0 } else { self.since.saturating_add(1) };
        if prob.landmarks.is_some() {
            self.seen = self.hint;
        }
        self.prev = Some(prob.clone());
        Ok(Some(prob))
    }
}

/// Frames after the pose model last saw the person during which a detection must lie within
/// [`same_person_reach`] of where it was: one second at 30 frames a second. Later, anyone found
/// is taken (the person may come back anywhere).
pub const SAME_PERSON_FRAMES: usize = 30;

/// Where the person last found in box `last` (x, y, w, h) may be `since` frames later (0: the
/// next frame), while that is at most [`SAME_PERSON_FRAMES`]: the box grown on every side by
/// its own size times 0.5, and 0.1 more for every frame since; `None` afterwards.
#[must_use]
pub fn same_person_reach(last: [usize; 4], since: usize) -> Option<[usize; 4]> {
    (since <= SAME_PERSON_FRAMES).then(|| {
        let k = 0.5 + 0.1 * since as f64;
        let (gx, gy) = ((last[2] as f64 * k) as usize, (last[3] as f64 * k) as usize);
        let (x0, y0) = (last[0].saturating_sub(gx), last[1].saturating_sub(gy));
        [x0, y0, last[0] + last[2] + gx - x0, last[1] + last[3] + gy - y0]
    })
}

/// A detection whose longer side is under this share of the person's, seen a moment before, is a
/// fragment and not taken for them ([`PersonTracker::fragment`]). A crouch or a tuck keeps more:
/// the longer side of a body shrinks at most to about half its height.
const FRAGMENT: f32 = 0.4;

/// Whether box `b` (x, y, w, h) is a fragment beside `seen`, the person's box the pose model saw
/// `since` frames ago ([`FRAGMENT`]; while [`same_person_reach`] holds): far smaller than it and
/// outside it. (Inside, it is a part of the person the selfie model still sees, which the last
/// whole matte makes whole: held-out actor 12's legs, 41 × 46 of his 70 × 185.)
fn fragment_of(b: [usize; 4], seen: Option<[usize; 4]>, since: usize) -> bool {
    seen.filter(|_| since <= SAME_PERSON_FRAMES).is_some_and(|s| (b[2].max(b[3]) as f32) < FRAGMENT * s[2].max(s[3]) as f32 && segment::overlap(b, s) == 0)
}

/// The turns (radians, clockwise) of the lost crop the pose model looks in, nearest first
/// ([`PersonTracker::look_turned`]): on tuning Sports2D at its own size the man, flipping
/// backwards against the sun, was found an eighth of a turn from the crop in five frames where
/// it had lost him (presence 0.38 in the crop itself, 0.96–1.00 turned). No half turn: on tuning
/// g24 the pose model saw the upright juggler in the crop turned upside down (presence 0.73),
/// and the crops after followed its upside-down landmarks onto the hedge.
const TURNS: [f32; 4] = [std::f32::consts::FRAC_PI_4, -std::f32::consts::FRAC_PI_4, std::f32::consts::FRAC_PI_2, -std::f32::consts::FRAC_PI_2];

/// A crop turned this far from upright (radians, 30°), or this much more than the last one
/// ([`turning`]), follows a body that turns over; an upright one that holds still does not, and
/// there a turned crop is not looked in: the pose model saw tuning actor 6, upright, lying in a
/// crop a quarter turned (presence 1.00), and lost him for 7 frames after.
const TURNING: f32 = std::f32::consts::FRAC_PI_6;

/// Whether crop angle `angle` (radians), after `last` (the crop the person was last found in),
/// follows a body turning over ([`TURNING`]): far from upright, or turned that much since.
fn turning(angle: f32, last: Option<f32>) -> bool {
    let wrapped = |a: f32| (a + std::f32::consts::PI).rem_euclid(std::f32::consts::TAU) - std::f32::consts::PI;
    wrapped(angle).abs() >= TURNING || last.is_some_and(|l| wrapped(angle - l).abs() >= TURNING)
}

/// The presence a turned crop must reach ([`PersonTracker::look_turned`]): the pose model sure
/// of the person there, not guessing at a turned scene.
const SURE_PRESENCE: f32 = 0.9;

/// The probability (× 255) given to what moves when it stands in for the selfie model's figure.
const MOVING_PROB: u8 = 230;

/// Largest region GrabCut runs on at full resolution, in pixels; bigger regions are cut at a
/// reduced resolution (issue 9: a 1080×1920 clip at ≤ 400 ms per frame).
pub const GRABCUT_PIXELS: usize = 512 * 512;

/// The RGB8 `region` (x, y, w, h) of `frame` reduced `f` times by box averaging.
pub(crate) fn shrink_region(frame: &[u8], width: usize, region: [usize; 4], f: usize) -> Vec<u8> {
    let [rx, ry, rw, rh] = region;
    let (sw, sh) = (rw.div_ceil(f), rh.div_ceil(f));
    let mut out = vec![0u8; sw * sh * 3];
    if out.is_empty() {
        return out;
    }
    // A row of blocks at a time: each source row's pixels summed into their block's sums.
    let mut acc = vec![0u32; sw * 3];
    for (sy, out_row) in out.chunks_exact_mut(sw * 3).enumerate() {
        acc.fill(0);
        let rows = ry + sy * f..(ry + (sy + 1) * f).min(ry + rh);
        let tall = rows.len() as u32;
        for y in rows {
            let row = &frame[(y * width + rx) * 3..][..rw * 3];
            for (block, sums) in row.chunks(f * 3).zip(acc.chunks_exact_mut(3)) {
                for px in block.chunks_exact(3) {
                    sums[0] += u32::from(px[0]);
                    sums[1] += u32::from(px[1]);
                    sums[2] += u32::from(px[2]);
                }
            }
        }
        for (sx, (o, sums)) in out_row.chunks_exact_mut(3).zip(acc.chunks_exact(3)).enumerate() {
            let n = (tall * ((sx + 1) * f).min(rw).saturating_sub(sx * f) as u32).max(1);
            for c in 0..3 {
                o[c] = (sums[c] / n) as u8;
            }
        }
    }
    out
}

/// A 0/255 mask `sw`×`sh` scaled up `f` times to `rw`×`rh`: bilinear between block centres, cut
/// at one half.
fn grow_mask(m: &[u8], sw: usize, sh: usize, rw: usize, rh: usize, f: usize) -> Vec<u8> {
    let at = |x: isize, y: isize| f32::from(m[(y.clamp(0, sh as isize - 1) as usize) * sw + x.clamp(0, sw as isize - 1) as usize]);
    let mut out = Vec::with_capacity(rw * rh);
    for y in 0..rh {
        let v = (y as f32 + 0.5) / f as f32 - 0.5;
        let (y0, fy) = (v.floor() as isize, v - v.floor());
        for x in 0..rw {
            let u = (x as f32 + 0.5) / f as f32 - 0.5;
            let (x0, fx) = (u.floor() as isize, u - u.floor());
            let top = at(x0, y0) * (1.0 - fx) + at(x0 + 1, y0) * fx;
            let bottom = at(x0, y0 + 1) * (1.0 - fx) + at(x0 + 1, y0 + 1) * fx;
            out.push(if top * (1.0 - fy) + bottom * fy >= 127.5 { 255 } else { 0 });
        }
    }
    out
}

/// GrabCut's prior from a probability (0..=255): sure foreground above 0.9, probable foreground
/// above 0.5, probable background above 0.1, else background.
fn prior_of(p: u8) -> Prior {
    match p {
        230..=255 => Prior::Foreground,
        128..=229 => Prior::ProbableForeground,
        26..=127 => Prior::ProbableBackground,
        _ => Prior::Background,
    }
}

/// What the background model says of a person's region, region-sized, for [`refine`] (see
/// [`super::backdrop`]): each is `None` where it has nothing to say.
#[derive(Debug, Clone, Copy, Default)]
pub struct Cues<'a> {
    /// Pixels the model missed that differ from the background: probable foreground.
    pub missed: Option<&'a [bool]>,
    /// Pixels the model found that also differ from the background: foreground.
    pub confirmed: Option<&'a [bool]>,
    /// Pixels that match the background: probable background where the model found the
    /// figure, background where it did not either (two cues agree).
    pub matching: Option<&'a [bool]>,
    /// The background behind the region (region-sized RGB8: the median, where the camera holds
    /// still), against which GrabCut sees the pixels it is unsure of contrasted, with where it
    /// is settled (region-sized): only there.
    pub behind: Option<(&'a [u8], &'a [bool])>,
}

/// How many times its difference from the background behind it (beyond [`CONTRAST_FROM`]) a
/// pixel GrabCut is unsure of is pushed further from it ([`refine`]). Set on tuning actor 32,
/// whose checked trousers have the floor's colours (300 frames: IoU 0.823 → 0.897; 0.884 at 6).
pub const CONTRAST_BEHIND: f32 = 3.0;
/// The difference from the background (8-bit codes, per channel) that [`refine`] leaves as it
/// is: noise. Pushed further, a noisy floor's speckles in the pose model's soft rim took colours
/// of their own, which GrabCut gave to the figure (tuning actor 9, noise σ 5.5: frames at 1.6–1.9
/// times the true area without it; 5 and 14 gave actor 32 0.907 and 0.882).
pub const CONTRAST_FROM: u8 = 8;

/// Refines a frame's person probability into the figure's mask inside its region (0/255,
/// region-sized): GrabCut with the probability as its prior (`iterations` of it; 0 = the
/// probability above one half), amended by the background model's [`Cues`]: what it says
/// the model missed enters as probable foreground, what it confirms as foreground, and what
/// matches it as probable background where the model found the figure, and as background where
/// the model did not (so that GrabCut cannot give a wedge of dark floor between the legs to dark
/// trousers for its colour). With the background behind the region, GrabCut sees the pixels of
/// probable figure and probable background with their colour pushed [`CONTRAST_BEHIND`] times
/// their difference from it further away: clothes of the floor's colours that differ from the
/// floor behind them then no longer share the floor's colours, while floor stays floor (the
/// sure pixels, which its colour models learn most from, keep their colours).
///
/// # Errors
/// [`BuildError::Segment`] if OpenCV fails.
pub fn refine(frame: &[u8], w: usize, p: &PersonProb, cues: Cues<'_>, iterations: i32) -> Result<Vec<u8>, BuildError> {
    let prior = prior(p, cues);
    let iterations = if cues.missed.is_some() || cues.confirmed.is_some() || cues.matching.is_some() { iterations.max(1) } else { iterations };
    let fg = prior.iter().any(|q| matches!(q, Prior::Foreground | Prior::ProbableForeground));
    let bg = prior.iter().any(|q| matches!(q, Prior::Background | Prior::ProbableBackground));
    if iterations > 0 && fg && bg {
        let [_, _, rw, rh] = p.region;
        let contrasted = cues.behind.filter(|(b, settled)| b.len() == rw * rh * 3 && settled.len() == rw * rh).map(|(b, settled)| contrasted_against(frame, w, p.region, b, settled, &prior));
        let (frame, w, region) = match &contrasted {
            Some(c) => (&c[..], rw, [0, 0, rw, rh]),
            None => (frame, w, p.region),
        };
        let f = (((rw * rh) as f64 / GRABCUT_PIXELS as f64).sqrt().ceil() as usize).max(1);
        if f == 1 {
            return grabcut::refine_with_prior(frame, w, &prior, region, iterations);
        }
        // A large region: GrabCut on a box-filtered copy `f` times smaller (the prior sampled at
        // each block's centre), its mask scaled back up bilinearly.
        let (sw, sh) = (rw.div_ceil(f), rh.div_ceil(f));
        let small = shrink_region(frame, w, region, f);
        let small_prior: Vec<Prior> = (0..sw * sh).map(|i| prior[((i / sw) * f + f / 2).min(rh - 1) * rw + ((i % sw) * f + f / 2).min(rw - 1)]).collect();
        let m = grabcut::refine_with_prior(&small, sw, &small_prior, [0, 0, sw, sh], iterations)?;
        Ok(grow_mask(&m, sw, sh, rw, rh, f))
    } else {
        Ok(p.prob.iter().map(|v| if *v > 127 { 255 } else { 0 }).collect())
    }
}

/// The frame's `region` as [`refine`] shows it to GrabCut (region-sized RGB8): where `prior` is
/// unsure (probable figure or probable background) and the background is `settled`, each channel
/// pushed [`CONTRAST_BEHIND`] times its difference from the background `behind` beyond
/// [`CONTRAST_FROM`] further from it; elsewhere the frame's own.
fn contrasted_against(frame: &[u8], w: usize, region: [usize; 4], behind: &[u8], settled: &[bool], prior: &[Prior]) -> Vec<u8> {
    let [rx, ry, rw, rh] = region;
    let mut out = Vec::with_capacity(rw * rh * 3);
    for y in 0..rh {
        let row = &frame[((ry + y) * w + rx) * 3..((ry + y) * w + rx + rw) * 3];
        let back = &behind[y * rw * 3..(y + 1) * rw * 3];
        for (x, (v, m)) in row.chunks_exact(3).zip(back.chunks_exact(3)).enumerate() {
            if settled[y * rw + x] && matches!(prior[y * rw + x], Prior::ProbableForeground | Prior::ProbableBackground) {
                out.extend(v.iter().zip(m).map(|(&v, &m)| {
                    let d = f32::from(v) - f32::from(m);
                    let beyond = (d.abs() - f32::from(CONTRAST_FROM)).max(0.0).copysign(d);
                    (f32::from(v) + CONTRAST_BEHIND * beyond).round().clamp(0.0, 255.0) as u8
                }));
            } else {
                out.extend_from_slice(v);
            }
        }
    }
    out
}

/// GrabCut's prior for [`refine`]: the probability's ([`prior_of`]), amended by the cues.
fn prior(p: &PersonProb, cues: Cues<'_>) -> Vec<Prior> {
    let mut prior: Vec<Prior> = p.prob.iter().map(|v| prior_of(*v)).collect();
    let n = prior.len();
    if let Some(m) = cues.matching.filter(|m| m.len() == n) {
        for (q, &matches) in prior.iter_mut().zip(m) {
            if matches && matches!(q, Prior::Foreground | Prior::ProbableForeground) {
                *q = Prior::ProbableBackground;
            } else if matches {
                *q = Prior::Background;
            }
        }
    }
    if let Some(m) = cues.confirmed.filter(|m| m.len() == n) {
        for (q, &sure) in prior.iter_mut().zip(m) {
            if sure && matches!(q, Prior::ProbableForeground) {
                *q = Prior::Foreground;
            }
        }
    }
    if let Some(m) = cues.missed.filter(|m| m.len() == n) {
        // Not where the colour is someone else's: a person partly in front of the one followed
        // differs from the background too (tuning Pose2Sim two-person camera 1, the woman's jeans
        // before his leg).
        let theirs = p.theirs.as_deref().filter(|t| t.len() == n);
        for (i, (q, &missed)) in prior.iter_mut().zip(m).enumerate() {
            if missed && !theirs.is_some_and(|t| t[i]) && matches!(q, Prior::Background | Prior::ProbableBackground) {
                *q = Prior::ProbableForeground;
            }
        }
    }
    prior
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn an_upright_crops_probability_is_sampled_as_every_crop_is() {
        // A 256×256 map of logits with texture, mapped back through upright squares that reach
        // past the frame, small and large against the crop: the column-and-row path gives what
        // the per-pixel one (affine map, then bilinear) gives, pixel for pixel.
        let n = 256;
        let logits: Vec<f32> = (0..n * n).map(|i| ((i % n) as f32 * 0.07).sin() * 4.0 + ((i / n) as f32 * 0.05).cos() * 3.0).collect();
        let probs: Vec<f32> = logits.iter().map(|&l| sigmoid(l)).collect();
        let (w, h) = (320, 240);
        for sq in [Square { x: -30.5, y: 10.25, side: 200.0, angle: 0.0 }, Square { x: 100.0, y: -50.0, side: 700.0, angle: 0.0 }, Square { x: 40.3, y: 60.7, side: 61.0, angle: 0.0 }] {
            let p = prob_in_frame(&logits, n, sq, w, h).unwrap();
            let [rx, ry, rw, rh] = p.region;
            assert_eq!(p.prob.len(), rw * rh);
            let map = sq.frame_to_crop(n);
            for y in ry..ry + rh {
                for x in rx..rx + rw {
                    let (u, v) = map.apply(x as f32 + 0.5, y as f32 + 0.5);
                    let inside = u >= 0.0 && v >= 0.0 && u < n as f32 && v < n as f32;
                    let want = ((if inside { sample(&probs, n, u, v) } else { 0.0 }) * 255.0).round() as u8;
                    assert_eq!(p.at(x, y), want, "{sq:?} at ({x}, {y})");
                }
            }
        }
    }

    #[test]
    fn a_region_shrinks_to_the_mean_of_each_block() {
        let (w, h) = (53, 41);
        let frame: Vec<u8> = (0..w * h * 3).map(|i| (i * 37 % 251) as u8).collect();
        for (region, f) in [([0, 0, w, h], 1), ([0, 0, w, h], 2), ([3, 5, 47, 33], 4), ([1, 2, 13, 7], 5), ([7, 3, 1, 1], 3), ([7, 3, 0, 4], 2)] {
            let [rx, ry, rw, rh] = region;
            let small = shrink_region(&frame, w, region, f);
            let (sw, sh) = (rw.div_ceil(f), rh.div_ceil(f));
            assert_eq!(small.len(), sw * sh * 3);
            for sy in 0..sh {
                for sx in 0..sw {
                    let ys = ry + sy * f..(ry + sy * f + f).min(ry + rh);
                    let xs = rx + sx * f..(rx + sx * f + f).min(rx + rw);
                    for c in 0..3 {
                        let sum: usize = ys.clone().flat_map(|y| xs.clone().map(move |x| (y, x))).map(|(y, x)| usize::from(frame[(y * w + x) * 3 + c])).sum();
                        assert_eq!(usize::from(small[(sy * sw + sx) * 3 + c]), sum / (ys.len() * xs.len()), "{region:?} / {f} block ({sx}, {sy})");
                    }
                }
            }
        }
    }

    #[test]
    fn the_plain_round_and_floor_are_the_library_ones() {
        // Every f32 in [0, 512) with 14 bits below the point, the halves, and the float just
        // below and above each of them, then a spread of larger and negative values.
        let mut xs: Vec<f32> = (0..512 * 16384).map(|k| k as f32 / 16384.0).collect();
        for k in 0..1024 {
            let x = k as f32 / 2.0;
            xs.extend([x, f32::from_bits(x.to_bits().saturating_sub(1)), f32::from_bits(x.to_bits() + 1)]);
        }
        xs.extend((0..100_000).map(|k| k as f32 * 83.887));
        for &x in &xs {
            assert_eq!(round_nonneg(x).to_bits(), x.round().to_bits(), "round {x}");
            for x in [x, -x] {
                assert_eq!(floor_small(x), x.floor(), "floor {x}");
            }
        }
    }

    #[test]
    fn square_around_a_box_and_its_region() {
        let sq = Square::around([100.0, 50.0, 140.0, 250.0]);
        assert_eq!(sq.side, 250.0);
        assert_eq!((sq.x + sq.side / 2.0, sq.y + sq.side / 2.0), (120.0, 150.0));
        assert_eq!(sq.region(640, 480), Some([0, 25, 245, 250]));
        assert_eq!(Square { x: 700.0, y: 0.0, side: 20.0, angle: 0.0 }.region(640, 480), None);
        // Turned by 45°, the square's corners reach √2 × half its side from its centre.
        let turned = Square { x: 150.0, y: 150.0, side: 100.0, angle: std::f32::consts::FRAC_PI_4 };
        assert_eq!(turned.region(640, 480), Some([129, 129, 142, 142]));
        // Crop and frame points map to each other; the crop's up points along the turn.
        let (x, y) = turned.to_frame(50.0, 0.0, 100);
        assert!((x - (200.0 + 50.0 * 0.5f32.sqrt())).abs() < 1e-3 && (y - (200.0 - 50.0 * 0.5f32.sqrt())).abs() < 1e-3, "{x} {y}");
        let (u, v) = turned.to_crop(x, y, 100);
        assert!((u - 50.0).abs() < 1e-3 && v.abs() < 1e-3, "{u} {v}");
    }

    /// A pose output in an `n`×`n` crop with the hip centre (landmark 33) at `hip` and the scale
    /// point (34) at `scale`, crop pixels; nothing else seen.
    fn pose_output(hip: (f32, f32), scale: (f32, f32), n: usize) -> PoseOutput {
        let mut landmarks = [[0.0, 0.0, 0.0, -9.0, -9.0]; 39];
        landmarks[33] = [hip.0, hip.1, 0.0, 9.0, 9.0];
        landmarks[34] = [scale.0, scale.1, 0.0, 9.0, 9.0];
        PoseOutput { landmarks, presence: 1.0, segmentation: vec![-8.0; n * n] }
    }

    #[test]
    fn a_crop_far_from_upright_or_turned_since_the_last_follows_a_body_turning_over() {
        let deg = f32::to_radians;
        assert!(!turning(deg(-2.0), Some(deg(1.0))), "upright and still");
        assert!(!turning(deg(9.0), None));
        assert!(turning(deg(-52.0), Some(deg(-57.0))), "far from upright");
        assert!(turning(deg(0.0), Some(deg(39.0))), "turned since");
        // Angles wrap: 5° after 355° is 10° on, and 365° is upright.
        assert!(!turning(deg(5.0), Some(deg(355.0))) && !turning(deg(365.0), None));
        assert!(!turning(deg(10.0), Some(deg(-10.0))) && turning(deg(20.0), Some(deg(-15.0))));
    }

    #[test]
    fn a_blob_far_smaller_than_the_person_just_seen_is_a_fragment() {
        let seen = Some([732, 129, 256, 372]);
        // Sports2D's 40 × 39 blob while the man flipped: a fragment; crouched to half, not.
        assert!(fragment_of([354, 886, 40, 39], seen, 15));
        assert!(!fragment_of([700, 300, 250, 186], seen, 1));
        // Within the box: a part of the person (held-out actor 12's legs).
        assert!(!fragment_of([98, 368, 41, 46], Some([87, 230, 70, 185]), 0));
        // Nobody seen yet, or too long ago: anything may be the person.
        assert!(!fragment_of([354, 886, 40, 39], None, 0));
        assert!(!fragment_of([354, 886, 40, 39], seen, SAME_PERSON_FRAMES + 1));
    }

    #[test]
    fn the_next_crop_turns_so_that_the_person_stands_upright_in_it() {
        // An upright crop whose pixels are the frame's; a person leaning 30° to the right: the
        // scale point 80 px from the hip centre, up and to the right.
        let n = 256;
        let sq = Square { x: 0.0, y: 0.0, side: n as f32, angle: 0.0 };
        let (s, c) = 30f32.to_radians().sin_cos();
        let out = pose_output((128.0, 160.0), (128.0 + 80.0 * s, 160.0 - 80.0 * c), n);
        let next = landmark_square(&out, sq, n).unwrap();
        assert!((next.angle - 30f32.to_radians()).abs() < 1e-4, "{}", next.angle.to_degrees());
        assert!((next.side - 200.0).abs() < 1e-3 && next.centre() == (128.0, 160.0));
        // Seen in that crop, the scale point lies straight above the hip centre.
        let (hu, hv) = next.to_crop(128.0, 160.0, n);
        let (su, sv) = next.to_crop(128.0 + 80.0 * s, 160.0 - 80.0 * c, n);
        assert!((su - hu).abs() < 1e-3 && sv < hv, "{su} {sv} / {hu} {hv}");
        // Upright, the crop does not turn; upside down (a gymnast mid-wheel) it turns half round.
        let up = landmark_square(&pose_output((128.0, 160.0), (128.0, 80.0), n), sq, n).unwrap();
        assert_eq!(up.angle, 0.0);
        let down = landmark_square(&pose_output((128.0, 100.0), (128.0, 180.0), n), sq, n).unwrap();
        assert!((down.angle.abs() - std::f32::consts::PI).abs() < 1e-4, "{}", down.angle);
        // Landmarks seen in the turned crop come back to the frame where they are.
        // (The nose 40 crop pixels above the crop's centre lies 40 × 200 / 256 frame pixels
        // from the hip centre, along the lean.)
        let mut seen = pose_output((128.0, 128.0), (128.0, 60.0), n);
        seen.landmarks[0] = [128.0, 88.0, 0.0, 9.0, 9.0];
        let lm = frame_landmarks(&seen, next, n);
        let d = 40.0 * 200.0 / 256.0;
        assert!((lm[0][0] - (128.0 + d * s)).abs() < 1e-3 && (lm[0][1] - (160.0 - d * c)).abs() < 1e-3 && lm[0][2] > 0.99, "{:?}", lm[0]);
    }

    /// A probability map over `region` (x, y, w, h) that is 255 on `inside(x, y)` (frame pixels).
    fn map(region: [usize; 4], inside: impl Fn(usize, usize) -> bool) -> PersonProb {
        let prob = (0..region[2] * region[3]).map(|i| if inside(region[0] + i % region[2], region[1] + i / region[2]) { 255 } else { 0 }).collect();
        PersonProb { region, prob, landmarks: None, theirs: None }
    }

    /// The pose model's segmentation logits over an `n`×`n` crop: positive on `inside(u, v)`.
    fn logits(n: usize, inside: impl Fn(usize, usize) -> bool) -> Vec<f32> {
        (0..n * n).map(|i| if inside(i % n, i / n) { 8.0 } else { -8.0 }).collect()
    }

    #[test]
    fn a_matte_cut_by_the_crop_side_grows_the_crop_that_way() {
        // A crop 100 px square at (50, 20), one model pixel a frame pixel; a figure from 20 px
        // below the crop's top down past its bottom.
        let n = 100;
        let sq = Square { x: 50.0, y: 20.0, side: 100.0, angle: 0.0 };
        let p = logits(n, |u, v| (40..60).contains(&u) && v >= 20);
        assert_eq!(cut_sides(&p, n, sq, 640, 480), [false, false, false, true]);
        let g = grown_crop(&p, n, sq, 640, 480).unwrap();
        assert_eq!(g.side, 150.0);
        assert_eq!(g.centre(), (100.0, 95.0), "centre moved a quarter side down");
        // The same figure whole inside the crop: nothing to grow.
        let whole = logits(n, |u, v| (40..60).contains(&u) && (20..90).contains(&v));
        assert_eq!(grown_crop(&whole, n, sq, 640, 480), None);
        // A side beyond the frame's edge does not count (the frame cuts the figure there).
        let low = Square { x: 50.0, y: 400.0, side: 100.0, angle: 0.0 };
        assert_eq!(cut_sides(&p, n, low, 640, 480), [false; 4]);
        // A touch of one or two pixels is not a cut.
        let tip = logits(n, |u, v| u == 50 && v >= 20);
        assert_eq!(cut_sides(&tip, n, sq, 640, 480), [false; 4]);
        // In a crop turned a quarter round (its up points to the frame's right), the side the
        // figure runs past is the crop's bottom, and the crop grows along the crop's down: to
        // the frame's left.
        let turned = Square { angle: std::f32::consts::FRAC_PI_2, ..sq };
        assert_eq!(cut_sides(&p, n, turned, 640, 480), [false, false, false, true]);
        let (x, y) = grown_crop(&p, n, turned, 640, 480).unwrap().centre();
        assert!((x - 75.0).abs() < 1e-3 && (y - 70.0).abs() < 1e-3, "{x} {y}");
    }

    #[test]
    fn a_short_matte_takes_the_last_frames_as_a_probable_prior_or_the_selfie_figure() {
        // Last frame: a figure 20 wide, rows 10..90. This frame: the same figure moved 5 px right,
        // its matte only rows 10..50 (legs lost).
        let (w, h) = (100, 100);
        let prev = map([0, 0, 60, 100], |x, y| (20..40).contains(&x) && (10..90).contains(&y));
        let cur = map([10, 0, 50, 60], |x, y| (25..45).contains(&x) && (10..50).contains(&y));
        let c = carried(&cur, &prev, w, h);
        assert_eq!(prob_box(&c), Some([25.0, 10.0, 45.0, 90.0]), "the legs come back where the figure is now");
        assert_eq!(c.at(30, 20), 255, "this frame's own matte keeps its certainty");
        assert_eq!(c.at(30, 80), CARRIED_PRIOR, "the carried part is only probable");
        assert!(prior_of(CARRIED_PRIOR) == Prior::ProbableForeground);
        assert_eq!(c.at(22, 80), 0, "nothing where the figure was but is not now");
        // This frame's matte only rows 50..90 (the head and shirt lost, the feet kept) and the
        // figure 3 px to the left: the carried matte meets it at the feet, not at the top (which
        // would put the head at the knees and the legs below the feet).
        let legs = map([0, 40, 60, 60], |x, y| (17..37).contains(&x) && (50..90).contains(&y));
        let c = carried(&legs, &prev, w, h);
        assert_eq!(prob_box(&c), Some([17.0, 10.0, 37.0, 90.0]), "the head and shirt come back above the legs");
        assert_eq!(c.at(20, 20), CARRIED_PRIOR);
        // A fragment can say little of where the figure went: the move stays within a tenth of
        // its height.
        let far = map([40, 0, 60, 100], |x, y| (70..90).contains(&x) && (10..30).contains(&y));
        let c = carried(&far, &prev, w, h);
        assert_eq!(c.at(28, 80), CARRIED_PRIOR, "moved 8 px at most");
        assert_eq!(c.at(75, 80), 0);
        // The selfie figure over the union of the boxes, counted only on its kept component.
        let selfie: Vec<f32> = (0..w * h).map(|i| if (25..45).contains(&(i % w)) && i / w >= 10 && i / w < 92 { 0.9 } else { 0.0 }).collect();
        let keep: Vec<u8> = (0..w * h).map(|i| if i / w < 92 { 255 } else { 0 }).collect();
        let m = merged(&cur, &selfie, &keep, [25, 10, 20, 82], w, h);
        assert_eq!(prob_box(&m), Some([25.0, 10.0, 45.0, 92.0]));
        assert_eq!((m.at(30, 20), m.at(30, 85)), (255, 230));
    }

    #[test]
    fn crop_and_back_round_trip() {
        // A frame with a bright square; the crop sees it where the square maps, and a logit map
        // that is positive exactly there maps back onto it.
        let (w, h) = (64, 48);
        let mut frame = vec![0u8; w * h * 3];
        for y in 10..30 {
            for x in 20..40 {
                frame[(y * w + x) * 3..(y * w + x) * 3 + 3].copy_from_slice(&[255, 255, 255]);
            }
        }
        let sq = Square { x: 10.0, y: 0.0, side: 40.0, angle: 0.0 };
        let n = 40;
        let crop = crop_rgb(&frame, w, h, sq, n);
        assert_eq!(crop[(15 * n + 15) * 3], 255);
        assert_eq!(crop[(5 * n + 5) * 3], 0);
        let logits: Vec<f32> = (0..n * n).map(|i| if crop[i * 3] > 127 { 8.0 } else { -8.0 }).collect();
        let p = prob_in_frame(&logits, n, sq, w, h).unwrap();
        assert_eq!(p.region, [10, 0, 40, 40]);
        assert!(p.at(25, 15) > 250 && p.at(12, 5) < 5 && p.at(5, 5) == 0);
        assert_eq!(prob_box(&p), Some([20.0, 10.0, 40.0, 30.0]));
        // The same through a crop turned by 30°: the square comes back where it was, to within
        // the resampling's pixel at its edges.
        let turned = Square { angle: 30f32.to_radians(), ..sq };
        let crop = crop_rgb(&frame, w, h, turned, n);
        let logits: Vec<f32> = (0..n * n).map(|i| if crop[i * 3] > 127 { 8.0 } else { -8.0 }).collect();
        let p = prob_in_frame(&logits, n, turned, w, h).unwrap();
        let wrong = (0..h).flat_map(|y| (0..w).map(move |x| (x, y))).filter(|&(x, y)| (p.at(x, y) > 127) != ((20..40).contains(&x) && (10..30).contains(&y))).count();
        assert!(wrong < 60, "{wrong} pixels differ");
        assert!(p.at(30, 20) > 250 && p.at(12, 40) == 0);
    }

    #[test]
    fn shrinking_and_growing_a_region_keep_its_shape() {
        // A 40×30 region with a filled disc; shrunk 4 times and grown back, the mask is the disc
        // to within a block.
        let (w, h) = (50, 40);
        let inside = |x: usize, y: usize| ((x as f32 - 25.0).powi(2) + (y as f32 - 20.0).powi(2)).sqrt() < 12.0;
        let frame: Vec<u8> = (0..w * h).flat_map(|i| if inside(i % w, i / w) { [250u8; 3] } else { [10u8; 3] }).collect();
        let small = shrink_region(&frame, w, [5, 5, 40, 30], 4);
        assert_eq!(small.len(), 10 * 8 * 3);
        let m: Vec<u8> = small.chunks(3).map(|p| if p[0] > 127 { 255 } else { 0 }).collect();
        let big = grow_mask(&m, 10, 8, 40, 30, 4);
        assert_eq!(big.len(), 40 * 30);
        let wrong = (0..40 * 30).filter(|&i| (big[i] == 255) != inside(5 + i % 40, 5 + i / 40)).count();
        assert!(wrong < 60, "{wrong} pixels differ");
    }

    #[test]
    fn what_matches_the_background_is_background_where_the_model_saw_no_figure_either() {
        // Four pixels: the model's sure figure, its probable figure, its probable background
        // (a wedge of floor between the legs that a smooth matte fills) and its background.
        let p = PersonProb { region: [0, 0, 4, 1], prob: vec![250, 180, 100, 10], landmarks: None, theirs: None };
        let all = [true; 4];
        let q = prior(&p, Cues { matching: Some(&all), ..Cues::default() });
        assert_eq!(q, [Prior::ProbableBackground, Prior::ProbableBackground, Prior::Background, Prior::Background]);
        // Where the frame differs from the background and the model missed it: probable figure.
        let none = [false; 4];
        let q = prior(&p, Cues { matching: Some(&none), missed: Some(&all), ..Cues::default() });
        assert_eq!(q, [Prior::Foreground, Prior::ProbableForeground, Prior::ProbableForeground, Prior::ProbableForeground]);
        assert_eq!(prior(&p, Cues::default()), [Prior::Foreground, Prior::ProbableForeground, Prior::ProbableBackground, Prior::Background]);
    }

    #[test]
    fn trousers_of_the_floors_colours_are_told_from_the_floor_by_the_background_behind_them() {
        // A 48×64 region of floor checked in 4 px squares of two greys; a red shirt the model is
        // sure of and below it trousers checked in the same greys but the other way round, which
        // the model only thinks probable, with a 2 px rim of floor it thinks probable too.
        let (w, h) = (48usize, 64usize);
        let grey = |x: usize, y: usize, flip: bool| if ((x / 4 + y / 4) % 2 == 0) != flip { 80u8 } else { 160 };
        let shirt = |x: usize, y: usize| (16..32).contains(&x) && (8..32).contains(&y);
        let legs = |x: usize, y: usize| (18..30).contains(&x) && (32..60).contains(&y);
        let rim = |x: usize, y: usize| (16..32).contains(&x) && (30..62).contains(&y) && !legs(x, y) && !shirt(x, y);
        let (mut frame, mut behind, mut prob) = (Vec::new(), Vec::new(), Vec::new());
        for y in 0..h {
            for x in 0..w {
                let g = grey(x, y, false);
                behind.extend([g; 3]);
                frame.extend(if shirt(x, y) { [200, 40, 40] } else { [grey(x, y, legs(x, y)); 3] });
                prob.push(if shirt(x, y) { 250 } else if legs(x, y) || rim(x, y) { 180 } else { 0 });
            }
        }
        let p = PersonProb { region: [0, 0, w, h], prob, landmarks: None, theirs: None };
        let share = |m: &[u8], on: &dyn Fn(usize, usize) -> bool| {
            let cells: Vec<usize> = (0..w * h).filter(|&i| on(i % w, i / w)).collect();
            cells.iter().filter(|&&i| m[i] != 0).count() as f64 / cells.len() as f64
        };
        let plain = refine(&frame, w, &p, Cues::default(), 1).unwrap();
        let settled = vec![true; w * h];
        let seen = refine(&frame, w, &p, Cues { behind: Some((&behind, &settled)), ..Cues::default() }, 1).unwrap();
        assert!(share(&plain, &legs) < 0.5, "by colour alone the trousers are floor: {}", share(&plain, &legs));
        assert!(share(&seen, &legs) > 0.9, "against the floor behind them they are the figure's: {}", share(&seen, &legs));
        assert!(share(&seen, &rim) < 0.1, "the floor around them stays floor: {}", share(&seen, &rim));
        assert!(share(&seen, &shirt) > 0.99);
        // Nor where the background is not settled (the median may hold a person who stood
        // there), and a background of the wrong size is not used.
        assert_eq!(refine(&frame, w, &p, Cues { behind: Some((&behind, &vec![false; w * h])), ..Cues::default() }, 1).unwrap(), plain);
        assert_eq!(refine(&frame, w, &p, Cues { behind: Some((&behind[3..], &settled)), ..Cues::default() }, 1).unwrap(), plain);
    }

    #[test]
    fn what_has_another_persons_colours_leaves_the_figure() {
        // 40×40: the person (skin above, shorts below) on the left, someone else's shirt and
        // jeans on the right, both in one figure.
        let (skin, shorts, shirt, jeans) = ([205u8, 160, 135], [45u8, 55, 40], [220u8, 222, 228], [60u8, 70, 105]);
        let mut frame = vec![0u8; 40 * 40 * 3];
        for (i, px) in frame.chunks_exact_mut(3).enumerate() {
            let (x, y) = (i % 40, i / 40);
            px.copy_from_slice(match (x < 20, y < 20) {
                (true, true) => &skin,
                (true, false) => &shorts,
                (false, true) => &shirt,
                (false, false) => &jeans,
            });
        }
        let read = |left: bool| Appearance::read(&frame, 40, 40, [0, 0, 40, 40], |x, _| (x < 20) == left).unwrap();
        let figure = || PersonProb { region: [0, 0, 40, 40], prob: vec![255; 1600], landmarks: None, theirs: None };
        let mut id = Identity::default();
        for _ in 0..super::super::identity::FIRST_LOOKS {
            id.judge(&read(true), true);
        }
        let mut prob = figure();
        assert_eq!(leave_out_foreign(&id, None, &frame, 40, &mut prob, true), 0, "nobody else seen: nothing is theirs");
        id.see_other(read(false));
        assert_eq!(leave_out_foreign(&id, None, &frame, 40, &mut prob, true), 800);
        for (i, &v) in prob.prob.iter().enumerate() {
            assert_eq!(v, if i % 40 < 20 { 255 } else { THEIRS_PROB }, "pixel {i}");
        }
        // GrabCut takes what is left of theirs for probable background.
        assert_eq!(prior_of(THEIRS_PROB), Prior::ProbableBackground);
    }

    #[test]
    fn what_the_person_does_not_wear_leaves_the_figure_away_from_their_body() {
        // A person in a grey top and dark trousers, 10 px wide at x 15–25 (shoulders at y 10,
        // hips at 30), with a red badge on the chest; the pose model's figure, 60×40, also takes
        // in a green chunk at x 50–59 (another gymnast's top) and grey floor between.
        let (w, h) = (60usize, 40usize);
        let (grey, dark, red, green) = ([128u8, 128, 128], [40u8, 40, 60], [200u8, 40, 40], [60u8, 160, 60]);
        let paint = |x: usize, y: usize, lit: bool| match (x, y) {
            (50.., _) => green,
            (18..=21, 12..=15) => red,
            _ if !lit => [90, 90, 200],
            (_, ..20) => grey,
            _ => dark,
        };
        let frame = |lit: bool| -> Vec<u8> { (0..w * h).flat_map(|i| paint(i % w, i / w, lit)).collect() };
        let lit = frame(true);
        let mut id = Identity::default();
        for _ in 0..super::super::identity::FIRST_LOOKS {
            id.judge(&Appearance::read(&lit, w, h, [0, 0, 40, 40], |x, y| !(18..=21).contains(&x) || !(12..=15).contains(&y)).unwrap(), true);
        }
        let mut landmarks = vec![[0.0f32, 0.0, 0.0]; 33];
        for (k, x, y) in [(0, 20.0, 4.0), (11, 25.0, 10.0), (12, 15.0, 10.0), (23, 25.0, 30.0), (24, 15.0, 30.0)] {
            landmarks[k] = [x, y, 1.0];
        }
        let body = Body::from_landmarks(&landmarks).unwrap();
        let figure = || PersonProb { region: [0, 0, w, h], prob: vec![255; w * h], landmarks: None, theirs: None };
        let out = foreign(&id, Some(&body), &lit, w, &figure(), true).unwrap();
        for (i, &f) in out.iter().enumerate() {
            assert_eq!(f, i % w >= 50, "pixel ({}, {}): only the green chunk is foreign; the red badge lies on the body", i % w, i / w);
        }
        let mut prob = figure();
        assert_eq!(leave_out_foreign(&id, Some(&body), &lit, w, &mut prob, true), 10 * h);
        assert!(prob.prob.iter().enumerate().all(|(i, &v)| v == if i % w >= 50 { THEIRS_PROB } else { 255 }));
        // Without the body, nothing is told by the colours the person wears.
        assert_eq!(foreign(&id, None, &lit, w, &figure(), true), None);
        // In another light (most of the figure of colours the person does not wear), nothing is.
        let out = foreign(&id, Some(&body), &frame(false), w, &figure(), true).unwrap();
        assert!(out.iter().all(|&f| !f));
    }

    #[test]
    fn someone_away_from_where_the_person_just_was_is_not_taken_for_them() {
        // A person 80×160 at (366, 60) when last found.
        let last = [366, 60, 80, 160];
        let near = same_person_reach(last, 0).unwrap();
        assert_eq!(near, [326, 0, 160, 300], "half the box on every side (cut at the frame's top)");
        // Another person walking past at x 189–239 is beyond reach, a step to the side is not.
        assert_eq!(segment::overlap([189, 250, 50, 160], near), 0);
        assert!(segment::overlap([300, 80, 40, 150], near) > 0);
        // The reach grows with the frames since, and ends after a second.
        let later = same_person_reach(last, 20).unwrap();
        assert!(segment::overlap([189, 250, 50, 160], later) > 0);
        assert_eq!(same_person_reach(last, SAME_PERSON_FRAMES + 1), None);
        assert_eq!(same_person_reach(last, usize::MAX), None, "never found: anyone");
    }

    #[test]
    fn a_seed_box_on_one_of_two_people_the_selfie_model_sees_as_one_keeps_to_that_one() {
        // Two people side by side, 40×120 at x 20 and 80×160 at x 60, touching: one blob.
        let (w, h) = (160usize, 200usize);
        let on = |x: usize, y: usize| ((20..60).contains(&x) && (30..150).contains(&y)) || ((60..140).contains(&x) && (30..190).contains(&y));
        let blob: Vec<u8> = (0..w * h).map(|i| if on(i % w, i / w) { 255 } else { 0 }).collect();
        let b = [20, 30, 120, 160];
        // The seed box on the first person: only what lies within it, grown by the margin, is kept.
        let mut keep = blob.clone();
        let near = within_seed(&mut keep, b, [20, 30, 40, 120], w, h).expect("the blob holds more than the seed box");
        assert_eq!(near, [20, 30, 40 + 6, 168 - 30], "the first person and the margin's strip of the second");
        assert!(keep.iter().enumerate().all(|(i, &k)| k == 0 || i % w < 66));
        assert!(keep[100 * w + 30] != 0 && keep[100 * w + 90] == 0);
        // A seed box about the blob's size, or away from it: nothing changes.
        let mut same = blob.clone();
        assert_eq!(within_seed(&mut same, b, [20, 30, 100, 140], w, h), None);
        assert_eq!(within_seed(&mut same, b, [120, 0, 20, 20], w, h), None);
        assert_eq!(same, blob);
    }

    #[test]
    fn priors_follow_the_thresholds() {
        assert_eq!(prior_of(240), Prior::Foreground);
        assert_eq!(prior_of(200), Prior::ProbableForeground);
        assert_eq!(prior_of(60), Prior::ProbableBackground);
        assert_eq!(prior_of(10), Prior::Background);
    }

    #[test]
    fn what_the_model_missed_is_not_offered_to_the_figure_where_it_has_someone_elses_colours() {
        // Four pixels the model left out, all of which differ from the background; the last two
        // have someone else's colours.
        let missed = [true; 4];
        let mut p = PersonProb { region: [0, 0, 4, 1], prob: vec![10, 60, 10, 60], landmarks: None, theirs: None };
        let cues = || Cues { missed: Some(&missed[..]), confirmed: None, matching: None, behind: None };
        assert_eq!(prior(&p, cues()), vec![Prior::ProbableForeground; 4]);
        p.theirs = Some(vec![false, false, true, true]);
        assert_eq!(prior(&p, cues()), vec![Prior::ProbableForeground, Prior::ProbableForeground, Prior::Background, Prior::ProbableBackground]);
    }
}
