//! The learned segmenter's background model (Sec. III-A cuts the figure by graph cut *with a
//! background model*): a clip median at low resolution (taken per pixel at a finer one), and, per frame, the parts of the figure
//! the pose model missed (a head it took for background, feet below a face-on stance) found as
//! what differs from that background and is joined to what the model did find. Those pixels become
//! probable foreground in GrabCut's prior; GrabCut's colour models still decide them. Where the
//! model's figure itself differs from the background, the two cues agree, and it is foreground
//! GrabCut keeps (a small figure's legs, dark on a dark floor, that its colour models gave away).
//! A figure under [`FINE_BELOW`] of the median's cells tall is judged on the samples' finer grid.
//! What matches the median ([`Backdrop::matching`]) is probable background where the model gave
//! it to the figure, and sure background where the model did not either.
//!
//! Used only where the camera holds still: a frame whose surroundings (outside the person's
//! region) differ from the median in more than [`MOVED_SHARE`] of their steady pixels (edges of
//! the median, where the samples agree with it: a moving camera shifts them, while a plain court
//! or lawn stays the same under a pan, and foliage in the wind moves without the camera) says the
//! camera moved, or the median is wrong there, and gets no evidence. A person who
//! stays put is absorbed by the median and simply gets none either. What is offered stays within
//! [`REACH`] of the figure's height from what the model found, so a line or a shadow that runs
//! away from the figure is not carried along, and inside the box of the body's landmarks (with a
//! margin for the top of the head), so a burned-in counter beside the figure is not either; and
//! the difference is opened first, which removes such thin strokes where they do touch it.

use super::body::Body;
use super::person::{shrink_region, PersonProb};
use super::segment;
use rayon::prelude::*;

/// Width the median is kept at (frames are reduced by a whole factor to about this).
pub const WIDTH: usize = 160;
/// Longer side the samples are kept at, and their median taken at, before it is reduced to
/// [`WIDTH`] (a whole factor of the frame, [`sample_factor`]). Per pixel, a small figure's thin legs cover a pixel of the
/// floor in few of the samples; box-averaged first, they touch a block in many more, and their
/// colour enters the median there.
pub const SAMPLE_WIDTH: usize = 640;
/// Largest share of the surroundings' pixels that may differ from the median in a frame whose
/// camera is taken to hold still.
pub const MOVED_SHARE: f64 = 0.08;
/// Fewest pixels the surroundings must hold for [`Backdrop::holds_still`] to judge on them.
pub const MIN_AROUND: usize = 50;
/// Most of the background's textured pixels that may differ, the figure's included, for
/// [`Backdrop::moving`] to say what moves.
pub const STILL_SHARE: f64 = 0.3;
/// Share of the background's pixels that must be textured for [`STILL_SHARE`] to count them
/// alone: a blurred backdrop whose texture is its horizon line and little else (tuning panned
/// actor 63: 34–77 textured pixels of 19,200) would otherwise count as the camera moving
/// whenever the figure crosses that line, and detection would lose the test of what moves.
pub const FEW_TEXTURED: f64 = 0.01;
/// Most of the model's figure that may match the median for [`Backdrop::matching`] to say
/// anything: where more does, the person stood still long enough to be in the median.
pub const MATCH_SHARE: f64 = 0.25;
/// Half the side, in sample pixels, of the square around a pixel that must mostly match for
/// [`Backdrop::matching`] to count it and the pixels next to it: floor between the legs matches
/// as a whole, clothes of the floor's colours and pattern only here and there.
pub const SOLID_RADIUS: usize = 2;
/// Share of that square that must match.
pub const SOLID_SHARE: f64 = 0.8;

/// A summed-area table of `m` (`w`×`h`), one row and column of zeros first.
fn summed(m: &[bool], w: usize, h: usize) -> Vec<u32> {
    let mut s = vec![0u32; (w + 1) * (h + 1)];
    for y in 0..h {
        for x in 0..w {
            s[(y + 1) * (w + 1) + x + 1] = u32::from(m[y * w + x]) + s[y * (w + 1) + x + 1] + s[(y + 1) * (w + 1) + x] - s[y * (w + 1) + x];
        }
    }
    s
}

/// How many of the square of half-side `r` around pixel `i` are set, and its size (cut by the
/// edges), from the summed-area table `s` of a `w`×`h` mask.
fn in_square(s: &[u32], w: usize, h: usize, i: usize, r: usize) -> (u32, usize) {
    let (x, y) = (i % w, i / w);
    let (x0, y0, x1, y1) = (x.saturating_sub(r), y.saturating_sub(r), (x + r + 1).min(w), (y + r + 1).min(h));
    (s[y1 * (w + 1) + x1] + s[y0 * (w + 1) + x0] - s[y0 * (w + 1) + x1] - s[y1 * (w + 1) + x0], (x1 - x0) * (y1 - y0))
}

/// The pixels of `m` (`w`×`h`) beside (within one pixel of) a core pixel, one most of whose
/// square of half-side `r` is set ([`SOLID_SHARE`]): a solid area of `m` and its rim, without
/// the specks of `m` scattered through an area that is mostly unset.
fn solid(m: &[bool], w: usize, h: usize, r: usize) -> Vec<bool> {
    let s = summed(m, w, h);
    let core: Vec<bool> = (0..w * h).map(|i| { let (set, n) = in_square(&s, w, h, i, r); m[i] && f64::from(set) >= SOLID_SHARE * n as f64 }).collect();
    let c = summed(&core, w, h);
    (0..w * h).map(|i| m[i] && in_square(&c, w, h, i, 1).0 > 0).collect()
}

/// Frames the median is taken over, spread evenly through the clip.
pub const SAMPLES: usize = 41;
/// Pixels (of the samples' grid, at least; more above 320 px wide) a person's pixels are grown
/// by before [`Backdrop::leaving_out`] leaves them out: the selfie model's soft edge.
pub const PEOPLE_MARGIN: usize = 2;
/// The share of the samples that must see behind a person for the median to be theirs alone.
pub const MIN_SEEN_BEHIND: f64 = 0.125;
/// Largest share of a sample the people [`Backdrop::leaving_out`] is given may cover for it to
/// leave them out. Above it the selfie model has taken the scene for a person (a busy, colourful
/// backdrop: tuning actor 5, 0.60–0.73 of every sample, and its median left to the few samples
/// the figure stood in front of), and the sample counts everywhere. The people in the real clips
/// cover at most 0.23 of a sample, but for the segway rider close to the lens at the end (0.61).
pub const MAX_PEOPLE_SHARE: f64 = 0.5;
/// How far from the model's figure offered pixels may lie, as a share of the figure's height.
pub const REACH: f64 = 0.2;
/// Margins around the landmarks' box, as shares of its height: sideways, and above (the top of
/// the head lies above the eyes and ears; set on the synthetic actor, whose head is a plain disk
/// the model's landmarks place low: 0.3 lost most of it). Below there is none: feet the model missed
/// often lie below the ankles it placed too high, and [`REACH`] bounds what is offered there.
const MARGIN: [f64; 2] = [0.06, 0.5];
/// Height, in the median's cells, under which [`Backdrop::missed`] judges the figure on the
/// samples' finer grid instead (tuning actor 44, a 106 px figure at 640×480: its legs, 9 px wide,
/// were 2 cells of 4 px and fell to the opening).
pub const FINE_BELOW: usize = 48;
/// Grey-level step between neighbours of the median that makes a pixel textured.
const EDGE: u8 = 24;

/// The clip's median background at 1/`f` of the frame size.
#[derive(Debug, Clone)]
pub struct Backdrop {
    /// Reduction factor.
    f: usize,
    /// Reduced size.
    sw: usize,
    sh: usize,
    /// Reduced RGB8 median.
    rgb: Vec<u8>,
    /// Its textured pixels (see [`EDGE`]).
    textured: Vec<bool>,
    /// The median at the samples' size, before it was reduced: their factor of the frame, width,
    /// and RGB8 ([`Backdrop::matching`]).
    fine: (usize, usize, Vec<u8>),
    /// Per pixel of `fine`, whether the median is settled there ([`settled`]).
    settled: Vec<bool>,
    /// Per pixel of `fine`, whether the median there was taken over samples that see behind the
    /// people ([`median_outside`]): the scene, not a person who stayed put. All `false` where
    /// nobody was left out (the plain median) or the median came from elsewhere.
    scene: Vec<bool>,
    /// Per reduced pixel, whether it is textured and the median is settled behind most of it
    /// ([`steady`]).
    steady: Vec<bool>,
}

/// The factor the samples of a `w`×`h` frame are kept at: about [`SAMPLE_WIDTH`] along its
/// longer side (a phone's 1080×1920 is kept at 360×640, as 1920×1080 is at 640×360; by its
/// width alone it was kept whole, 82 samples 510 MB).
#[must_use]
pub fn sample_factor(w: usize, h: usize) -> usize {
    (w.max(h) / SAMPLE_WIDTH).max(1)
}

/// The median's factor for a `w`-wide frame sampled at `f`: a multiple of `f` that brings it to
/// about [`WIDTH`].
fn factor(w: usize, f: usize) -> usize {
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
        crate::core::harmonise::rgb8_stats(&self.rgb, self.sw, self.sh)
    }

    /// The median of `reduced` frames (each from [`reduce`] with `f` of a `w`×`h` frame, at most
    /// [`SAMPLES`] of them, evenly spread), reduced further to about [`WIDTH`]; `None` without
    /// frames.
    #[must_use]
    pub fn new(reduced: &[Vec<u8>], w: usize, h: usize, f: usize) -> Option<Backdrop> {
        Backdrop::leaving_out(reduced, w, h, f, |_, _, _| None)
    }

    /// [`Backdrop::new`], leaving out of the median the pixels `people` says a person covers in
    /// each sample it takes (sample-sized, `true` on the person; `None`: nothing left out), grown
    /// by [`PEOPLE_MARGIN`]. A person who stays in one place is then not taken for the
    /// background where the other samples see behind them; where fewer than
    /// [`MIN_SEEN_BEHIND`] of the samples do, every sample counts, as in the plain median.
    #[must_use]
    pub fn leaving_out(reduced: &[Vec<u8>], w: usize, h: usize, f: usize, people: impl Fn(&[u8], usize, usize) -> Option<Vec<bool>> + Sync) -> Option<Backdrop> {
        let (rw, rh) = (w.div_ceil(f), h.div_ceil(f));
        let picked: Vec<&[u8]> = picked(reduced.len()).map(|k| reduced[k].as_slice()).filter(|r| r.len() == rw * rh * 3).collect();
        if picked.is_empty() {
            return None;
        }
        let left_out = people_left_out(&picked, rw, rh, people);
        Backdrop::of_samples(&picked, &left_out, w, h, f)
    }

    /// The median of the samples `picked` (each a `w`×`h` frame reduced by `f`, as [`reduce`]
    /// gives) with the pixels `left_out` marks in each left out (the people, as
    /// [`people_left_out`] gives), and what derives from it. `None` without samples, or with one
    /// of the wrong size.
    #[must_use]
    pub fn of_samples(picked: &[&[u8]], left_out: &[Option<Vec<bool>>], w: usize, h: usize, f: usize) -> Option<Backdrop> {
        let (rw, rh) = (w.div_ceil(f), h.div_ceil(f));
        if picked.is_empty() || picked.len() != left_out.len() || picked.iter().any(|v| v.len() != rw * rh * 3) || left_out.iter().flatten().any(|m| m.len() != rw * rh) {
            return None;
        }
        let (fine_rgb, scene) = if left_out.iter().any(Option::is_some) { median_outside(picked, left_out, rw, rh) } else { (segment::median_background(picked, rw, rh), vec![false; rw * rh]) };
        let settled = settled(picked, left_out, &fine_rgb, rw, rh);
        Some(Backdrop::of_parts(fine_rgb, settled, scene, w, h, f))
    }

    /// The background of a `w`×`h` frame from a median made elsewhere at the samples' size (1/`f`
    /// of the frame, RGB8) and where it is settled ([`settled`]): a moving camera's background for
    /// one frame, the scene's mosaic seen from it ([`super::moving_backdrop::Mosaic`]). `None`
    /// when either is not that size.
    #[must_use]
    pub fn of_median(fine_rgb: Vec<u8>, settled: Vec<bool>, w: usize, h: usize, f: usize) -> Option<Backdrop> {
        let (rw, rh) = (w.div_ceil(f), h.div_ceil(f));
        (f > 0 && fine_rgb.len() == rw * rh * 3 && settled.len() == rw * rh).then(|| Backdrop::of_parts(fine_rgb, settled, vec![false; rw * rh], w, h, f))
    }

    /// The median reduced to about [`WIDTH`], its texture and steady pixels.
    fn of_parts(fine_rgb: Vec<u8>, settled: Vec<bool>, scene: Vec<bool>, w: usize, h: usize, f: usize) -> Backdrop {
        let (rw, rh) = (w.div_ceil(f), h.div_ceil(f));
        let k = factor(w, f) / f;
        let (f, sw, sh) = (f * k, rw.div_ceil(k), rh.div_ceil(k));
        let rgb = reduce(&fine_rgb, rw, rh, k);
        let fine = (f / k, rw, fine_rgb);
        let grey: Vec<u8> = rgb.chunks_exact(3).map(|p| ((u16::from(p[0]) + 2 * u16::from(p[1]) + u16::from(p[2])) / 4) as u8).collect();
        let textured: Vec<bool> = (0..sw * sh).map(|i| {
            let (x, y) = (i % sw, i / sw);
            (x + 1 < sw && grey[i].abs_diff(grey[i + 1]) > EDGE) || (y + 1 < sh && grey[i].abs_diff(grey[i + sw]) > EDGE)
        }).collect();
        let steady = steady(&textured, &settled, sw, sh, rw, k);
        Backdrop { f, sw, sh, rgb, textured, fine, settled, scene, steady }
    }

    /// What of `frame` differs from the background by more than `threshold`, as a reduced mask
    /// (1/`f` of the frame's size, row-major, opened 3×3), with the reduction factor and reduced
    /// width; `None` when more than [`STILL_SHARE`] of the background's textured pixels differ
    /// (the camera moved, or the light changed) or the frame is not the clip's size.
    #[must_use]
    pub fn moving(&self, frame: &[u8], w: usize, h: usize, threshold: u8) -> Option<(Vec<u8>, usize, usize)> {
        if w.div_ceil(self.f) != self.sw || h.div_ceil(self.f) != self.sh {
            return None;
        }
        let diff = segment::difference_mask(&reduce(frame, w, h, self.f), &self.rgb, threshold);
        if self.differing(&diff) > STILL_SHARE {
            return None;
        }
        Some((segment::open(&diff, self.sw, self.sh), self.f, self.sw))
    }

    /// The share of the background's textured pixels (of all of them where it has fewer than
    /// [`FEW_TEXTURED`] of its pixels textured) that `diff` (reduced grid) marks.
    fn differing(&self, diff: &[u8]) -> f64 {
        let mut textured = self.textured.iter().filter(|&&t| t).count();
        let mut moved = self.textured.iter().zip(diff).filter(|(&t, &d)| t && d != 0).count();
        if (textured as f64) < FEW_TEXTURED * diff.len() as f64 {
            (textured, moved) = (diff.len(), diff.iter().filter(|&&d| d != 0).count());
        }
        moved as f64 / textured.max(1) as f64
    }

    /// Whether the background explains `sample` (a frame reduced by the samples' factor, as the
    /// median was taken over): at most [`STILL_SHARE`] of its textured pixels differ by more
    /// than `threshold`, as [`Backdrop::moving`] asks of a frame. `false` for a sample of another
    /// size.
    #[must_use]
    pub fn explains(&self, sample: &[u8], threshold: u8) -> bool {
        let (fk, rw, _) = (self.fine.0, self.fine.1, &self.fine.2);
        let rh = self.fine.2.len() / 3 / rw.max(1);
        if sample.len() != self.fine.2.len() || fk == 0 {
            return false;
        }
        let k = self.f / fk;
        let diff = segment::difference_mask(&reduce(sample, rw, rh, k), &self.rgb, threshold);
        diff.len() == self.rgb.len() / 3 && self.differing(&diff) <= STILL_SHARE
    }

    /// The reduced pixels outside `cells` (`[x0, y0, x1, y1]`, reduced pixels) that `only`
    /// keeps (all, with `None`), and how many of them `diff` marks.
    fn surroundings(&self, diff: &[u8], cells: [usize; 4], only: Option<&[bool]>) -> (usize, usize) {
        let [x0, y0, x1, y1] = cells;
        let (mut around, mut moved) = (0usize, 0usize);
        for y in 0..self.sh {
            for x in 0..self.sw {
                let i = y * self.sw + x;
                if !(x >= x0 && x < x1 && y >= y0 && y < y1) && only.is_none_or(|o| o[i]) {
                    around += 1;
                    moved += usize::from(diff[i] != 0);
                }
            }
        }
        (around, moved)
    }

    /// Whether the surroundings of `cells` (reduced pixels) in a frame that differs from the
    /// median where `diff` marks say the camera held still: at most [`MOVED_SHARE`] of them
    /// differ. Judged on the steady pixels ([`steady`]: foliage or water that moves through the
    /// clip is not, and a hedge in the wind says nothing of the camera); where fewer than
    /// [`MIN_AROUND`] of them surround the region, on the textured ones; where fewer than that
    /// are textured, on all.
    fn still_around(&self, diff: &[u8], cells: [usize; 4]) -> bool {
        let (mut around, mut moved) = self.surroundings(diff, cells, Some(&self.steady));
        if around < MIN_AROUND {
            (around, moved) = self.surroundings(diff, cells, Some(&self.textured));
        }
        if around < MIN_AROUND {
            (around, moved) = self.surroundings(diff, cells, None);
        }
        around >= MIN_AROUND && moved as f64 <= MOVED_SHARE * around as f64
    }

    /// Whether the camera held still around `region` (x, y, w, h) in this frame: its
    /// surroundings differ from the median by more than `threshold` in at most [`MOVED_SHARE`]
    /// of their steady pixels ([`Backdrop::still_around`]).
    pub fn holds_still(&self, frame: &[u8], w: usize, h: usize, region: [usize; 4], threshold: u8) -> bool {
        let f = self.f;
        if w.div_ceil(f) != self.sw || h.div_ceil(f) != self.sh {
            return false;
        }
        let diff = segment::difference_mask(&reduce(frame, w, h, f), &self.rgb, threshold);
        let [rx, ry, rw, rh] = region;
        let cells = [rx / f, ry / f, (rx + rw).div_ceil(f).min(self.sw), (ry + rh).div_ceil(f).min(self.sh)];
        self.still_around(&diff, cells)
    }

    /// The background behind `region` (x, y, w, h) of this frame: the median at its sample size,
    /// region-sized RGB8 (nearest sample), where the camera held still ([`Backdrop::holds_still`]);
    /// `None` where it may have moved.
    #[must_use]
    pub fn behind(&self, frame: &[u8], w: usize, h: usize, region: [usize; 4], threshold: u8) -> Option<Vec<u8>> {
        if !self.holds_still(frame, w, h, region, threshold) {
            return None;
        }
        let [rx, ry, rw, rh] = region;
        let (ff, fw, med) = (self.fine.0, self.fine.1, &self.fine.2);
        let mut out = Vec::with_capacity(rw * rh * 3);
        for y in ry..ry + rh {
            for x in rx..rx + rw {
                let j = ((y / ff) * fw + x / ff) * 3;
                out.extend_from_slice(med.get(j..j + 3)?);
            }
        }
        Some(out)
    }

    /// Whether the median is settled behind each pixel of `region` (x, y, w, h; region-sized,
    /// nearest sample): most of the samples it was taken over agree with it there ([`settled`]).
    #[must_use]
    pub fn settled_in(&self, region: [usize; 4]) -> Vec<bool> {
        let [rx, ry, rw, rh] = region;
        let (ff, fw) = (self.fine.0, self.fine.1);
        let fh = self.settled.len() / fw.max(1);
        (0..rw * rh)
            .map(|i| {
                let (x, y) = ((rx + i % rw) / ff, (ry + i / rw) / ff);
                x < fw && y < fh && self.settled[y * fw + x]
            })
            .collect()
    }

    /// The pixels of `p`'s region (region-sized, row-major) that match the median at its sample
    /// size within half of `threshold` on every channel: among those the model gives to the
    /// figure (probability ≥ ½), a wedge of floor between an arm and the body, or between the
    /// legs, that the model's smooth matte fills; among the rest, floor that GrabCut's colour
    /// model alone would take for clothes of its colour. `None` where the camera may have moved
    /// (as for [`Backdrop::missed`]: [`Backdrop::holds_still`]), and where more than [`MATCH_SHARE`] of the model's figure
    /// matches: the median then holds the person (one who stays put), not the floor.
    #[must_use]
    pub fn matching(&self, frame: &[u8], w: usize, h: usize, p: &PersonProb, threshold: u8) -> Option<Vec<bool>> {
        if !self.holds_still(frame, w, h, p.region, threshold) {
            return None;
        }
        let [rx, ry, rw, rh] = p.region;
        let (ff, fw, med) = (&self.fine.0, self.fine.1, &self.fine.2);
        let ff = *ff;
        let sample = if ff == 1 { frame.to_vec() } else { reduce(frame, w, h, ff) };
        let tolerance = i32::from(threshold / 2);
        let (mut matched, mut figure) = (0usize, 0usize);
        // Each pixel's cell of the median's grid, by column and by row (no division per pixel).
        let cols: Vec<usize> = (rx..rx + rw).map(|x| x / ff).collect();
        let mut out: Vec<bool> = Vec::with_capacity(rw * rh);
        for (y, prob) in (ry..ry + rh).zip(p.prob.chunks_exact(rw.max(1))) {
            let row = (y / ff) * fw;
            out.extend(cols.iter().zip(prob).map(|(&cx, &v)| {
                let j = (row + cx) * 3;
                let on = v >= 128;
                figure += usize::from(on);
                let m = j + 2 < med.len() && (0..3).all(|c| (i32::from(sample[j + c]) - i32::from(med[j + c])).abs() <= tolerance);
                matched += usize::from(m && on);
                m
            }));
        }
        if matched == 0 {
            return None;
        }
        if matched as f64 > MATCH_SHARE * figure as f64 {
            // The median holds the person here and there; where it was taken over samples that
            // see behind them and is settled, it is the scene, and what matches it there is the
            // scene too (tuning Pose2Sim gym camera 1: the sheet over a skeleton model behind the
            // man's head, which the pose model takes for his head).
            let body = Body::from_landmarks(p.landmarks.as_deref()?)?;
            let fh = self.scene.len() / fw.max(1);
            // The body's reach per cell of the median's grid (at its centre), not per pixel: a
            // phone-sized figure's region holds half a million pixels.
            let (cx0, cy0, cw) = (rx / ff, ry / ff, (rx + rw).div_ceil(ff) - rx / ff);
            let ch = (ry + rh).div_ceil(ff) - cy0;
            let half = ff as f32 / 2.0;
            let on_body: Vec<bool> = (0..cw * ch).map(|c| body.contains(((cx0 + c % cw) * ff) as f32 + half, ((cy0 + c / cw) * ff) as f32 + half)).collect();
            let scene = |x: usize, y: usize| x < fw && y < fh && self.scene[y * fw + x] && self.settled[y * fw + x] && !on_body[(y - cy0) * cw + x - cx0];
            let out: Vec<bool> = (ry..ry + rh).zip(out.chunks_exact(rw.max(1))).flat_map(|(y, row)| {
                let y = y / ff;
                cols.iter().zip(row).map(move |(&x, &m)| m && scene(x, y))
            }).collect();
            return out.contains(&true).then(|| solid(&out, rw, rh, SOLID_RADIUS * ff));
        }
        Some(solid(&out, rw, rh, SOLID_RADIUS * ff))
    }

    /// The share of `p`'s figure (probability ≥ ½) that matches the scene behind it: the median
    /// at its sample size within half of `threshold` on every channel, where it is settled and
    /// was taken over samples that see behind the people ([`median_outside`]). `None` where the
    /// camera may have moved ([`Backdrop::holds_still`]) or the figure is empty.
    #[must_use]
    pub fn scene_share(&self, frame: &[u8], w: usize, h: usize, p: &PersonProb, threshold: u8) -> Option<f64> {
        if !self.holds_still(frame, w, h, p.region, threshold) {
            return None;
        }
        let [rx, ry, rw, rh] = p.region;
        let (ff, fw, med) = (self.fine.0, self.fine.1, &self.fine.2);
        let fh = self.scene.len() / fw.max(1);
        let sample = if ff == 1 { frame.to_vec() } else { reduce(frame, w, h, ff) };
        let tolerance = i32::from(threshold / 2);
        let (mut matched, mut figure) = (0usize, 0usize);
        let cols: Vec<usize> = (rx..rx + rw).map(|x| x / ff).collect();
        for (y, prob) in (ry..ry + rh).zip(p.prob.chunks_exact(rw.max(1))) {
            let y = y / ff;
            for (&x, _) in cols.iter().zip(prob).filter(|(_, v)| **v >= 128) {
                figure += 1;
                let c = y * fw + x;
                if x < fw && y < fh && self.scene[c] && self.settled[c] && (0..3).all(|k| (i32::from(sample[c * 3 + k]) - i32::from(med[c * 3 + k])).abs() <= tolerance) {
                    matched += 1;
                }
            }
        }
        (figure > 0).then(|| matched as f64 / figure as f64)
    }

    /// What the background says of `p`'s region (region-sized, row-major) where the frame
    /// differs from it by more than `threshold`, in a connected part of that difference which
    /// holds the model's figure (probability ≥ ½), inside the body's landmarks: the pixels the
    /// model gave less than ½ (the parts it missed) and, when `confirm`, those it gave ½ or more
    /// (two cues agree: the figure). `None` when the frame's surroundings say the camera moved
    /// (or the region is the frame), without the pose model's landmarks, or when neither is found.
    #[must_use]
    pub fn missed(&self, frame: &[u8], w: usize, h: usize, p: &PersonProb, threshold: u8, confirm: bool) -> Option<Differs> {
        // The body's extent: its landmarks' box, or without them (the selfie model's figure or
        // what moves stood in) the box of that figure.
        let body = match p.landmarks.as_deref() {
            Some(l) => body_box(l)?,
            None => figure_box(p)?,
        };
        let f = self.f;
        if w.div_ceil(f) != self.sw || h.div_ceil(f) != self.sh {
            return None;
        }
        let small = reduce(frame, w, h, f);
        let diff = segment::difference_mask(&small, &self.rgb, threshold);
        let [rx, ry, rw, rh] = p.region;
        // The region in reduced pixels, rounded outwards.
        let (x0, y0, x1, y1) = (rx / f, ry / f, (rx + rw).div_ceil(f).min(self.sw), (ry + rh).div_ceil(f).min(self.sh));
        if !self.still_around(&diff, [x0, y0, x1, y1]) {
            return None;
        }
        // The grid the figure is judged on: the median's, or, for a figure under [`FINE_BELOW`]
        // of its cells tall, the samples' finer one (the opening below takes strokes narrower
        // than 3 cells: at 160 px, a small figure's legs).
        let rows_on = (0..rh).filter(|&y| p.prob[y * rw..(y + 1) * rw].iter().any(|&v| v >= 128)).count();
        let (f, [x0, y0, x1, y1], mut local) = if rows_on < FINE_BELOW * f && self.fine.0 < f {
            let (ff, fw, fine) = (self.fine.0, self.fine.1, &self.fine.2);
            let fh = fine.len() / 3 / fw;
            let cells = [rx / ff, ry / ff, (rx + rw).div_ceil(ff).min(fw), (ry + rh).div_ceil(ff).min(fh)];
            let area = [cells[0] * ff, cells[1] * ff, (cells[2] * ff).min(w) - cells[0] * ff, (cells[3] * ff).min(h) - cells[1] * ff];
            let behind: Vec<u8> = (cells[1]..cells[3]).flat_map(|y| fine[(y * fw + cells[0]) * 3..(y * fw + cells[2]) * 3].iter().copied()).collect();
            (ff, cells, segment::difference_mask(&shrink_region(frame, w, area, ff), &behind, threshold))
        } else {
            (f, [x0, y0, x1, y1], (y0..y1).flat_map(|y| diff[y * self.sw + x0..y * self.sw + x1].iter().copied()).collect())
        };
        let inside = |x: usize, y: usize| x >= x0 && x < x1 && y >= y0 && y < y1;
        // The model's figure in the region, on that grid.
        let (bw, bh) = (x1 - x0, y1 - y0);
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
        // Opened (3×3, reduced pixels): thin strokes such as a burned-in counter's digits, or the
        // one-pixel seams a slight sway leaves along edges, are not parts of a figure.
        let local = segment::open(&local, bw, bh);
        let (labels, comps) = segment::components(&local, bw, bh);
        let mut holds = vec![false; comps.len() + 1];
        for (i, &l) in labels.iter().enumerate() {
            if l != 0 && figure[i] {
                holds[l as usize] = true;
            }
        }
        // Confirmed only inside the difference (eroded by a cell): a cell on the figure's rim
        // differs while part of it is floor, and what is confirmed GrabCut cannot take back.
        let core = segment::erode(&local, bw, bh);
        let (mut missed, mut confirmed) = (vec![false; rw * rh], vec![false; rw * rh]);
        let mut any = false;
        for y in 0..rh {
            for x in 0..rw {
                let (sx, sy) = ((rx + x) / f, (ry + y) / f);
                if !inside(sx, sy) {
                    continue;
                }
                let l = labels[(sy - y0) * bw + sx - x0] as usize;
                let (fx, fy) = ((rx + x) as f64, (ry + y) as f64);
                let in_body = fx >= body[0] && fx <= body[2] && fy >= body[1] && fy <= body[3];
                if l != 0 && holds[l] && in_body {
                    let i = y * rw + x;
                    if p.prob[i] < 128 {
                        missed[i] = true;
                        any = true;
                    } else if confirm && core[(sy - y0) * bw + sx - x0] != 0 {
                        confirmed[i] = true;
                        any = true;
                    }
                }
            }
        }
        any.then_some(Differs { missed, confirmed })
    }
}

/// What differs from the background in a person's region ([`Backdrop::missed`]), region-sized.
#[derive(Debug, Clone, PartialEq)]
pub struct Differs {
    /// The parts the model missed: probable foreground for GrabCut.
    pub missed: Vec<bool>,
    /// The parts the model found that also differ: foreground.
    pub confirmed: Vec<bool>,
}

/// The box of `p`'s pixels of probability ½ or more, grown as [`body_box`] grows the
/// landmarks'; `None` without any.
fn figure_box(p: &PersonProb) -> Option<[f64; 4]> {
    let [rx, ry, rw, _] = p.region;
    let on: Vec<[f32; 3]> = p.prob.iter().enumerate().filter(|(_, v)| **v >= 128).map(|(i, _)| [(rx + i % rw) as f32, (ry + i / rw) as f32, 1.0]).collect();
    let (mut b0, mut b1) = ([f32::MAX; 2], [f32::MIN; 2]);
    for q in &on {
        (b0, b1) = ([b0[0].min(q[0]), b0[1].min(q[1])], [b1[0].max(q[0]), b1[1].max(q[1])]);
    }
    (!on.is_empty()).then(|| body_box(&[[b0[0], b0[1], 1.0], [b1[0], b1[1], 1.0]])).flatten()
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

/// Which of `n` samples kept the median is taken over: every `n / SAMPLES`-th (all, with up to
/// twice [`SAMPLES`]).
pub fn picked(n: usize) -> impl Iterator<Item = usize> {
    (0..n).step_by((n / SAMPLES).max(1))
}

/// Per sample (`rw`×`rh` RGB8), what `people` says a person covers in it, where that is
/// believable (at most [`MAX_PEOPLE_SHARE`] of it), grown by [`PEOPLE_MARGIN`] (more on a wide
/// grid): what [`Backdrop::leaving_out`] leaves out of each.
pub fn people_left_out(picked: &[&[u8]], rw: usize, rh: usize, people: impl Fn(&[u8], usize, usize) -> Option<Vec<bool>> + Sync) -> Vec<Option<Vec<bool>>> {
    let margin = PEOPLE_MARGIN.max(rw / 160);
    picked.par_iter().map(|p| people(p, rw, rh).filter(|m| m.len() == rw * rh && believable(m)).map(|m| grow(&m, rw, rh, margin))).collect()
}

/// Per pixel, the median of the samples (RGB8, `w`×`h`) that do not leave it out, or of all of
/// them where fewer than [`MIN_SEEN_BEHIND`] of them (and under 3) remain; and per pixel whether
/// enough remained (the median is the scene there).
fn median_outside(samples: &[&[u8]], left_out: &[Option<Vec<bool>>], w: usize, h: usize) -> (Vec<u8>, Vec<bool>) {
    let n = samples.len();
    let least = ((MIN_SEEN_BEHIND * n as f64).ceil() as usize).max(3).min(n);
    let mut out = vec![0u8; w * h * 3];
    let mut scene = vec![false; w * h];
    out.par_chunks_mut(w * 3).zip(scene.par_chunks_mut(w)).enumerate().for_each(|(y, (row, scene))| {
        let (mut v, mut seen): (Vec<u8>, Vec<usize>) = (Vec::with_capacity(n), Vec::with_capacity(n));
        for x in 0..w {
            let i = y * w + x;
            seen.clear();
            seen.extend((0..n).filter(|&k| left_out[k].as_ref().is_none_or(|m| !m[i])));
            scene[x] = seen.len() >= least;
            if seen.len() < least {
                seen.clear();
                seen.extend(0..n);
            }
            for c in 0..3 {
                v.clear();
                v.extend(seen.iter().map(|&k| samples[k][i * 3 + c]));
                let mid = v.len() / 2;
                row[x * 3 + c] = *v.select_nth_unstable(mid).1;
            }
        }
    });
    (out, scene)
}

/// Most a sample may differ from the median on any channel (8-bit codes) and still agree with
/// it ([`settled`]).
pub const AGREE: u8 = 14;
/// Share of the samples that must agree with the median for it to be settled.
pub const SETTLED_SHARE: f64 = 0.75;

/// Per pixel (`w`×`h`), whether at least [`SETTLED_SHARE`] of the samples the median was taken
/// over there (those that see behind the people left out, as [`median_outside`] takes them)
/// agree with it within [`AGREE`]: what the median shows there is the scene. Where a person stood
/// for much of the clip the median may show them, and the samples that show the floor disagree.
fn settled(samples: &[&[u8]], left_out: &[Option<Vec<bool>>], median: &[u8], w: usize, h: usize) -> Vec<bool> {
    let n = samples.len();
    let least = ((MIN_SEEN_BEHIND * n as f64).ceil() as usize).max(3).min(n);
    let mut out = vec![false; w * h];
    out.par_chunks_mut(w).enumerate().for_each(|(y, row)| {
        for (x, cell) in row.iter_mut().enumerate() {
            let i = y * w + x;
            let m = &median[i * 3..i * 3 + 3];
            let agrees = |k: usize| samples[k][i * 3..i * 3 + 3].iter().zip(m).all(|(a, b)| a.abs_diff(*b) <= AGREE);
            let (mut seen, mut agree) = (0usize, 0usize);
            for k in (0..n).filter(|&k| left_out[k].as_ref().is_none_or(|l| !l[i])) {
                seen += 1;
                agree += usize::from(agrees(k));
            }
            if seen < least {
                (seen, agree) = (n, (0..n).filter(|&k| agrees(k)).count());
            }
            *cell = seen > 0 && agree as f64 >= SETTLED_SHARE * seen as f64;
        }
    });
    out
}

/// Per reduced pixel (`sw`×`sh`, each `k`×`k` pixels of the `rw`-wide grid `settled` was taken
/// on), whether it is textured and the median is settled behind most of it: an edge of the scene
/// that holds through the clip, unlike a hedge or a crowd that moves (on tuning clip UCF101 g24, a
/// garden: 0.08–0.16 of the textured surroundings differed in half of its frames, the foliage,
/// and under 0.01 of the steady ones).
fn steady(textured: &[bool], settled: &[bool], sw: usize, sh: usize, rw: usize, k: usize) -> Vec<bool> {
    let rh = settled.len() / rw.max(1);
    (0..sw * sh)
        .map(|i| {
            let (x, y) = (i % sw, i / sw);
            let (mut cells, mut set) = (0usize, 0usize);
            for fy in y * k..((y + 1) * k).min(rh) {
                for fx in x * k..((x + 1) * k).min(rw) {
                    cells += 1;
                    set += usize::from(settled[fy * rw + fx]);
                }
            }
            textured[i] && 2 * set > cells
        })
        .collect()
}

/// Whether `people` (a sample's) covers at most [`MAX_PEOPLE_SHARE`] of it.
fn believable(people: &[bool]) -> bool {
    people.iter().filter(|&&on| on).count() as f64 <= MAX_PEOPLE_SHARE * people.len() as f64
}

/// `m` (`w`×`h`) grown by a square of half side `r` ([`segment::dilate`]).
fn grow(m: &[bool], w: usize, h: usize, r: usize) -> Vec<bool> {
    let bytes: Vec<u8> = m.iter().map(|&on| if on { 255 } else { 0 }).collect();
    segment::dilate(&bytes, w, h, r).into_iter().map(|v| v != 0).collect()
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_median_explains_a_still_cameras_samples_and_not_a_panned_ones() {
        // Random 4×4 blocks, 160×120: nine still samples, and the same scene 12 px to the side.
        let (w, h) = (160usize, 120usize);
        let block = |x: usize, y: usize| ((((x / 4) * 7919 + (y / 4) * 104_729) * 2_654_435_761) >> 7) as u8;
        let scene = |dx: usize| -> Vec<u8> { (0..w * h).flat_map(|i| [block(i % w + dx, i / w); 3]).collect() };
        let samples: Vec<Vec<u8>> = (0..9).map(|_| scene(0)).collect();
        let b = Backdrop::new(&samples, w, h, 1).unwrap();
        assert!(b.explains(&scene(0), 28));
        assert!(!b.explains(&scene(12), 28), "a panned view is not explained");
        assert!(!b.explains(&scene(0)[..300], 28), "a sample of another size is not");
    }

    #[test]
    fn a_figure_crossing_the_little_texture_of_a_blurred_backdrop_leaves_the_camera_still() {
        // A flat 160×120 backdrop whose only texture is a dark line 40 px long: a figure over
        // 16 px of it (over a third of the textured pixels) is no camera motion, and is what
        // moves; a change of light everywhere is.
        let (w, h) = (160usize, 120usize);
        let plate: Vec<u8> = (0..w * h).flat_map(|i| [if (60..62).contains(&(i / w)) && (60..100).contains(&(i % w)) { 80 } else { 120 }; 3]).collect();
        let b = Backdrop::new(&[plate.clone(), plate.clone(), plate.clone()], w, h, 1).unwrap();
        let textured = b.textured.iter().filter(|&&t| t).count();
        assert!(textured > 0 && (textured as f64) < FEW_TEXTURED * (w * h) as f64, "{textured} textured pixels");
        let mut frame = plate.clone();
        for y in 45..75 {
            for x in 70..86 {
                frame[(y * w + x) * 3..(y * w + x) * 3 + 3].copy_from_slice(&[220, 40, 200]);
            }
        }
        let (moving, f, sw) = b.moving(&frame, w, h, 28).expect("the camera holds still");
        assert_eq!((f, sw), (1, w));
        assert!(moving[60 * w + 78] != 0 && moving[20 * w + 20] == 0, "the figure moves, the backdrop does not");
        let brighter: Vec<u8> = plate.iter().map(|v| v + 60).collect();
        assert!(b.moving(&brighter, w, h, 28).is_none(), "a change of light everywhere is no still camera");
    }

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

    #[test]
    fn a_person_who_stays_put_is_left_out_of_the_median_where_other_samples_see_behind_them() {
        // A 160×120 floor (grey, a blue stripe at rows 60–63) and a red person over x 40..60 in
        // 7 of 10 samples, over x 100..120 in the other 3: the plain median is the person at
        // x 40..60; left out where `people` says he is, it is the floor there. Where he covers a
        // pixel in every sample (x 0..10, a post he leans on), the median keeps them all.
        let (w, h) = (160, 120);
        let floor: Vec<u8> = (0..w * h).flat_map(|i| if (60..64).contains(&(i / w)) { [40u8, 60, 200] } else { [120, 120, 120] }).collect();
        let at = |k: usize| if k < 7 { 40..60 } else { 100..120 };
        let samples: Vec<Vec<u8>> = (0..10)
            .map(|k| {
                let mut f = floor.clone();
                for y in 20..100 {
                    for x in at(k).chain(0..10) {
                        f[(y * w + x) * 3..(y * w + x) * 3 + 3].copy_from_slice(&[220, 30, 30]);
                    }
                }
                f
            })
            .collect();
        let rgb_at = |b: &Backdrop, x: usize, y: usize| b.fine.2[(y * w + x) * 3..(y * w + x) * 3 + 3].to_vec();
        let plain = Backdrop::new(&samples, w, h, 1).unwrap();
        assert_eq!(rgb_at(&plain, 50, 40), [220, 30, 30], "the plain median holds the person");
        let seen = std::sync::atomic::AtomicUsize::new(0);
        let b = Backdrop::leaving_out(&samples, w, h, 1, |s, sw, sh| {
            seen.fetch_add(1, std::sync::atomic::Ordering::Relaxed);
            assert_eq!((sw, sh), (w, h));
            Some((0..sw * sh).map(|i| s[i * 3] == 220).collect())
        })
        .unwrap();
        assert_eq!(seen.into_inner(), 10);
        assert_eq!(rgb_at(&b, 50, 40), [120, 120, 120]);
        assert_eq!(rgb_at(&b, 50, 61), [40, 60, 200], "the stripe behind him comes back");
        assert_eq!(rgb_at(&b, 110, 40), [120, 120, 120], "where he was three times");
        assert_eq!(rgb_at(&b, 5, 40), [220, 30, 30], "no sample sees behind the post: all count");
        assert_eq!(rgb_at(&b, 150, 40), [120, 120, 120]);
        // A `people` that sees nobody (or fails) is the plain median.
        let none = Backdrop::leaving_out(&samples, w, h, 1, |_, _, _| None).unwrap();
        assert_eq!(none.fine.2, plain.fine.2);
        // A `people` that takes most of the scene for a person (the person and all above the
        // stripe: 0.6 of every sample) is not believed: the plain median again, person and all.
        let scene = Backdrop::leaving_out(&samples, w, h, 1, |s, sw, sh| Some((0..sw * sh).map(|i| i / sw < 60 || s[i * 3] == 220).collect())).unwrap();
        assert_eq!(scene.fine.2, plain.fine.2);
        assert!(!believable(&(0..w * h).map(|i| i / w < 61).collect::<Vec<_>>()) && believable(&(0..w * h).map(|i| i / w < 60).collect::<Vec<_>>()));
    }

    #[test]
    fn the_median_is_settled_where_most_samples_agree_with_it() {
        // A 40×10 grey floor with 10 samples: a red person over x 10..20 in 7 of them and over
        // x 25..30 in 2; noise of ±AGREE on x 30..40 in every other sample.
        let (w, h) = (40usize, 10usize);
        let samples: Vec<Vec<u8>> = (0..10)
            .map(|k| {
                (0..w * h)
                    .flat_map(|i| {
                        let x = i % w;
                        if ((10..20).contains(&x) && k < 7) || ((25..30).contains(&x) && k >= 8) {
                            [220, 30, 30]
                        } else if x >= 30 && k % 2 == 0 {
                            [120 + AGREE, 120 - AGREE, 120]
                        } else {
                            [120, 120, 120]
                        }
                    })
                    .collect()
            })
            .collect();
        let plain = Backdrop::new(&samples, w, h, 1).unwrap();
        let row = |b: &Backdrop| b.settled_in([0, 5, w, 1]);
        let s = row(&plain);
        assert!(s[..10].iter().all(|&v| v), "the floor nobody crossed");
        assert!(s[10..20].iter().all(|&v| !v), "the median holds the person, and 3 of 10 samples say otherwise");
        assert!(s[25..30].iter().all(|&v| v), "someone passing in 2 of 10 samples");
        assert!(s[30..].iter().all(|&v| v), "noise within AGREE");
        // Where the person is left out, the samples that see behind them agree: settled.
        let b = Backdrop::leaving_out(&samples, w, h, 1, |s, sw, sh| Some((0..sw * sh).map(|i| s[i * 3] == 220).collect())).unwrap();
        assert!(row(&b).iter().all(|&v| v));
        // Beyond the samples nothing is settled.
        assert_eq!(plain.settled_in([38, 8, 4, 3]), [true, true, false, false, true, true, false, false, false, false, false, false]);
    }

    #[test]
    fn the_median_is_taken_per_pixel_before_it_is_reduced() {
        // A 640×480 grey floor over which a 2 px wide dark leg steps 1 px a sample: it covers
        // each pixel in at most 2 of 5 samples, yet touches the 4 px block at x 300 in 4 of them.
        let (w, h) = (640, 480);
        let samples: Vec<Vec<u8>> = (0..5)
            .map(|k| {
                let mut f = vec![120u8; w * h * 3];
                for y in 0..h {
                    for x in 300 + k..302 + k {
                        f[(y * w + x) * 3..(y * w + x) * 3 + 3].copy_from_slice(&[20, 20, 20]);
                    }
                }
                f
            })
            .collect();
        assert_eq!((sample_factor(w, h), factor(w, sample_factor(w, h))), (1, 4));
        let b = Backdrop::new(&samples, w, h, sample_factor(w, h)).unwrap();
        assert_eq!((b.f, b.sw, b.sh), (4, 160, 120));
        // Blocks 75 and 76 (x 300..308) are the ones the leg touched: each stays floor.
        for x in 74..79 {
            assert_eq!(&b.rgb[(60 * 160 + x) * 3..(60 * 160 + x) * 3 + 3], &[120, 120, 120], "block {x}");
        }
        // Box-averaged first, block 75 is half dark in 3 of 5 samples: its median is no longer
        // the floor.
        let first: Vec<Vec<u8>> = samples.iter().map(|f| reduce(f, w, h, 4)).collect();
        let coarse = Backdrop::new(&first, w, h, 4).unwrap();
        assert_ne!(&coarse.rgb[(60 * 160 + 75) * 3..(60 * 160 + 75) * 3 + 3], &[120, 120, 120]);
    }

    #[test]
    fn foliage_that_moves_through_the_clip_says_nothing_of_the_camera() {
        // A 64×48 scene: a checked wall on the left that holds through the clip, foliage on the
        // right that is different in every frame (grey noise), a red bar over the wall.
        let (w, h) = (64usize, 48usize);
        let scene = |k: usize| -> Vec<u8> {
            (0..w * h)
                .flat_map(|i| {
                    let (x, y) = (i % w, i / w);
                    let v = if x < 40 {
                        if (x / 4 + y / 4) % 2 == 0 { 90u8 } else { 170 }
                    } else {
                        ((x.wrapping_mul(73_856_093) ^ y.wrapping_mul(19_349_663) ^ (k + 1).wrapping_mul(83_492_791)) % 251) as u8
                    };
                    [v, v, v]
                })
                .collect()
        };
        let b = Backdrop::new(&(0..9).map(scene).collect::<Vec<_>>(), w, h, 1).unwrap();
        let mut frame = scene(20);
        for y in 8..38 {
            for x in 10..18 {
                frame[(y * w + x) * 3..(y * w + x) * 3 + 3].copy_from_slice(&[220, 30, 30]);
            }
        }
        let region = [6, 4, 16, 38];
        let cells = [6, 4, 22, 42];
        let diff = segment::difference_mask(&reduce(&frame, w, h, 1), &b.rgb, 28);
        // Judged on every textured pixel, the foliage says the camera moved ...
        let (around, moved) = b.surroundings(&diff, cells, Some(&b.textured));
        assert!(moved as f64 > MOVED_SHARE * around as f64, "foliage: {moved} of {around} textured pixels differ");
        // ... but it is not steady, the wall is, and the wall has not moved.
        let (steady, _) = b.surroundings(&diff, cells, Some(&b.steady));
        assert!(steady >= MIN_AROUND, "{steady} steady pixels around the bar");
        assert!((0..w * h).filter(|&i| i % w >= 40).all(|i| !b.steady[i]), "no foliage pixel is steady");
        assert!(b.behind(&frame, w, h, region, 28).is_some(), "the camera held still");
        // The camera moved: the frame is the scene shifted by a checker square.
        let shifted: Vec<u8> = (0..w * h).flat_map(|i| { let j = (i / w) * w + (i % w + 4) % w; [frame[j * 3], frame[j * 3 + 1], frame[j * 3 + 2]] }).collect();
        assert_eq!(b.behind(&shifted, w, h, region, 28), None);
    }

    #[test]
    fn behind_a_region_is_the_median_where_the_camera_holds_still() {
        // A checked 64×48 floor, a red bar over it in the frame; the region around the bar.
        let (w, h) = (64usize, 48usize);
        let floor: Vec<u8> = (0..w * h).flat_map(|i| if (i % w / 4 + i / w / 4) % 2 == 0 { [90u8, 90, 90] } else { [170, 170, 170] }).collect();
        let mut frame = floor.clone();
        for y in 8..38 {
            for x in 27..37 {
                frame[(y * w + x) * 3..(y * w + x) * 3 + 3].copy_from_slice(&[220, 30, 30]);
            }
        }
        let region = [20, 4, 24, 38];
        let b = Backdrop::new(&vec![floor.clone(); 5], w, h, 1).unwrap();
        let behind = b.behind(&frame, w, h, region, 28).expect("a still camera");
        assert_eq!(behind.len(), 24 * 38 * 3);
        for (i, px) in behind.chunks(3).enumerate() {
            let j = ((4 + i / 24) * w + 20 + i % 24) * 3;
            assert_eq!(px, &floor[j..j + 3], "region pixel {i}: the floor behind the bar");
        }
        // The camera moved: the frame is the floor shifted by a checker square.
        let moved: Vec<u8> = (0..w * h).flat_map(|i| { let j = (i / w) * w + (i % w + 4) % w; [floor[j * 3], floor[j * 3 + 1], floor[j * 3 + 2]] }).collect();
        assert_eq!(b.behind(&moved, w, h, region, 28), None);
    }

    #[test]
    fn a_solid_match_and_its_rim_count_specks_through_clothes_do_not() {
        // 20×20: the left 8 columns all match (floor), the rest in a checker (a pattern of the
        // floor's colours on the clothes).
        let (w, h) = (20usize, 20usize);
        let m: Vec<bool> = (0..w * h).map(|i| { let (x, y) = (i % w, i / w); x < 8 || (x + y) % 2 == 0 }).collect();
        let k = solid(&m, w, h, 2);
        assert!((0..h).all(|y| (0..8).all(|x| k[y * w + x])), "the solid floor, up to its rim");
        assert!((0..h).all(|y| (11..w).all(|x| !k[y * w + x])), "no speck away from it");
    }

    #[test]
    fn floor_the_model_gave_to_the_figure_matches_the_median_unless_the_median_holds_the_person() {
        // A checked 64×48 floor (textured, so the camera can be seen to hold still); the figure
        // a red 10×30 bar. The model's matte is 16 wide: 3 columns of floor on each side.
        let (w, h) = (64usize, 48usize);
        let floor: Vec<u8> = (0..w * h).flat_map(|i| if (i % w / 4 + i / w / 4) % 2 == 0 { [90u8, 90, 90] } else { [170, 170, 170] }).collect();
        let with_bar = |f: &mut Vec<u8>| {
            for y in 8..38 {
                for x in 27..37 {
                    f[(y * w + x) * 3..(y * w + x) * 3 + 3].copy_from_slice(&[220, 30, 30]);
                }
            }
        };
        let mut frame = floor.clone();
        with_bar(&mut frame);
        let region = [20, 4, 24, 38];
        let prob: Vec<u8> = (0..24 * 38).map(|i| { let (x, y) = (20 + i % 24, 4 + i / 24); if (26..38).contains(&x) && (8..38).contains(&y) { 255 } else { 0 } }).collect();
        let p = PersonProb { region, prob, landmarks: None, theirs: None };
        let b = Backdrop::new(&vec![floor.clone(); 5], w, h, 1).unwrap();
        let m = b.matching(&frame, w, h, &p, 28).expect("a still camera and a clean median");
        let at = |x: usize, y: usize| m[(y - 4) * 24 + x - 20];
        assert!(at(26, 20) && at(37, 30), "the floor on either side of the bar matches");
        assert!(at(22, 20), "and so does the floor the model left out");
        assert!(!at(30, 20) && !at(27, 8), "the bar does not");
        // The person stood there the whole clip: the median holds the bar, and says nothing.
        let b = Backdrop::new(&vec![frame.clone(); 5], w, h, 1).unwrap();
        assert_eq!(b.matching(&frame, w, h, &p, 28), None);
        // A plain floor, without texture to tell a still camera by: all of the surroundings say.
        let plain = vec![120u8; w * h * 3];
        let mut frame = plain.clone();
        with_bar(&mut frame);
        let b = Backdrop::new(&vec![plain; 5], w, h, 1).unwrap();
        let m = b.matching(&frame, w, h, &p, 28).expect("a plain floor that stays the same");
        assert!(m[(20 - 4) * 24 + 26 - 20] && !m[(20 - 4) * 24 + 30 - 20]);
    }

    #[test]
    fn where_the_median_holds_the_person_what_matches_the_scene_seen_behind_them_is_still_scene() {
        // A checked 64×48 floor with a white sheet at x 12..22, y 6..20 that never moves, and a red
        // 10×30 bar (the person) over x 27..37 in 8 of 10 samples, over x 46..56 in the other 2:
        // too few see behind him there, so the median holds him. The model's matte takes in the
        // sheet beside him.
        let (w, h) = (64usize, 48usize);
        let mut floor: Vec<u8> = (0..w * h).flat_map(|i| if (i % w / 4 + i / w / 4) % 2 == 0 { [90u8, 90, 90] } else { [170, 170, 170] }).collect();
        for y in 6..20 {
            for x in 12..22 {
                floor[(y * w + x) * 3..(y * w + x) * 3 + 3].copy_from_slice(&[240, 240, 235]);
            }
        }
        let with_bar = |f: &[u8], x0: usize| {
            let mut f = f.to_vec();
            for y in 8..38 {
                for x in x0..x0 + 10 {
                    f[(y * w + x) * 3..(y * w + x) * 3 + 3].copy_from_slice(&[220, 30, 30]);
                }
            }
            f
        };
        let samples: Vec<Vec<u8>> = (0..10).map(|k| with_bar(&floor, if k < 8 { 27 } else { 46 })).collect();
        let frame = with_bar(&floor, 27);
        let region = [8, 4, 34, 38];
        let prob: Vec<u8> = (0..34 * 38).map(|i| { let (x, y) = (8 + i % 34, 4 + i / 34); if ((26..38).contains(&x) && (8..38).contains(&y)) || ((12..22).contains(&x) && (6..20).contains(&y)) { 255 } else { 0 } }).collect();
        // His landmarks: shoulders at y 10, hips at y 24 (torso 14 long), legs down to y 37, arms
        // by his right side, the nose at y 6; the sheet lies off his body.
        let mut landmarks = vec![[0f32, 0.0, 0.0]; 33];
        for (i, x, y) in [(0, 32.0, 6.0), (11, 36.0, 10.0), (12, 28.0, 10.0), (13, 38.0, 17.0), (15, 38.0, 24.0), (23, 35.0, 24.0), (24, 29.0, 24.0), (25, 35.0, 31.0), (26, 29.0, 31.0), (27, 35.0, 37.0), (28, 29.0, 37.0)] {
            landmarks[i] = [x, y, 0.9];
        }
        let p = PersonProb { region, prob, landmarks: Some(landmarks), theirs: None };
        let at = |m: &[bool], x: usize, y: usize| m[(y - 4) * 34 + x - 8];
        let people = |s: &[u8], sw: usize, sh: usize| Some((0..sw * sh).map(|i| s[i * 3] == 220 && s[i * 3 + 1] == 30).collect());
        let b = Backdrop::leaving_out(&samples, w, h, 1, people).unwrap();
        let m = b.matching(&frame, w, h, &p, 28).expect("the sheet matches the scene seen behind");
        assert!(at(&m, 16, 12) && at(&m, 13, 7), "the sheet is the scene's");
        assert!(!at(&m, 30, 20) && !at(&m, 27, 30), "the person the median holds says nothing");
        // Within his body's reach, what matches the scene seen behind him is left to GrabCut's
        // colours (dark trousers before a dark wall): the floor just beside his torso.
        assert!(!at(&m, 25, 15) && at(&m, 12, 30), "on the body's reach it says nothing; away from it, floor");
        // Without landmarks there is no body to keep it off: nothing.
        assert_eq!(b.matching(&frame, w, h, &PersonProb { landmarks: None, ..p.clone() }, 28), None);
        // Without knowing where the people were, the median might hold them anywhere: nothing.
        let plain = Backdrop::new(&samples, w, h, 1).unwrap();
        assert_eq!(plain.matching(&frame, w, h, &p, 28), None);
    }

    #[test]
    fn a_figure_that_is_the_scene_behind_it_matches_it_a_person_does_not() {
        // A checked 64×48 floor; the person a red 10×30 bar that walks across it in the samples.
        let (w, h) = (64usize, 48usize);
        let floor: Vec<u8> = (0..w * h).flat_map(|i| if (i % w / 4 + i / w / 4) % 2 == 0 { [90u8, 90, 90] } else { [170, 170, 170] }).collect();
        let with_bar = |x0: usize| {
            let mut f = floor.clone();
            for y in 8..38 {
                for x in x0..x0 + 10 {
                    f[(y * w + x) * 3..(y * w + x) * 3 + 3].copy_from_slice(&[220, 30, 30]);
                }
            }
            f
        };
        let samples: Vec<Vec<u8>> = (0..8).map(|k| with_bar(4 + 7 * k)).collect();
        let people = |s: &[u8], sw: usize, sh: usize| Some((0..sw * sh).map(|i| s[i * 3] == 220 && s[i * 3 + 1] == 30).collect());
        let b = Backdrop::leaving_out(&samples, w, h, 1, people).unwrap();
        // The model's figure: the bar's place, 12×30.
        let p = PersonProb { region: [20, 4, 24, 38], prob: (0..24 * 38).map(|i| { let (x, y) = (20 + i % 24, 4 + i / 24); if (26..38).contains(&x) && (8..38).contains(&y) { 255 } else { 0 } }).collect(), landmarks: None, theirs: None };
        let share = |f: &[u8]| b.scene_share(f, w, h, &p, 28);
        let person = share(&with_bar(27)).expect("a still camera");
        assert!(person < 0.2, "the person there: {person}");
        // The person hidden (the floor where the model still sees them): the figure is the scene.
        let hidden = share(&floor).expect("a still camera");
        assert!(hidden > 0.9, "nobody there: {hidden}");
        // The camera moved (the floor shifted by half a check): nothing is said.
        let moved: Vec<u8> = (0..w * h).flat_map(|i| { let (x, y) = (i % w + 2, i / w + 2); if (x / 4 + y / 4) % 2 == 0 { [90u8, 90, 90] } else { [170, 170, 170] } }).collect();
        assert_eq!(share(&moved), None);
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
        PersonProb { region, prob, landmarks: Some(landmarks), theirs: None }
    }

    #[test]
    fn the_missed_head_is_found_and_what_is_apart_from_the_figure_or_far_from_it_is_not() {
        let (w, h) = (64, 48);
        let empty = vec![120u8; w * h * 3];
        let b = Backdrop::new(&[reduce(&empty, w, h, 1)], w, h, 1).unwrap();
        let p = model_found_the_body();
        let d = b.missed(&scene(true), w, h, &p, 28, false).expect("a still camera");
        let (m, c) = (&d.missed, &d.confirmed);
        let at = |x: usize, y: usize| m[(y - 4) * 40 + x - 16];
        assert!(at(30, 10) && at(35, 12), "the head's pixels are missed parts");
        assert!(at(26, 37), "the line where it touches the feet is offered (GrabCut decides it)");
        assert!(!at(18, 37), "the line beyond reach of the figure is not");
        // Without landmarks (the selfie model's figure or what moves stood in), the figure's own
        // box bounds what is offered: the head above it still is, the blob beside it is not.
        let bare = b.missed(&scene(true), w, h, &PersonProb { landmarks: None, ..p.clone() }, 28, false).expect("the figure's box");
        assert!(bare.missed[(10 - 4) * 40 + 30 - 16] && !bare.missed[(22 - 4) * 40 + 52 - 16]);
        let nothing = PersonProb { landmarks: None, prob: vec![0; 40 * 40], ..p.clone() };
        assert!(b.missed(&scene(true), w, h, &nothing, 28, true).is_none(), "no figure, nothing to join");
        assert!(!at(30, 25), "what the model found is not repeated");
        assert!(!at(52, 22), "the blob apart from the figure is not the figure");
        assert!(!at(20, 10), "unchanged background is not");
        assert!(c.iter().all(|&v| !v), "nothing is confirmed unless asked");
        // Asked, what the model found and differs is confirmed; what it found and the background
        // explains (nothing here) or what it missed is not.
        let d = b.missed(&scene(true), w, h, &p, 28, true).expect("a still camera");
        let conf = |x: usize, y: usize| d.confirmed[(y - 4) * 40 + x - 16];
        assert!(conf(30, 25) && conf(35, 30), "the model's figure where it differs");
        assert!(!conf(30, 10) && d.missed[(10 - 4) * 40 + 30 - 16], "the head stays missed, not confirmed");
        assert!(!conf(52, 22) && !conf(20, 10), "nor anything apart from the figure");
    }

    #[test]
    fn a_small_figures_thin_legs_are_judged_on_the_finer_grid() {
        // A 640×480 checked floor (the median's cells are 4 px); a figure 100 px tall whose
        // torso (rows 300..360, 20 px wide) the model found and whose two legs, 6 px wide, it
        // missed. On 4 px cells each leg is under 2 cells wide and the opening would take it.
        let (w, h) = (640usize, 480usize);
        let floor: Vec<u8> = (0..w * h).flat_map(|i| if (i % w / 16 + i / w / 16) % 2 == 0 { [70u8, 90, 70] } else { [110, 130, 110] }).collect();
        let mut frame = floor.clone();
        let mut paint = |x0: usize, x1: usize, y0: usize, y1: usize, c: [u8; 3]| {
            for y in y0..y1 {
                for x in x0..x1 {
                    frame[(y * w + x) * 3..(y * w + x) * 3 + 3].copy_from_slice(&c);
                }
            }
        };
        paint(300, 320, 300, 360, [220, 60, 120]);
        paint(301, 307, 360, 400, [90, 60, 200]);
        paint(313, 319, 360, 400, [90, 60, 200]);
        let region = [280, 290, 60, 120];
        let prob = (0..60 * 120).map(|i| { let (x, y) = (280 + i % 60, 290 + i / 60); if (300..320).contains(&x) && (300..360).contains(&y) { 255 } else { 0 } }).collect();
        let p = PersonProb { region, prob, landmarks: Some(vec![[300.0, 305.0, 1.0], [320.0, 398.0, 1.0]]), theirs: None };
        let b = Backdrop::new(&vec![floor; 5], w, h, sample_factor(w, h)).unwrap();
        assert_eq!((b.f, b.fine.0), (4, 1));
        let d = b.missed(&frame, w, h, &p, 28, true).expect("a still camera");
        let at = |x: usize, y: usize| d.missed[(y - 290) * 60 + x - 280];
        assert!(at(303, 370) && at(316, 370), "both legs near the torso are offered");
        assert!(at(304, 371) && !at(304, 395), "within reach of it (a fifth of its 60 rows), not beyond");
        assert!(!at(310, 370) && !at(295, 370), "the floor between and beside them is not");
        assert!(d.confirmed[(330 - 290) * 60 + 310 - 280], "the torso differs: confirmed");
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
        assert!(b.missed(&moved, w, h, &model_found_the_body(), 28, true).is_none());
    }
}
