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

/// Thresholds and sizes of the matching stages (documented defaults in [`MatchOptions::default`]).
#[derive(Debug, Clone, PartialEq)]
pub struct MatchOptions {
    /// Eq. (1) threshold on the aspect-ratio dissimilarity.
    pub max_aspect: f64,
    /// Eq. (2) threshold on the shape-context dissimilarity.
    pub max_shape: f64,
    /// Eq. (4) threshold on the aligned colour difference (RGB in 0..1).
    pub max_colour: f64,
    /// Candidates per sprite kept by the shortlist (0 = exhaustive).
    pub shortlist: usize,
    /// Pairs closer than this many frames are not crossovers (they are the sequence itself).
    pub min_gap: u32,
    /// Alignment search radius, in matching pixels.
    pub align_radius: i64,
    /// Whether mirrored sprites take part.
    pub mirrors: bool,
}

impl Default for MatchOptions {
    /// Defaults tuned on the synthetic actor at 640×480: `max_aspect` 0.12, `max_shape` 0.11,
    /// `max_colour` 0.085, shortlist 24, gap 12 frames, radius 6.
    fn default() -> Self {
        MatchOptions { max_aspect: 0.12, max_shape: 0.11, max_colour: 0.085, shortlist: 24, min_gap: 12, align_radius: 6, mirrors: true }
    }
}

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

/// Finds the similar pairs among `shapes` (originals, in frame order).
#[must_use]
pub fn find_pairs(shapes: &[SpriteShape], opts: &MatchOptions) -> (Vec<Pair>, StageCounts) {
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
                    if da > opts.max_aspect {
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
            if dc > opts.max_shape {
                return (false, None);
            }
            let sb = if mirror { &shapes[b].mirrored } else { &shapes[b].sprite };
            let al = align(&shapes[a].sprite, sb, opts.align_radius);
            if al.dt > opts.max_colour {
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
    (kept, counts)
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
