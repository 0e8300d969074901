//! The learned segmenter's background model (Sec. III-A cuts the figure by graph cut *with a
//! background model*): a clip median, and, per frame, what it says of the person's region
//! ([`Cue`]). The parts of the figure the pose model missed (a head it took for background, feet
//! below a face-on stance) are found as what differs from that background and is joined to what
//! the model did find; those pixels become probable foreground in GrabCut's prior, and GrabCut's
//! colour models still decide them. Where the model's figure also differs from the background,
//! the two cues agree and the pixels are sure foreground: checked trousers over a checked floor
//! look like the floor to GrabCut's colour models, yet differ from the floor behind them. The
//! median is kept at two resolutions: coarse for the whole frame, fine inside the region, where a
//! small figure's legs are a few pixels wide.
//!
//! Used only where the camera holds still: a frame whose surroundings (outside the person's
//! region) differ from the median in more than [`MOVED_SHARE`] of their textured pixels (edges
//! of the median: a moving camera shifts them, while a plain court or lawn stays the same under a
//! pan) says the camera moved, or the median is wrong there, and gets no evidence. A person who
//! stays put is absorbed by the median and simply gets none either. What is offered stays within
//! [`REACH`] of the figure's height from what the model found, so a line or a shadow that runs
//! away from the figure is not carried along, and inside the box of the body's landmarks (with a
//! margin for the top of the head), so a burned-in counter beside the figure is not either; and
//! the difference is opened first, which removes such thin strokes where they do touch it.

use super::person::{shrink_region, PersonProb};
use super::segment;

/// Width the coarse median is kept at (frames are reduced by a whole factor to about this).
pub const WIDTH: usize = 160;
/// Width the fine median and the backdrop's samples are kept at (a whole factor of the frame).
pub const FINE_WIDTH: usize = 640;
/// Largest share of the surroundings' pixels that may differ from the median in a frame whose
/// camera is taken to hold still.
pub const MOVED_SHARE: f64 = 0.08;
/// Most of the background's textured pixels that may differ, the figure's included, for
/// [`Backdrop::moving`] to say what moves.
pub const STILL_SHARE: f64 = 0.3;
/// Frames the median is taken over, spread evenly through the clip.
pub const SAMPLES: usize = 41;
/// How far from the model's figure offered pixels may lie, as a share of the figure's height.
pub const REACH: f64 = 0.2;
/// Margins around the landmarks' box, as shares of its height: sideways, and above (the top of
/// the head lies above the eyes and ears; set on the synthetic actor, whose head is a plain disk
/// the model's landmarks place low: 0.3 lost most of it). Below there is none: feet the model missed
/// often lie below the ankles it placed too high, and [`REACH`] bounds what is offered there.
const MARGIN: [f64; 2] = [0.06, 0.5];
/// Grey-level step between neighbours of the median that makes a pixel textured.
const EDGE: u8 = 24;

/// What the background model says of one pixel of the person's region ([`Backdrop::cues`]).
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Cue {
    /// Nothing: the pixel matches the background, or its difference is not joined to the figure.
    Silent,
    /// It differs from the background beside the figure, where the model gave it less than ½: a
    /// part the model missed, probable foreground for GrabCut.
    Missed,
    /// It differs from the background where the model gave it more than ½: two cues agree, and it
    /// is sure foreground (legs that look like the floor to GrabCut's colour models still differ
    /// from the floor behind them).
    Confirmed,
}

/// One resolution of the clip's median background: 1/`f` of the frame size.
#[derive(Debug, Clone)]
struct Level {
    /// Reduction factor.
    f: usize,
    /// Reduced size.
    sw: usize,
    sh: usize,
    /// Reduced RGB8 median.
    rgb: Vec<u8>,
    /// Its textured pixels (see [`EDGE`]).
    textured: Vec<bool>,
}

impl Level {
    fn new(rgb: Vec<u8>, sw: usize, sh: usize, f: usize) -> Level {
        let grey: Vec<u8> = rgb.chunks_exact(3).map(|p| ((u16::from(p[0]) + 2 * u16::from(p[1]) + u16::from(p[2])) / 4) as u8).collect();
        let textured = (0..sw * sh).map(|i| {
            let (x, y) = (i % sw, i / sw);
            (x + 1 < sw && grey[i].abs_diff(grey[i + 1]) > EDGE) || (y + 1 < sh && grey[i].abs_diff(grey[i + sw]) > EDGE)
        }).collect();
        Level { f, sw, sh, rgb, textured }
    }

    /// Whether a `w`×`h` frame is the clip's size.
    fn fits(&self, w: usize, h: usize) -> bool {
        w.div_ceil(self.f) == self.sw && h.div_ceil(self.f) == self.sh
    }
}

/// The clip's median background, at two resolutions: coarse (about [`WIDTH`] wide) to tell
/// whether the camera held still and what moves, fine (about [`FINE_WIDTH`] wide) for the cues
/// inside the person's region, where a small figure's legs are a few pixels wide.
#[derive(Debug, Clone)]
pub struct Backdrop {
    coarse: Level,
    fine: Level,
}

/// The factor the backdrop keeps its samples at: it brings a `w`-wide frame to about
/// [`FINE_WIDTH`].
#[must_use]
pub fn factor(w: usize) -> usize {
    (w / FINE_WIDTH).max(1)
}

/// The coarse level's factor for a `w`-wide frame sampled at `f`: a multiple of `f` that brings
/// it to about [`WIDTH`].
fn coarse_factor(w: usize, f: usize) -> usize {
    f * ((w / f) / WIDTH).max(1)
}

/// A `w`×`h` RGB8 frame reduced by `f` (box average), as the backdrop keeps its samples.
#[must_use]
pub fn reduce(frame: &[u8], w: usize, h: usize, f: usize) -> Vec<u8> {
    shrink_region(frame, w, [0, 0, w, h], f)
}

impl Backdrop {
    /// The lαβ statistics of the median background: the light the clip was filmed in (stored in
    /// the graph's META for lighting harmonisation).
    #[must_use]
    pub fn light(&self) -> Option<crate::core::harmonise::Stats> {
        crate::core::harmonise::rgb8_stats(&self.coarse.rgb, self.coarse.sw, self.coarse.sh)
    }

    /// The median of `reduced` frames (each from [`reduce`] with `f` of a `w`×`h` frame, at most
    /// [`SAMPLES`] of them taken, evenly spread); `None` without frames.
    #[must_use]
    pub fn new(reduced: &[Vec<u8>], w: usize, h: usize, f: usize) -> Option<Backdrop> {
        let (sw, sh) = (w.div_ceil(f), h.div_ceil(f));
        let step = (reduced.len() / SAMPLES).max(1);
        let picked: Vec<&[u8]> = reduced.iter().step_by(step).map(Vec::as_slice).filter(|r| r.len() == sw * sh * 3).collect();
        if picked.is_empty() {
            return None;
        }
        let fine = Level::new(segment::median_background(&picked, sw, sh), sw, sh, f);
        let k = coarse_factor(w, f) / f;
        let coarse = Level::new(reduce(&fine.rgb, sw, sh, k), sw.div_ceil(k), sh.div_ceil(k), f * k);
        Some(Backdrop { coarse, fine })
    }

    /// What of `frame` differs from the background by more than `threshold`, as a reduced mask
    /// (1/`f` of the frame's size, row-major, opened 3×3), with the reduction factor and reduced
    /// width; `None` when more than [`STILL_SHARE`] of the background's textured pixels differ
    /// (the camera moved, or the light changed) or the frame is not the clip's size.
    #[must_use]
    pub fn moving(&self, frame: &[u8], w: usize, h: usize, threshold: u8) -> Option<(Vec<u8>, usize, usize)> {
        let c = &self.coarse;
        if !c.fits(w, h) {
            return None;
        }
        let diff = segment::difference_mask(&reduce(frame, w, h, c.f), &c.rgb, threshold);
        // The background's textured pixels, or all of them where it has next to no texture.
        let mut textured = c.textured.iter().filter(|&&t| t).count();
        let mut moved = c.textured.iter().zip(&diff).filter(|(&t, &d)| t && d != 0).count();
        if textured < 50 {
            (textured, moved) = (diff.len(), diff.iter().filter(|&&d| d != 0).count());
        }
        if moved as f64 > STILL_SHARE * textured as f64 {
            return None;
        }
        Some((segment::open(&diff, c.sw, c.sh), c.f, c.sw))
    }

    /// What the background says of each pixel of `p`'s region (region-sized, row-major). A pixel
    /// that differs from the background by more than `threshold` and lies in a connected part of
    /// that difference which holds the model's figure (probability ≥ ½) is [`Cue::Missed`] where
    /// the model gave it less than ½ (at the coarse level), and [`Cue::Confirmed`] where it gave
    /// it more and the pixel is one pixel inside that difference (at the fine level).
    /// `None` when the frame's surroundings say the camera moved (or the region is the frame), or
    /// without the pose model's landmarks, or when nothing is missed or confirmed.
    #[must_use]
    pub fn cues(&self, frame: &[u8], w: usize, h: usize, p: &PersonProb, threshold: u8) -> Option<Vec<Cue>> {
        let body = body_box(p.landmarks.as_deref()?)?;
        let (c, fine) = (&self.coarse, &self.fine);
        if !c.fits(w, h) || !fine.fits(w, h) {
            return None;
        }
        let [rx, ry, rw, rh] = p.region;
        // The region in coarse pixels, rounded outwards.
        let (cx0, cy0, cx1, cy1) = (rx / c.f, ry / c.f, (rx + rw).div_ceil(c.f).min(c.sw), (ry + rh).div_ceil(c.f).min(c.sh));
        let diff = segment::difference_mask(&reduce(frame, w, h, c.f), &c.rgb, threshold);
        // The surroundings' textured pixels, or all of them where the scene has next to no texture.
        let count = |textured_only: bool| {
            let (mut around, mut moved) = (0usize, 0usize);
            for y in 0..c.sh {
                for x in 0..c.sw {
                    let i = y * c.sw + x;
                    if !(x >= cx0 && x < cx1 && y >= cy0 && y < cy1) && (!textured_only || c.textured[i]) {
                        around += 1;
                        moved += usize::from(diff[i] != 0);
                    }
                }
            }
            (around, moved)
        };
        let (mut around, mut moved) = count(true);
        if around < 50 {
            (around, moved) = count(false);
        }
        if around < 50 || moved as f64 > MOVED_SHARE * around as f64 {
            return None;
        }
        // Parts the model missed, at the coarse level, whose opening removes strokes as thin as
        // a burned-in counter's; what it found, confirmed at the fine level, where a small
        // figure's legs are still several pixels wide.
        let (Some(coarse), Some(fine)) = (c.apart(frame, w, h, p, threshold), fine.apart(frame, w, h, p, threshold)) else { return None };
        let mut out = vec![Cue::Silent; rw * rh];
        let mut any = false;
        for y in 0..rh {
            for x in 0..rw {
                let (fx, fy) = (rx + x, ry + y);
                let in_body = fx as f64 >= body[0] && fx as f64 <= body[2] && fy as f64 >= body[1] && fy as f64 <= body[3];
                if !in_body {
                    continue;
                }
                let cue = if p.prob[y * rw + x] < 128 { (coarse.joined(fx, fy) == Some(true)).then_some(Cue::Missed) } else { (fine.core(fx, fy) == Some(true)).then_some(Cue::Confirmed) };
                if let Some(cue) = cue {
                    out[y * rw + x] = cue;
                    any = true;
                }
            }
        }
        any.then_some(out)
    }
}

/// The difference from one level of the median inside a person's region: opened, cut to
/// [`REACH`] of the model's figure, in parts labelled by whether they hold any of it.
struct Apart {
    /// The region in the level's pixels: corner, size, and the level's factor.
    x0: usize,
    y0: usize,
    bw: usize,
    bh: usize,
    f: usize,
    /// Per level pixel: whether it lies in a part of the difference that holds the model's figure.
    joined: Vec<bool>,
    /// Per level pixel: whether it lies one pixel inside the difference (see [`segment::erode`]).
    core: Vec<bool>,
}

impl Apart {
    fn at(&self, x: usize, y: usize) -> Option<usize> {
        let (sx, sy) = (x / self.f, y / self.f);
        (sx >= self.x0 && sy >= self.y0 && sx < self.x0 + self.bw && sy < self.y0 + self.bh).then(|| (sy - self.y0) * self.bw + sx - self.x0)
    }

    /// Whether frame pixel (x, y) lies in a part of the difference joined to the figure (`None`
    /// outside the region).
    fn joined(&self, x: usize, y: usize) -> Option<bool> {
        self.at(x, y).map(|k| self.joined[k])
    }

    /// Whether frame pixel (x, y) lies in the joined difference's core.
    fn core(&self, x: usize, y: usize) -> Option<bool> {
        self.at(x, y).map(|k| self.joined[k] && self.core[k])
    }
}

impl Level {
    /// What of `p`'s region differs from this level's median by more than `threshold`
    /// ([`Apart`]); `None` where the model's figure has no pixel at this level.
    fn apart(&self, frame: &[u8], w: usize, h: usize, p: &PersonProb, threshold: u8) -> Option<Apart> {
        let [rx, ry, rw, rh] = p.region;
        let f = self.f;
        // The region in this level's pixels, rounded outwards.
        let (x0, y0, x1, y1) = (rx / f, ry / f, (rx + rw).div_ceil(f).min(self.sw), (ry + rh).div_ceil(f).min(self.sh));
        let (bw, bh) = (x1 - x0, y1 - y0);
        let small = shrink_region(frame, w, [x0 * f, y0 * f, (x1 * f).min(w) - x0 * f, (y1 * f).min(h) - y0 * f], f);
        let mut local = segment::difference_mask(&small, &crop(&self.rgb, self.sw, [x0, y0, bw, bh]), threshold);
        let mut figure = vec![false; bw * bh];
        for y in 0..bh {
            for x in 0..bw {
                // The model's probability at the block's centre (frame pixels).
                let (fx, fy) = (((x0 + x) * f + f / 2).min(w - 1), ((y0 + y) * f + f / 2).min(h - 1));
                figure[y * bw + x] = fx >= rx && fy >= ry && fx < rx + rw && fy < ry + rh && p.prob[(fy - ry) * rw + fx - rx] >= 128;
            }
        }
        // Within reach of the model's figure only.
        let rows: Vec<usize> = (0..bh).filter(|&y| (0..bw).any(|x| figure[y * bw + x])).collect();
        let (Some(top), Some(bottom)) = (rows.first(), rows.last()) else { return None };
        let reach = ((bottom + 1 - top) as f64 * REACH).ceil() as usize;
        let near = segment::dilate(&figure.iter().map(|&v| u8::from(v) * 255).collect::<Vec<_>>(), bw, bh, reach);
        for (l, n) in local.iter_mut().zip(&near) {
            if *n == 0 {
                *l = 0;
            }
        }
        // Opened (3×3, level pixels): thin strokes such as a burned-in counter's digits, or the
        // one-pixel seams a slight sway leaves along edges, are not parts of a figure.
        let local = segment::open(&local, bw, bh);
        // Only the difference's core confirms: along the figure's rim the model's probability and
        // a blurred edge both spill a pixel past it, and GrabCut decides the rim.
        let core = segment::erode(&local, bw, bh).iter().map(|&v| v != 0).collect();
        let (labels, comps) = segment::components(&local, bw, bh);
        let mut holds = vec![false; comps.len() + 1];
        for (i, &l) in labels.iter().enumerate() {
            if l != 0 && figure[i] {
                holds[l as usize] = true;
            }
        }
        let joined = labels.iter().map(|&l| l != 0 && holds[l as usize]).collect();
        Some(Apart { x0, y0, bw, bh, f, joined, core })
    }
}

/// The `region` (x, y, w, h) of an RGB8 image `w` wide.
fn crop(rgb: &[u8], w: usize, region: [usize; 4]) -> Vec<u8> {
    let [rx, ry, rw, rh] = region;
    (ry..ry + rh).flat_map(|y| rgb[(y * w + rx) * 3..(y * w + rx + rw) * 3].iter().copied()).collect()
}

/// The landmarks' box `[x0, y0, x1, y1]` (frame pixels) grown by [`MARGIN`], open below; `None`
/// without a usable landmark.
fn body_box(landmarks: &[[f32; 3]]) -> Option<[f64; 4]> {
    let pts: Vec<[f64; 2]> = landmarks.iter().filter(|l| l[0].is_finite() && l[1].is_finite()).map(|l| [f64::from(l[0]), f64::from(l[1])]).collect();
    if pts.len() < 2 {
        return None;
    }
    let (mut b0, mut b1) = ([f64::MAX; 2], [f64::MIN; 2]);
    for p in &pts {
        for k in 0..2 {
            b0[k] = b0[k].min(p[k]);
            b1[k] = b1[k].max(p[k]);
        }
    }
    let hgt = (b1[1] - b0[1]).max(1.0);
    Some([b0[0] - MARGIN[0] * hgt, b0[1] - MARGIN[1] * hgt, b1[0] + MARGIN[0] * hgt, f64::INFINITY])
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn light_is_the_median_backgrounds_statistics() {
        // Nine frames of a two-tone wall, a figure passing across three of them: the median is
        // the wall, and so is the light.
        let (w, h) = (64usize, 48usize);
        let wall: Vec<u8> = (0..w * h).flat_map(|i| if i % w < 32 { [150u8, 120, 90] } else { [90, 110, 140] }).collect();
        let frames: Vec<Vec<u8>> = (0..9).map(|k| {
            let mut f = wall.clone();
            if k % 3 == 0 {
                for y in 10..40 {
                    for x in 5 * k..5 * k + 10 {
                        f[(y * w + x) * 3..(y * w + x) * 3 + 3].copy_from_slice(&[250, 20, 20]);
                    }
                }
            }
            f
        }).collect();
        let f = 1;
        let reduced: Vec<Vec<u8>> = frames.iter().map(|fr| reduce(fr, w, h, f)).collect();
        let b = Backdrop::new(&reduced, w, h, f).expect("a backdrop");
        let light = b.light().expect("statistics");
        let truth = crate::core::harmonise::rgb8_stats(&wall, w, h).unwrap();
        for c in 0..3 {
            assert!((light.mean[c] - truth.mean[c]).abs() < 1e-3 && (light.sd[c] - truth.sd[c]).abs() < 1e-3, "{light:?} vs {truth:?}");
        }
    }

    /// A grey 64×48 scene; the figure is a 10×30 red bar whose top 6 rows (a "head") the model
    /// missed, a blue blob apart from it that is not the figure, and a new dark line across the
    /// floor that touches the figure's feet (a court line a slight pan moved).
    fn scene(with_blob: bool) -> Vec<u8> {
        let (w, h) = (64, 48);
        let mut f = vec![120u8; w * h * 3];
        for y in 0..h {
            for x in 0..w {
                let i = (y * w + x) * 3;
                if (27..37).contains(&x) && (8..38).contains(&y) {
                    f[i..i + 3].copy_from_slice(&[220, 30, 30]);
                }
                if with_blob && (50..56).contains(&x) && (20..26).contains(&y) {
                    f[i..i + 3].copy_from_slice(&[30, 30, 220]);
                }
                if with_blob && (35..38).contains(&y) && !(27..37).contains(&x) {
                    f[i..i + 3].copy_from_slice(&[40, 40, 40]);
                }
            }
        }
        f
    }

    fn model_found_the_body() -> PersonProb {
        // Region 16..56 × 4..44; the model's probability covers rows 14..38 of the bar only.
        let region = [16, 4, 40, 40];
        let prob = (0..40 * 40).map(|i| { let (x, y) = (16 + i % 40, 4 + i / 40); if (27..37).contains(&x) && (14..38).contains(&y) { 255 } else { 0 } }).collect();
        // Landmarks from the head's middle to the feet, the bar's width.
        let landmarks = vec![[27.0, 11.0, 1.0], [36.0, 37.0, 1.0]];
        PersonProb { region, prob, landmarks: Some(landmarks) }
    }

    #[test]
    fn the_missed_head_is_found_and_what_is_apart_from_the_figure_or_far_from_it_is_not() {
        let (w, h) = (64, 48);
        let empty = vec![120u8; w * h * 3];
        let b = Backdrop::new(&[reduce(&empty, w, h, 1)], w, h, 1).unwrap();
        let p = model_found_the_body();
        let m = b.cues(&scene(true), w, h, &p, 28).expect("a still camera");
        let at = |x: usize, y: usize| m[(y - 4) * 40 + x - 16] == Cue::Missed;
        assert!(at(30, 10) && at(35, 12), "the head's pixels are missed parts");
        assert!(at(26, 37), "the line where it touches the feet is offered (GrabCut decides it)");
        assert!(!at(18, 37), "the line beyond reach of the figure is not");
        // Without landmarks there is no body to bound what is offered: nothing is.
        assert!(b.cues(&scene(true), w, h, &PersonProb { landmarks: None, ..p.clone() }, 28).is_none());
        assert!(!at(30, 25), "what the model found is not repeated");
        assert_eq!(m[(25 - 4) * 40 + 30 - 16], Cue::Confirmed, "what it found that differs from the floor is confirmed");
        assert!(!at(52, 22), "the blob apart from the figure is not the figure");
        assert!(!at(20, 10), "unchanged background is not");
    }

    #[test]
    fn a_small_figures_thin_leg_is_confirmed_at_the_fine_level() {
        // A 640×480 clip of grey floor: the fine level keeps it whole, the coarse one 4× smaller.
        let (w, h) = (640, 480);
        assert_eq!((factor(w), coarse_factor(w, factor(w))), (1, 4));
        let floor = vec![120u8; w * h * 3];
        let b = Backdrop::new(&[reduce(&floor, w, h, 1)], w, h, 1).unwrap();
        // A figure: a 20×40 body and a 4 px wide leg 40 px long below it, both of which the model
        // gives more than one half, and a strip beside the leg it also gives that to but which is
        // floor.
        let body = |x: usize, y: usize| (300..320).contains(&x) && (200..240).contains(&y);
        let leg = |x: usize, y: usize| (305..309).contains(&x) && (240..280).contains(&y);
        let strip = |x: usize, y: usize| (309..315).contains(&x) && (240..280).contains(&y);
        let mut frame = floor.clone();
        for y in 0..h {
            for x in 0..w {
                if body(x, y) || leg(x, y) {
                    frame[(y * w + x) * 3..(y * w + x) * 3 + 3].copy_from_slice(&[60, 90, 170]);
                }
            }
        }
        let region = [260, 180, 100, 120];
        let prob = (0..100 * 120).map(|i| { let (x, y) = (260 + i % 100, 180 + i / 100); if body(x, y) || leg(x, y) || strip(x, y) { 200 } else { 0 } }).collect();
        let p = PersonProb { region, prob, landmarks: Some(vec![[300.0, 205.0, 1.0], [320.0, 275.0, 1.0]]) };
        let cues = b.cues(&frame, w, h, &p, 28).expect("a still camera");
        let at = |x: usize, y: usize| cues[(y - 180) * 100 + x - 260];
        // The leg's core, one pixel in from its sides (its top joins the body).
        let legs = (240..279).flat_map(|y| (306..308).map(move |x| (x, y))).filter(|&(x, y)| at(x, y) == Cue::Confirmed).count();
        assert_eq!(legs, 2 * 39, "the leg's core is confirmed");
        assert_eq!(at(305, 250), Cue::Silent, "its rim is left to GrabCut");
        assert_eq!(at(310, 250), Cue::Silent, "the floor beside it is not");
        assert_eq!(at(310, 220), Cue::Confirmed);
    }

    #[test]
    fn a_moved_camera_gives_no_evidence() {
        let (w, h) = (64, 48);
        let b = Backdrop::new(&[reduce(&vec![120u8; w * h * 3], w, h, 1)], w, h, 1).unwrap();
        let mut moved = scene(false);
        // The surroundings change everywhere (a pan over a textured scene).
        for (i, v) in moved.iter_mut().enumerate() {
            if (i / 3) % 64 < 16 || (i / 3) % 64 >= 56 {
                *v = 200;
            }
        }
        assert!(b.cues(&moved, w, h, &model_found_the_body(), 28).is_none());
    }
}
