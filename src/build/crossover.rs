//! Crossover edges (Sec. III-B), found coarse to fine: Eq. (1) on the boxes, a cheap shortlist on
//! a whole-sprite summary of the shape contexts, Eq. (2)–(3) on the contours, then Eq. (4) after
//! template-matching alignment. Beyond the paper: only local minima among temporally adjacent
//! candidate pairs are kept, so one similar stretch yields one transition, not dozens.
//!
//! Mirror symmetry halves the work: `D(a′, b′) = D(a, b)` and `D(a′, b) = D(a, b′)`, so only pairs
//! of an original with an original or a mirror are compared.

use crate::build::align::{align, crossover_attributes, MatchSprite};
use crate::build::shape::{aspect_dissimilarity, mirror_contexts, shape_context_dissimilarity, summary, BINS};
use crate::core::mirror::Mirror;
use rayon::prelude::*;
use std::collections::HashMap;

/// Where one matching threshold comes from.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum Threshold {
    /// This number, whatever the clip.
    Fixed(f64),
    /// Calibrated from the clip: the median of the same dissimilarity between sprites
    /// [`MatchOptions::calibration_gap`] source frames apart, which says what the clip's own motion
    /// costs over that time (see [`calibrate`]).
    Calibrated,
}

/// Thresholds and sizes of the matching stages (documented defaults in [`MatchOptions::default`]).
#[derive(Debug, Clone, PartialEq)]
pub struct MatchOptions {
    /// Eq. (1) threshold on the aspect-ratio dissimilarity.
    pub max_aspect: Threshold,
    /// Eq. (2) threshold on the shape-context dissimilarity.
    pub max_shape: Threshold,
    /// Eq. (4) threshold on the aligned colour difference (RGB in 0..1).
    pub max_colour: Threshold,
    /// Source frames between the sprite pairs a calibrated threshold is measured on.
    pub calibration_gap: u32,
    /// Candidates per sprite kept by the shortlist (0 = exhaustive).
    pub shortlist: usize,
    /// Pairs closer than this many frames are not crossovers (they are the sequence itself).
    pub min_gap: u32,
    /// Alignment search radius, in matching pixels.
    pub align_radius: i64,
    /// Whether mirrored sprites take part.
    pub mirrors: bool,
    /// Least intersection over union of the two masks once aligned (beyond the paper: Eq. 4
    /// counts a pixel outside one sprite as black, so two dark sprites that barely overlap can
    /// score as similar; this rejects them).
    pub min_overlap: f64,
}

/// The fixed thresholds tuned on the synthetic actor (seed 1, 640×480), used with
/// [`MatchOptions::fixed`] and where a clip is too short to calibrate.
pub const TUNED: Thresholds = Thresholds { aspect: 0.12, shape: 0.11, colour: 0.085 };

impl Default for MatchOptions {
    /// Defaults: all three thresholds calibrated on pairs 3 frames apart, shortlist 64 (its recall
    /// against exhaustive matching falls below 0.95 at 48 with calibrated thresholds), gap 12
    /// frames, radius 6.
    fn default() -> Self {
        MatchOptions { max_aspect: Threshold::Calibrated, max_shape: Threshold::Calibrated, max_colour: Threshold::Calibrated, calibration_gap: 3, shortlist: 64, min_gap: 12, align_radius: 6, mirrors: true, min_overlap: MIN_OVERLAP }
    }
}

impl MatchOptions {
    /// The defaults with the fixed thresholds of [`TUNED`] instead of calibrated ones.
    #[must_use]
    pub fn fixed() -> Self {
        MatchOptions { max_aspect: Threshold::Fixed(TUNED.aspect), max_shape: Threshold::Fixed(TUNED.shape), max_colour: Threshold::Fixed(TUNED.colour), ..MatchOptions::default() }
    }
}

/// The thresholds a matching used.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Thresholds {
    /// Eq. (1).
    pub aspect: f64,
    /// Eq. (2).
    pub shape: f64,
    /// Eq. (4).
    pub colour: f64,
}

/// What [`calibrate`] measured: the thresholds and the number of sprite pairs they come from
/// (0 when the clip was too short and the tuned values stood in).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Calibration {
    /// The resolved thresholds (fixed ones as given).
    pub thresholds: Thresholds,
    /// Sprite pairs measured.
    pub pairs: usize,
}

/// Default [`MatchOptions::min_overlap`].
pub const MIN_OVERLAP: f64 = 0.6;

/// Fewest sprite pairs a calibration trusts; below it the tuned thresholds stand in.
pub const MIN_CALIBRATION_PAIRS: usize = 10;

/// What the matcher needs of one original sprite.
#[derive(Debug, Clone)]
pub struct SpriteShape {
    /// Source frame.
    pub frame: u32,
    /// Box width and height (pixels).
    pub size: [u32; 2],
    /// Anchor (sprite pixels).
    pub anchor: [f32; 2],
    /// Shape contexts of the contour.
    pub contexts: Vec<[f32; BINS]>,
    /// Sprite at the matching height.
    pub sprite: MatchSprite,
    /// The same, mirrored.
    pub mirrored: MatchSprite,
}

/// A similar pair: node `a` (original index) and node `b` (original index, `mirror` = its mirror).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Pair {
    /// Original sprite index.
    pub a: usize,
    /// Other sprite index.
    pub b: usize,
    /// Whether `b` is the mirror image.
    pub mirror: bool,
    /// Eq. (1).
    pub da: f64,
    /// Eq. (2).
    pub dc: f64,
    /// Eq. (4).
    pub dt: f64,
    /// Displacement `d_{a,b}` of `b`'s anchor from `a`'s (a's pixels, y down).
    pub d: [f32; 2],
    /// Scale ratio `s_{a,b} = h_a / h_b`.
    pub s: f32,
}

/// Counts of what each stage kept.
#[derive(Debug, Clone, Copy, Default, PartialEq, Eq)]
pub struct StageCounts {
    /// Pairs considered.
    pub considered: usize,
    /// Passed Eq. (1).
    pub aspect: usize,
    /// Kept by the shortlist.
    pub shortlisted: usize,
    /// Passed Eq. (2).
    pub shape: usize,
    /// Passed Eq. (4).
    pub colour: usize,
    /// Local minima kept.
    pub minima: usize,
}

fn l2(a: &[f32; BINS], b: &[f32; BINS]) -> f32 {
    a.iter().zip(b).map(|(x, y)| (x - y) * (x - y)).sum::<f32>().sqrt()
}

/// Resolves the thresholds of `opts` for this clip: each [`Threshold::Calibrated`] one becomes the
/// median of its dissimilarity (Eq. 1, Eq. 2–3, Eq. 4 after alignment) over the pairs of sprites
/// exactly `calibration_gap` source frames apart. A crossover then costs no more than the clip's
/// own motion over that many frames, whatever the footage's noise, resolution and speed.
#[must_use]
pub fn calibrate(shapes: &[SpriteShape], opts: &MatchOptions) -> Calibration {
    let wanted = |t: Threshold| matches!(t, Threshold::Calibrated);
    let pick = |t: Threshold, tuned: f64, measured: Option<f64>| match t {
        Threshold::Fixed(v) => v,
        Threshold::Calibrated => measured.unwrap_or(tuned),
    };
    let gap = opts.calibration_gap.max(1);
    let pairs: Vec<(usize, usize)> = (0..shapes.len()).filter_map(|i| shapes[i + 1..].iter().position(|s| s.frame == shapes[i].frame + gap).map(|k| (i, i + 1 + k))).collect();
    let any = wanted(opts.max_aspect) || wanted(opts.max_shape) || wanted(opts.max_colour);
    if !any || pairs.len() < MIN_CALIBRATION_PAIRS {
        let thresholds = Thresholds { aspect: pick(opts.max_aspect, TUNED.aspect, None), shape: pick(opts.max_shape, TUNED.shape, None), colour: pick(opts.max_colour, TUNED.colour, None) };
        return Calibration { thresholds, pairs: 0 };
    }
    let aspect = |i: usize| f64::from(shapes[i].size[0]) / f64::from(shapes[i].size[1]);
    let measured: Vec<[f64; 3]> = pairs
        .par_iter()
        .map(|&(i, j)| {
            let da = aspect_dissimilarity(aspect(i), aspect(j));
            let dc = if wanted(opts.max_shape) { shape_context_dissimilarity(&shapes[i].contexts, &shapes[j].contexts) } else { 0.0 };
            let dt = if wanted(opts.max_colour) { align(&shapes[i].sprite, &shapes[j].sprite, opts.align_radius).dt } else { 0.0 };
            [da, dc, dt]
        })
        .collect();
    let median = |k: usize| {
        let mut v: Vec<f64> = measured.iter().map(|m| m[k]).filter(|x| x.is_finite()).collect();
        v.sort_by(f64::total_cmp);
        (!v.is_empty()).then(|| v[v.len() / 2])
    };
    let thresholds = Thresholds { aspect: pick(opts.max_aspect, TUNED.aspect, median(0)), shape: pick(opts.max_shape, TUNED.shape, median(1)), colour: pick(opts.max_colour, TUNED.colour, median(2)) };
    Calibration { thresholds, pairs: pairs.len() }
}

/// Finds the similar pairs among `shapes` (originals, in frame order), with the thresholds
/// [`calibrate`] resolves.
#[must_use]
pub fn find_pairs(shapes: &[SpriteShape], opts: &MatchOptions) -> (Vec<Pair>, StageCounts, Calibration) {
    let calibration = calibrate(shapes, opts);
    let t = calibration.thresholds;
    let n = shapes.len();
    let mirrored: Vec<Vec<[f32; BINS]>> = shapes.par_iter().map(|s| mirror_contexts(&s.contexts)).collect();
    let sums: Vec<[f32; BINS]> = shapes.par_iter().map(|s| summary(&s.contexts)).collect();
    let msums: Vec<[f32; BINS]> = mirrored.par_iter().map(|c| summary(c)).collect();
    let aspect = |i: usize| f64::from(shapes[i].size[0]) / f64::from(shapes[i].size[1]);

    // Stage 1 (Eq. 1) and the shortlist, per original `a`.
    // Per original: its shortlisted candidates (b, mirror, Eq. 1 value) and two stage counts.
    type Shortlist = (Vec<(usize, bool, f64)>, usize, usize);
    let per_a: Vec<Shortlist> = (0..n)
        .into_par_iter()
        .map(|a| {
            let mut cands: Vec<(f32, usize, bool, f64)> = Vec::new();
            let mut considered = 0;
            for b in 0..n {
                for mirror in [false, true] {
                    if mirror && !opts.mirrors {
                        continue;
                    }
                    // Unordered pairs once: originals a < b; mirrors b ≥ a (b' vs a equals a' vs b).
                    let ok = if mirror { b >= a } else { b > a && shapes[b].frame.abs_diff(shapes[a].frame) >= opts.min_gap };
                    if !ok {
                        continue;
                    }
                    considered += 1;
                    let da = aspect_dissimilarity(aspect(a), aspect(b));
                    if da > t.aspect {
                        continue;
                    }
                    let key = l2(&sums[a], if mirror { &msums[b] } else { &sums[b] });
                    cands.push((key, b, mirror, da));
                }
            }
            let passed = cands.len();
            if opts.shortlist > 0 && cands.len() > opts.shortlist {
                cands.select_nth_unstable_by(opts.shortlist, |x, y| x.0.total_cmp(&y.0));
                cands.truncate(opts.shortlist);
            }
            (cands.into_iter().map(|(_, b, m, da)| (b, m, da)).collect(), considered, passed)
        })
        .collect();
    let mut counts = StageCounts::default();
    let mut work = Vec::new();
    for (a, (c, considered, passed)) in per_a.into_iter().enumerate() {
        counts.considered += considered;
        counts.aspect += passed;
        counts.shortlisted += c.len();
        work.extend(c.into_iter().map(|(b, m, da)| (a, b, m, da)));
    }

    // Stages 2 and 3: Eq. (2)–(3), then alignment and Eq. (4).
    let results: Vec<(bool, Option<Pair>)> = work
        .par_iter()
        .map(|&(a, b, mirror, da)| {
            let cb = if mirror { &mirrored[b] } else { &shapes[b].contexts };
            let dc = shape_context_dissimilarity(&shapes[a].contexts, cb);
            if dc > t.shape {
                return (false, None);
            }
            let sb = if mirror { &shapes[b].mirrored } else { &shapes[b].sprite };
            let al = align(&shapes[a].sprite, sb, opts.align_radius);
            let union = (shapes[a].sprite.area + sb.area).saturating_sub(al.overlap).max(1);
            if al.dt > t.colour || (al.overlap as f64) < opts.min_overlap * union as f64 {
                return (true, None);
            }
            let anchor_b = if mirror { Mirror::new(shapes[b].size[0]).point(shapes[b].anchor) } else { shapes[b].anchor };
            let (d, s) = crossover_attributes(shapes[a].size[1], shapes[b].size[1], shapes[a].anchor, anchor_b, &shapes[a].sprite, &al);
            (true, Some(Pair { a, b, mirror, da, dc, dt: al.dt, d, s }))
        })
        .collect();
    counts.shape = results.iter().filter(|r| r.0).count();
    let pairs: Vec<Pair> = results.into_iter().filter_map(|r| r.1).collect();
    counts.colour = pairs.len();
    let kept = local_minima(&pairs);
    counts.minima = kept.len();
    (kept, counts, calibration)
}

/// Keeps pairs whose Eq. (4) score is no larger than that of any similar pair one frame away on
/// either side (the 8-neighbourhood in the pair matrix, same mirror family).
#[must_use]
pub fn local_minima(pairs: &[Pair]) -> Vec<Pair> {
    let by: HashMap<(usize, usize, bool), f64> = pairs.iter().map(|p| ((p.a, p.b, p.mirror), p.dt)).collect();
    pairs
        .iter()
        .filter(|p| {
            for da in -1i64..=1 {
                for db in -1i64..=1 {
                    if da == 0 && db == 0 {
                        continue;
                    }
                    let (a, b) = (p.a as i64 + da, p.b as i64 + db);
                    if a < 0 || b < 0 {
                        continue;
                    }
                    let key = (a as usize, b as usize, p.mirror);
                    if let Some(&o) = by.get(&key) {
                        // Ties go to the pair earlier in the matrix.
                        if o < p.dt || (o == p.dt && (da, db) < (0, 0)) {
                            return false;
                        }
                    }
                }
            }
            true
        })
        .copied()
        .collect()
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::build::shape::describe;

    /// A `w`×40 sprite at `frame`: a solid rectangle of grey `shade`.
    fn rect(frame: u32, w: usize, shade: u8) -> SpriteShape {
        let h = 40;
        let rgba: Vec<u8> = (0..w * h).flat_map(|_| [shade, shade, shade, 255]).collect();
        let mask = vec![255u8; w * h];
        let (_, contexts) = describe(&mask, w, h, 48);
        SpriteShape { frame, size: [w as u32, h as u32], anchor: [w as f32 / 2.0, h as f32], contexts, sprite: MatchSprite::new(&rgba, w, h, 40, false), mirrored: MatchSprite::new(&rgba, w, h, 40, true) }
    }

    #[test]
    fn calibration_takes_the_median_over_pairs_the_gap_apart() {
        // Widths grow by one pixel a frame: every pair 3 frames apart differs by 3 px of width.
        let shapes: Vec<SpriteShape> = (0..30).map(|f| rect(f, 12 + f as usize, 100)).collect();
        let c = calibrate(&shapes, &MatchOptions::default());
        assert_eq!(c.pairs, 27);
        let mut want: Vec<f64> = (0..27).map(|f| aspect_dissimilarity((12.0 + f as f64) / 40.0, (15.0 + f as f64) / 40.0)).collect();
        want.sort_by(f64::total_cmp);
        assert!((c.thresholds.aspect - want[13]).abs() < 1e-12, "{} vs {}", c.thresholds.aspect, want[13]);
        assert!(c.thresholds.shape > 0.0 && c.thresholds.colour > 0.0, "{c:?}");
        // Shade changing from frame to frame costs more colour between neighbours.
        let flicker: Vec<SpriteShape> = (0..30).map(|f| rect(f, 12 + f as usize, if f % 2 == 0 { 100 } else { 160 })).collect();
        assert!(calibrate(&flicker, &MatchOptions::default()).thresholds.colour > c.thresholds.colour + 0.05);
        // A larger gap measures more motion, so a looser threshold.
        let wide = calibrate(&shapes, &MatchOptions { calibration_gap: 6, ..MatchOptions::default() });
        assert!(wide.thresholds.aspect > c.thresholds.aspect);
        // Fixed thresholds stay as given; a gap that no pair spans falls back to the tuned values.
        let fixed = calibrate(&shapes, &MatchOptions { max_shape: Threshold::Fixed(0.5), ..MatchOptions::default() });
        assert_eq!(fixed.thresholds.shape, 0.5);
        assert_eq!(fixed.thresholds.aspect, c.thresholds.aspect);
        let short = calibrate(&shapes[..8], &MatchOptions::default());
        assert_eq!((short.pairs, short.thresholds), (0, TUNED));
        assert_eq!(calibrate(&shapes, &MatchOptions::fixed()).thresholds, TUNED);
    }

    #[test]
    fn calibrated_thresholds_decide_the_pairs() {
        // Two stretches of the same widths 20 frames apart: each frame's twin is a crossover.
        let shapes: Vec<SpriteShape> = (0..40).map(|f| rect(f, 12 + (f as usize % 20), 100)).collect();
        let (pairs, counts, cal) = find_pairs(&shapes, &MatchOptions { mirrors: false, ..MatchOptions::default() });
        assert!(cal.pairs > 0);
        assert!(counts.colour > 0 && !pairs.is_empty(), "{counts:?}");
        assert!(pairs.iter().all(|p| p.da <= cal.thresholds.aspect && p.dc <= cal.thresholds.shape && p.dt <= cal.thresholds.colour));
        // The twins themselves (b = a + 20) are among the kept local minima.
        assert!(pairs.iter().any(|p| p.b == p.a + 20 && p.da == 0.0), "{pairs:?}");
    }
}
