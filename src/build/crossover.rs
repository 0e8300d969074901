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
    /// Fewest crossover pairs per original sprite the calibrated thresholds must give; below it
    /// they are loosened together (see [`find_pairs`]). 0 never loosens them.
    pub min_crossovers_per_sprite: f64,
    /// Beyond the paper, off by default (`None`): the largest mean distance between the two
    /// sprites' body landmarks once `b` is placed on `a` by the pair's d and s, as a share of `a`'s
    /// height (see [`landmark_distance`]). Pairs where either sprite lacks landmarks pass.
    pub max_landmark_distance: Option<f64>,
    /// The most the calibrated thresholds may be loosened to reach
    /// [`MatchOptions::min_crossovers_per_sprite`], as a factor (1 never loosens them).
    pub max_loosen: f64,
    /// Beyond the paper: each sprite keeps at most this many of its crossover pairs, its most
    /// similar ones (see [`cap_per_sprite`]); a pair stays if either of its sprites keeps it. 0
    /// keeps every local minimum; the default is [`CROSSOVERS_PER_SPRITE`].
    pub max_crossovers_per_sprite: usize,
    /// Beyond the paper: the most the three dissimilarities may add up to as shares of their
    /// thresholds (`D_a/T_a + D_c/T_c + D_t/T_t`, see [`joint_cost`]); each must still pass its
    /// own. 3 lets every pair that passes the three through; the default,
    /// [`MAX_JOINT`], turns away a pair that is only just similar on every count.
    pub max_joint: f64,
    /// Sprites on either side, in both sprites of a pair, within which a kept pair has the least
    /// [`joint_cost`] ([`local_minima`]): one pair per moment of one similar stretch.
    pub minima_radius: usize,
    /// The second, looser band of Sec. V: pairs within this factor of every threshold but not
    /// within the thresholds themselves get in-between sprites instead of a crossover (see
    /// [`near_pairs`]). 0 (the default) looks for none.
    pub inbetween_band: f64,
    /// Beyond the paper: where no crossover joins an original to a mirror, at most this many
    /// of their nearest pairs become crossovers that turn the figure round ([`turn_pairs`]); 0
    /// never adds them.
    pub max_turns: usize,
    /// The most the thresholds the crossovers used may be loosened for [`turn_pairs`], as a factor.
    pub max_turn_loosen: f64,
    /// The most the thresholds the crossovers used may be loosened for [`join_pairs`], as a
    /// factor; below 1, no joins.
    pub max_join_loosen: f64,
}

/// Default [`MatchOptions::max_turns`].
pub const MAX_TURNS: usize = 4;

/// Default [`MatchOptions::max_turn_loosen`].
pub const MAX_TURN_LOOSEN: f64 = 2.0;

/// Default [`MatchOptions::max_join_loosen`]: a run the prune would drop joins the graph at up to
/// 3 times the crossovers' thresholds (a visible cut there, where the source shows a pose nowhere
/// else: tuning Sports2D's landing and run after the flip).
pub const MAX_JOIN_LOOSEN: f64 = 3.0;

/// Default [`MatchOptions::max_joint`], set on the tuning actors (seeds 2–4, `bench quality
/// --seeds 2..4`): half of every threshold on average.
pub const MAX_JOINT: f64 = 1.5;

/// A [`MatchOptions::max_joint`] that no pair passing the three thresholds exceeds: the joint
/// check off, the paper's own selection.
pub const JOINT_OFF: f64 = 3.0;

/// Default [`MatchOptions::minima_radius`].
pub const MINIMA_RADIUS: usize = 2;

/// Default [`MatchOptions::max_crossovers_per_sprite`], set with [`MAX_JOINT`] on the tuning actors.
pub const CROSSOVERS_PER_SPRITE: usize = 4;

/// Default [`MatchOptions::min_crossovers_per_sprite`]: one crossover per ten source frames.
pub const MIN_CROSSOVERS_PER_SPRITE: f64 = 0.1;

/// Sprites (in frame order) within which two of one sprite's capped crossovers count as the same
/// moment ([`cap_per_sprite`]).
pub const DISTINCT_SPRITES: usize = 3;

/// Default [`MatchOptions::max_loosen`].
pub const MAX_LOOSEN: f64 = 2.0;

/// The loosening factors tried, in order, up to [`MatchOptions::max_loosen`].
const LOOSEN_STEPS: [f64; 8] = [1.125, 1.25, 1.375, 1.5, 1.625, 1.75, 1.875, 2.0];

/// The fixed thresholds tuned on the synthetic actor (seed 1, 640×480), used with
/// [`MatchOptions::fixed`] and where a clip is too short to calibrate.
pub const TUNED: Thresholds = Thresholds { aspect: 0.12, shape: 0.11, colour: 0.085 };

impl Default for MatchOptions {
    /// Defaults: all three thresholds calibrated on pairs 3 frames apart, their shares adding up
    /// to at most [`MAX_JOINT`], local minima within [`MINIMA_RADIUS`], at most
    /// [`CROSSOVERS_PER_SPRITE`] per sprite, shortlist 64, gap 12 frames, radius 6.
    fn default() -> Self {
        MatchOptions { max_aspect: Threshold::Calibrated, max_shape: Threshold::Calibrated, max_colour: Threshold::Calibrated, calibration_gap: 3, shortlist: 64, min_gap: 12, align_radius: 6, mirrors: true, min_overlap: MIN_OVERLAP, min_crossovers_per_sprite: MIN_CROSSOVERS_PER_SPRITE, max_loosen: MAX_LOOSEN, max_landmark_distance: None, max_crossovers_per_sprite: CROSSOVERS_PER_SPRITE, max_joint: MAX_JOINT, minima_radius: MINIMA_RADIUS, inbetween_band: 0.0, max_turns: MAX_TURNS, max_turn_loosen: MAX_TURN_LOOSEN, max_join_loosen: MAX_JOIN_LOOSEN }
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
    /// The factor the calibrated thresholds were loosened by to reach
    /// [`MatchOptions::min_crossovers_per_sprite`] (1: not loosened; fixed ones never are).
    pub loosened: f64,
    /// The joint bound the pairs were chosen with: [`MatchOptions::max_joint`], or [`JOINT_OFF`]
    /// where the joint check was dropped to reach the least crossovers per sprite (see
    /// [`find_pairs`]).
    pub joint: f64,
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
    /// The pose model's 33 body landmarks `[x, y, presence]` (sprite pixels), or empty.
    pub landmarks: Vec<[f32; 3]>,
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
    /// Kept by the per-sprite cap ([`MatchOptions::max_crossovers_per_sprite`]).
    pub capped: usize,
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
        return Calibration { thresholds, pairs: 0, loosened: 1.0, joint: opts.max_joint };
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
    Calibration { thresholds, pairs: pairs.len(), loosened: 1.0, joint: opts.max_joint }
}

/// Finds the similar pairs among `shapes` (originals, in frame order), with the thresholds
/// [`calibrate`] resolves. Where they keep fewer than [`MatchOptions::min_crossovers_per_sprite`]
/// pairs per sprite (a clip whose poses never come back as closely as its own motion over a
/// tenth of a second), the joint check ([`MatchOptions::max_joint`]) is dropped first; if that is
/// not enough, the calibrated thresholds are multiplied together by the least factor of
/// [`LOOSEN_STEPS`], up to [`MatchOptions::max_loosen`], that reaches it (or the largest): one
/// matching at the loosest factor says which, and a last matching at that factor gives the pairs.
#[must_use]
pub fn find_pairs(shapes: &[SpriteShape], opts: &MatchOptions) -> (Vec<Pair>, StageCounts, Calibration) {
    let (pairs, mut counts, calibration) = find_uncapped(shapes, opts);
    let pairs = cap_per_sprite(&pairs, calibration.thresholds, opts.max_crossovers_per_sprite);
    counts.capped = pairs.len();
    (pairs, counts, calibration)
}

/// The pairs of Sec. V's looser band: local minima within [`MatchOptions::inbetween_band`] times
/// each of the thresholds `t` the crossovers used, but not within `t` on all three and the joint
/// check ([`MatchOptions::max_joint`]), nor at the
/// moment of one of the `crossovers` (both sprites within [`DISTINCT_SPRITES`] of its two); each
/// sprite keeps its best one ([`cap_per_sprite`] with 1). Shapes close enough to morph between,
/// not to cut between.
#[must_use]
pub fn near_pairs(shapes: &[SpriteShape], opts: &MatchOptions, t: Thresholds, crossovers: &[Pair]) -> Vec<Pair> {
    let band = opts.inbetween_band;
    if band <= 1.0 {
        return Vec::new();
    }
    let loose = MatchOptions { max_aspect: Threshold::Fixed(t.aspect * band), max_shape: Threshold::Fixed(t.shape * band), max_colour: Threshold::Fixed(t.colour * band), min_crossovers_per_sprite: 0.0, max_crossovers_per_sprite: 1, inbetween_band: 0.0, ..opts.clone() };
    let near = |x: usize, y: usize| x.abs_diff(y) <= DISTINCT_SPRITES;
    let (pairs, _, _) = find_pairs(shapes, &loose);
    pairs
        .into_iter()
        .filter(|p| !(p.da <= t.aspect && p.dc <= t.shape && p.dt <= t.colour && joint_cost(p.da, p.dc, p.dt, t) <= opts.max_joint))
        .filter(|p| !crossovers.iter().any(|c| c.mirror == p.mirror && ((near(c.a, p.a) && near(c.b, p.b)) || (near(c.a, p.b) && near(c.b, p.a)))))
        .collect()
}

/// Beyond the paper: where none of the `pairs` joins an original to a mirror (a figure seen from
/// one side only, so the mirrors are a motion graph of their own), the pairs of an original and a
/// mirror that come nearest within [`MatchOptions::max_turn_loosen`] times each of the
/// thresholds `t` the crossovers used (joint check off), ranked as cuts are (pops last, by [`POP_LANDMARK_DISTANCE`]): with body
/// landmarks every passing pair is ranked (a joint-cost minimum may be a pop, legs or lean
/// swapped) and pops are dropped unless nothing else turns the figure; without, the local minima
/// of the joint cost are ranked by it. The nearest
/// [`MatchOptions::max_turns`] at different moments are kept (no sprite of one within
/// [`DISTINCT_SPRITES`] of a sprite of another, so a pair and its mirror-symmetric twin are one
/// moment). Each becomes a crossover that turns the figure into its mirror image, so a performance
/// can change direction. Also returns the factor over `t` the
/// loosest chosen pair needed (1 when each passes `t`; 0 when none is chosen).
#[must_use]
pub fn turn_pairs(shapes: &[SpriteShape], opts: &MatchOptions, t: Thresholds, pairs: &[Pair]) -> (Vec<Pair>, f64) {
    if !opts.mirrors || opts.max_turns == 0 || opts.max_turn_loosen < 1.0 || pairs.iter().any(|p| p.mirror) {
        return (Vec::new(), 0.0);
    }
    let k = opts.max_turn_loosen;
    let loose = Thresholds { aspect: t.aspect * k, shape: t.shape * k, colour: t.colour * k };
    let near = |x: usize, y: usize| x.abs_diff(y) <= DISTINCT_SPRITES;
    let pick = |min_overlap: f64| {
        let o = MatchOptions { max_joint: JOINT_OFF * k, min_overlap, ..opts.clone() };
        let (_, _, passing) = match_among(shapes, &o, loose, &|_, _, mirror| mirror);
        // With body landmarks, every passing pair is ranked (a joint-cost minimum may be a pop);
        // without, the local minima of the joint cost are.
        let landmarks = passing.iter().any(|p| landmark_distance(&shapes[p.a], &shapes[p.b], p.mirror, p.d, p.s).is_some());
        let mut ranked = if landmarks { passing } else { local_minima(&passing, t, opts.minima_radius) };
        sort_for_cut(shapes, &mut ranked, t);
        // A pop only where no other pair turns the figure.
        if ranked.first().is_some_and(|p| !pops(shapes, p)) {
            ranked.retain(|p| !pops(shapes, p));
        }
        let mut chosen: Vec<Pair> = Vec::new();
        for p in ranked {
            if chosen.len() == opts.max_turns {
                break;
            }
            if chosen.iter().any(|c| [c.a, c.b].into_iter().any(|x| near(x, p.a) || near(x, p.b))) {
                continue;
            }
            chosen.push(p);
        }
        chosen
    };
    // A figure seen at an angle overlaps its own mirror image little (Pose2Sim's gym clip,
    // tuning camera 1: 0.52–0.54 of the union for the nearest pairs, which pass every threshold
    // within 1.12 times): where none passes the overlap floor, it is loosened as the thresholds
    // are.
    let mut chosen = pick(opts.min_overlap);
    if chosen.is_empty() {
        chosen = pick(opts.min_overlap / k);
    }
    let factor = chosen.iter().map(|p| (p.da / t.aspect.max(1e-12)).max(p.dc / t.shape.max(1e-12)).max(p.dt / t.colour.max(1e-12)).max(1.0)).fold(0.0, f64::max);
    (chosen, factor)
}

/// The pieces the graph of `shapes` (originals in frame order) and `pairs` falls into: per node
/// (originals `0..n`, then with `mirrors` their mirrors `n..2n`, as the graph numbers them) a
/// piece id, the least node in it. Sequential neighbours and the two sprites of a pair (and its
/// mirror-symmetric twin) share a piece: the graph's edges taken both ways, as its sequential
/// edges and a pair's crossovers come.
#[must_use]
pub fn pieces(shapes: &[SpriteShape], pairs: &[Pair], mirrors: bool) -> Vec<usize> {
    let n = shapes.len();
    let mut parent: Vec<usize> = (0..if mirrors { 2 * n } else { n }).collect();
    fn root(parent: &mut [usize], x: usize) -> usize {
        let mut r = x;
        while parent[r] != r {
            r = parent[r];
        }
        let mut y = x;
        while parent[y] != r {
            (parent[y], y) = (r, parent[y]);
        }
        r
    }
    let mut join = |x: usize, y: usize| {
        let (a, b) = (root(&mut parent, x), root(&mut parent, y));
        parent[a.max(b)] = a.min(b);
    };
    for i in 0..n.saturating_sub(1) {
        if shapes[i + 1].frame == shapes[i].frame + 1 {
            join(i, i + 1);
            if mirrors {
                join(n + i, n + i + 1);
            }
        }
    }
    for p in pairs {
        join(p.a, if p.mirror { n + p.b } else { p.b });
        if mirrors {
            join(n + p.a, if p.mirror { p.b } else { n + p.b });
        }
    }
    (0..parent.len()).map(|x| root(&mut parent, x)).collect()
}

/// Beyond the paper: where `pairs` leave runs of sprites apart from the graph's largest piece
/// ([`pieces`]; with its mirror image), so that the prune to the largest strongly connected
/// component would drop them (a pose the source shows in one stretch only: tuning Sports2D's
/// landing and run after a flip whose frames have no figure), each such piece of at least two
/// sprites gets its nearest pair to the rest: the least joint cost ([`joint_cost`]) among pairs
/// within [`MatchOptions::max_join_loosen`] times each of the thresholds `t` (joint check off).
/// Each becomes a crossover there, a visible cut, as a turn is. Also returns the factor over `t`
/// the loosest chosen pair needed (1 when each passes `t`; 0 when none is chosen).
#[must_use]
pub fn join_pairs(shapes: &[SpriteShape], opts: &MatchOptions, t: Thresholds, pairs: &[Pair]) -> (Vec<Pair>, f64) {
    let n = shapes.len();
    if opts.max_join_loosen < 1.0 || n < 4 {
        return (Vec::new(), 0.0);
    }
    let piece = pieces(shapes, pairs, opts.mirrors);
    let mut size = vec![0usize; piece.len()];
    for &p in &piece {
        size[p] += 1;
    }
    // The largest piece (ties to the earliest), and its mirror image.
    let Some(main) = (0..size.len()).max_by_key(|&p| (size[p], std::cmp::Reverse(p))) else { return (Vec::new(), 0.0) };
    let in_main = |a: usize| piece[a] == main || (opts.mirrors && piece[n + a] == main);
    let stranded: Vec<bool> = (0..n).map(|a| !in_main(a) && size[piece[a]] >= 2).collect();
    if !stranded.iter().any(|&x| x) {
        return (Vec::new(), 0.0);
    }
    let kept: Vec<bool> = (0..n).map(in_main).collect();
    let k = opts.max_join_loosen;
    let loose = Thresholds { aspect: t.aspect * k, shape: t.shape * k, colour: t.colour * k };
    let o = MatchOptions { max_joint: JOINT_OFF * k, min_gap: 0, ..opts.clone() };
    let (_, _, passing) = match_among(shapes, &o, loose, &|a, b, _| (stranded[a] && kept[b]) || (kept[a] && stranded[b]));
    let mut passing = passing;
    sort_for_cut(shapes, &mut passing, t);
    let mut best: std::collections::BTreeMap<usize, Pair> = std::collections::BTreeMap::new();
    for p in passing {
        let side = if stranded[p.a] { p.a } else { p.b };
        best.entry(piece[side]).or_insert(p);
    }
    let chosen: Vec<Pair> = best.into_values().collect();
    let factor = chosen.iter().map(|p| (p.da / t.aspect.max(1e-12)).max(p.dc / t.shape.max(1e-12)).max(p.dt / t.colour.max(1e-12)).max(1.0)).fold(0.0, f64::max);
    (chosen, factor)
}

/// Beyond the paper: the mean distance between two sprites' body landmarks
/// ([`landmark_distance`], a share of the height) beyond which a pair chosen for a cut
/// ([`turn_pairs`], [`join_pairs`]) is a pop: a limb or the lean swapped. Set on the tuning clips
/// (Pose2Sim's gym camera 1 and the two-person camera 1): their turns chosen by Eq. 1–4 alone
/// joined the man walking with his back to the camera to his mirror image, legs and lean swapped,
/// 0.23–0.31 apart, where standing sprites and their own mirrors lie 0.06–0.09 apart; the one-frame
/// steps of the clips themselves lie under 0.12 in 99 of 100.
pub const POP_LANDMARK_DISTANCE: f64 = 0.15;

/// Whether the bodies of `p`'s two sprites lie further apart than [`POP_LANDMARK_DISTANCE`] (false
/// without landmarks).
fn pops(shapes: &[SpriteShape], p: &Pair) -> bool {
    landmark_distance(&shapes[p.a], &shapes[p.b], p.mirror, p.d, p.s).is_some_and(|dl| dl > POP_LANDMARK_DISTANCE)
}

/// Sorts `pairs` for the pairs a cut is made at ([`turn_pairs`], [`join_pairs`]): those whose
/// bodies lie further apart than [`POP_LANDMARK_DISTANCE`] last, each part by its [`joint_cost`]
/// at `t`; ties in frame order. Eq. 1–4 say how alike two silhouettes and their colours are, but a
/// figure seen from behind matches its own mirror image there with its legs swapped; its
/// landmarks tell. Pairs without landmarks (the classic segmenter) sort by the joint cost alone.
fn sort_for_cut(shapes: &[SpriteShape], pairs: &mut [Pair], t: Thresholds) {
    let mut keyed: Vec<(bool, f64, Pair)> = pairs.iter().map(|p| (pops(shapes, p), joint_cost(p.da, p.dc, p.dt, t), *p)).collect();
    keyed.sort_by(|x, y| x.0.cmp(&y.0).then(x.1.total_cmp(&y.1)).then((x.2.a, x.2.b, x.2.mirror).cmp(&(y.2.a, y.2.b, y.2.mirror))));
    for (slot, k) in pairs.iter_mut().zip(keyed) {
        *slot = k.2;
    }
}

/// Each sprite's `k` most similar pairs (0: all): pairs ranked by their three dissimilarities as
/// shares of the thresholds they passed, summed; a pair stays if it is among the `k` best of
/// either of its sprites (an original and its mirror image count as one sprite). The `k` go to
/// different moments: a pair whose other sprite lies within [`DISTINCT_SPRITES`] of one already
/// kept (same mirror family) is passed over, so a sprite's crossovers reach several returns of its
/// pose rather than neighbouring frames of one. Order kept.
#[must_use]
pub fn cap_per_sprite(pairs: &[Pair], t: Thresholds, k: usize) -> Vec<Pair> {
    if k == 0 {
        return pairs.to_vec();
    }
    let cost = |p: &Pair| joint_cost(p.da, p.dc, p.dt, t);
    let mut by_sprite: std::collections::HashMap<usize, Vec<(f64, usize)>> = std::collections::HashMap::new();
    let other = |p: &Pair, s: usize| (if p.a == s { p.b } else { p.a }, p.mirror);
    for (i, p) in pairs.iter().enumerate() {
        let c = cost(p);
        by_sprite.entry(p.a).or_default().push((c, i));
        if p.b != p.a {
            by_sprite.entry(p.b).or_default().push((c, i));
        }
    }
    let mut keep = vec![false; pairs.len()];
    for (&s, list) in &mut by_sprite {
        list.sort_by(|x, y| x.0.total_cmp(&y.0).then(x.1.cmp(&y.1)));
        let mut chosen: Vec<(usize, bool)> = Vec::with_capacity(k);
        for &(_, i) in list.iter() {
            if chosen.len() == k {
                break;
            }
            let (o, m) = other(&pairs[i], s);
            if chosen.iter().any(|&(c, cm)| cm == m && c.abs_diff(o) <= DISTINCT_SPRITES) {
                continue;
            }
            chosen.push((o, m));
            keep[i] = true;
        }
    }
    pairs.iter().zip(keep).filter(|(_, k)| *k).map(|(p, _)| *p).collect()
}

/// Beyond the paper: how similar a pair is on all three counts at once, each dissimilarity as a
/// share of the threshold it must pass: `D_a/T_a + D_c/T_c + D_t/T_t` (Eq. 1, Eq. 2–3, Eq. 4).
#[must_use]
pub fn joint_cost(da: f64, dc: f64, dt: f64, t: Thresholds) -> f64 {
    da / t.aspect.max(1e-12) + dc / t.shape.max(1e-12) + dt / t.colour.max(1e-12)
}

/// [`find_pairs`] before the per-sprite cap.
fn find_uncapped(shapes: &[SpriteShape], opts: &MatchOptions) -> (Vec<Pair>, StageCounts, Calibration) {
    let mut calibration = calibrate(shapes, opts);
    let (pairs, counts, _) = match_at(shapes, opts, calibration.thresholds);
    let want = opts.min_crossovers_per_sprite * shapes.len() as f64;
    let any = [opts.max_aspect, opts.max_shape, opts.max_colour].iter().any(|t| matches!(t, Threshold::Calibrated));
    let steps: Vec<f64> = LOOSEN_STEPS.iter().copied().filter(|&k| k <= opts.max_loosen + 1e-9).collect();
    if !any || calibration.pairs == 0 || (pairs.len() as f64) >= want {
        return (pairs, counts, calibration);
    }
    // Too few: the joint check goes first (the paper's selection), then the thresholds loosen.
    let paper = MatchOptions { max_joint: JOINT_OFF, ..opts.clone() };
    let opts = &paper;
    let (pairs, counts, _) = if calibration.joint < JOINT_OFF { match_at(shapes, opts, calibration.thresholds) } else { (pairs, counts, Vec::new()) };
    calibration.joint = JOINT_OFF;
    let Some(&loosest) = steps.last() else { return (pairs, counts, calibration) };
    if (pairs.len() as f64) >= want {
        return (pairs, counts, calibration);
    }
    let scaled = |k: f64| {
        let t = calibration.thresholds;
        let f = |th: Threshold, v: f64| if matches!(th, Threshold::Calibrated) { v * k } else { v };
        Thresholds { aspect: f(opts.max_aspect, t.aspect), shape: f(opts.max_shape, t.shape), colour: f(opts.max_colour, t.colour) }
    };
    let (_, _, loose) = match_at(shapes, opts, scaled(loosest));
    let k = steps.iter().copied().find(|&k| {
        let t = scaled(k);
        let kept: Vec<Pair> = loose.iter().filter(|p| p.da <= t.aspect && p.dc <= t.shape && p.dt <= t.colour && joint_cost(p.da, p.dc, p.dt, t) <= opts.max_joint).copied().collect();
        local_minima(&kept, t, opts.minima_radius).len() as f64 >= want
    }).unwrap_or(loosest);
    let (pairs, counts, _) = match_at(shapes, opts, scaled(k));
    calibration.thresholds = scaled(k);
    calibration.loosened = k;
    (pairs, counts, calibration)
}

/// The pairs kept (local minima) at thresholds `t`, the stage counts, and every pair that passed
/// all three thresholds before the local-minimum selection.
fn match_at(shapes: &[SpriteShape], opts: &MatchOptions, t: Thresholds) -> (Vec<Pair>, StageCounts, Vec<Pair>) {
    match_among(shapes, opts, t, &|_, _, _| true)
}

/// [`match_at`], over the pairs `(a, b, mirror)` that `allow` lets through only.
fn match_among(shapes: &[SpriteShape], opts: &MatchOptions, t: Thresholds, allow: &(dyn Fn(usize, usize, bool) -> bool + Sync)) -> (Vec<Pair>, StageCounts, Vec<Pair>) {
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
                    if (mirror && !opts.mirrors) || !allow(a, b, mirror) {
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
            let union = (shapes[a].sprite.fine.area + sb.fine.area).saturating_sub(al.overlap).max(1);
            if al.dt > t.colour || (al.overlap as f64) < opts.min_overlap * union as f64 || joint_cost(da, dc, al.dt, t) > opts.max_joint {
                return (true, None);
            }
            let anchor_b = if mirror { Mirror::new(shapes[b].size[0]).point(shapes[b].anchor) } else { shapes[b].anchor };
            let (d, s) = crossover_attributes(shapes[a].size[1], shapes[b].size[1], shapes[a].anchor, anchor_b, &shapes[a].sprite, &al);
            if let Some(max) = opts.max_landmark_distance {
                if landmark_distance(&shapes[a], &shapes[b], mirror, d, s).is_some_and(|dl| dl > max) {
                    return (true, None);
                }
            }
            (true, Some(Pair { a, b, mirror, da, dc, dt: al.dt, d, s }))
        })
        .collect();
    counts.shape = results.iter().filter(|r| r.0).count();
    let pairs: Vec<Pair> = results.into_iter().filter_map(|r| r.1).collect();
    counts.colour = pairs.len();
    let kept = local_minima(&pairs, t, opts.minima_radius);
    counts.minima = kept.len();
    (kept, counts, pairs)
}

/// Landmarks [`landmark_distance`] compares: the nose and the body from the shoulders down (the
/// face's ten others crowd round the nose and would weigh it elevenfold).
const COMPARED_LANDMARKS: [usize; 23] = [0, 11, 12, 13, 14, 15, 16, 17, 18, 19, 20, 21, 22, 23, 24, 25, 26, 27, 28, 29, 30, 31, 32];

/// Fewest landmarks seen (presence above one half) in both sprites for [`landmark_distance`] to
/// judge a pair.
const MIN_COMPARED: usize = 8;

/// Landmarks of the arms and hands ([`landmark_distance`] may read each with its left and right
/// swapped).
const ARM_LANDMARKS: std::ops::RangeInclusive<usize> = 11..=22;

/// Landmarks of the hips, legs and feet (likewise).
const LEG_LANDMARKS: std::ops::RangeInclusive<usize> = 23..=32;

/// Beyond the paper: the mean distance between `a`'s body landmarks and `b`'s (mirrored with left
/// and right swapped when `mirror`, as the build makes a mirrored sprite's) once `b` is placed on
/// `a` as the crossover places it, by [`landmarks_apart`]. `None` when either sprite lacks
/// landmarks or fewer than [`MIN_COMPARED`] are seen in both.
#[must_use]
pub fn landmark_distance(a: &SpriteShape, b: &SpriteShape, mirror: bool, d: [f32; 2], s: f32) -> Option<f64> {
    if !mirror {
        return landmarks_apart(&a.landmarks, a.anchor, a.size[1], &b.landmarks, b.anchor, d, s);
    }
    let flip = Mirror::new(b.size[0]);
    landmarks_apart(&a.landmarks, a.anchor, a.size[1], &flip.landmarks(&b.landmarks), flip.point(b.anchor), d, s)
}

/// Beyond the paper: the mean distance between body landmarks `la` of a sprite `height_a` tall
/// anchored at `anchor_a` and landmarks `lb` of a sprite anchored at `anchor_b`, placed on the
/// first as a crossover places it — point `p` lands on `anchor_a + d + s·(p − anchor_b)` — as a
/// share of `height_a`, the least of the four readings with `lb`'s arms, legs, both or neither
/// taken left for right: the pose model often names a person's left and right limbs the other way
/// round from one frame to the next (seen from behind or side on), which moves nothing on screen.
/// `None` unless both hold all [`LANDMARKS`](crate::core::graph::LANDMARKS) and at least
/// [`MIN_COMPARED`] are seen in both.
#[must_use]
pub fn landmarks_apart(la: &[[f32; 3]], anchor_a: [f32; 2], height_a: u32, lb: &[[f32; 3]], anchor_b: [f32; 2], d: [f32; 2], s: f32) -> Option<f64> {
    use crate::core::graph::LANDMARK_MIRROR;
    let n = crate::core::graph::LANDMARKS;
    if la.len() != n || lb.len() != n {
        return None;
    }
    let placed = |j: usize| [anchor_a[0] + d[0] + s * (lb[j][0] - anchor_b[0]), anchor_a[1] + d[1] + s * (lb[j][1] - anchor_b[1])];
    let reading = |arms: bool, legs: bool| {
        let (mut sum, mut count) = (0.0f64, 0usize);
        for &j in &COMPARED_LANDMARKS {
            let swap = (arms && ARM_LANDMARKS.contains(&j)) || (legs && LEG_LANDMARKS.contains(&j));
            let k = if swap { LANDMARK_MIRROR[j] } else { j };
            let pb = placed(k);
            if la[j][2] > 0.5 && lb[k][2] > 0.5 {
                sum += f64::from((la[j][0] - pb[0]).hypot(la[j][1] - pb[1]));
                count += 1;
            }
        }
        (count >= MIN_COMPARED).then(|| sum / count as f64 / f64::from(height_a.max(1)))
    };
    [(false, false), (true, false), (false, true), (true, true)].into_iter().filter_map(|(arms, legs)| reading(arms, legs)).min_by(f64::total_cmp)
}

/// Keeps pairs whose [`joint_cost`] at thresholds `t` is no larger than that of any similar pair
/// within `radius` sprites on both sides (a `(2·radius + 1)²` window of the pair matrix, same
/// mirror family); ties go to the pair earlier in the matrix. Radius 1 is the 8-neighbourhood.
#[must_use]
pub fn local_minima(pairs: &[Pair], t: Thresholds, radius: usize) -> Vec<Pair> {
    let cost = |p: &Pair| joint_cost(p.da, p.dc, p.dt, t);
    let by: HashMap<(usize, usize, bool), f64> = pairs.iter().map(|p| ((p.a, p.b, p.mirror), cost(p))).collect();
    let r = radius.max(1) as i64;
    pairs
        .iter()
        .filter(|p| {
            let c = cost(p);
            for da in -r..=r {
                for db in -r..=r {
                    if da == 0 && db == 0 {
                        continue;
                    }
                    let (a, b) = (p.a as i64 + da, p.b as i64 + db);
                    if a < 0 || b < 0 {
                        continue;
                    }
                    if let Some(&o) = by.get(&(a as usize, b as usize, p.mirror)) {
                        if o < c || (o == c && (da, db) < (0, 0)) {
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
    /// The cap keeps each sprite's most similar pairs, at different moments, and every pair that
    /// either of its sprites keeps.
    #[test]
    fn the_per_sprite_cap_keeps_the_best_pairs_at_different_moments() {
        let t = Thresholds { aspect: 1.0, shape: 1.0, colour: 1.0 };
        let p = |a: usize, b: usize, dt: f64| Pair { a, b, mirror: false, da: 0.0, dc: 0.0, dt, d: [0.0; 2], s: 1.0 };
        // Sprite 0's pairs: 40 and 41 are one moment (41 the better), 80 and 120 two others, 160
        // the worst; the others' only pairs are with 0 (so they keep them, and keep 160 alive).
        let pairs = [p(0, 40, 0.30), p(0, 41, 0.20), p(0, 80, 0.25), p(0, 120, 0.40), p(0, 160, 0.90)];
        let kept = cap_per_sprite(&pairs, t, 2);
        assert_eq!(kept.len(), 5, "every pair is the best of its other sprite: {kept:?}");
        // Sprite 0 alone: its two best at different moments are 41 and 80 (40 is 41's moment).
        let others_busy: Vec<Pair> = pairs.iter().copied().chain((1..=3).flat_map(|k| [40, 41, 80, 120, 160].map(|b| p(b, b + 200 + 10 * k, 0.01)))).collect();
        let kept: Vec<usize> = cap_per_sprite(&others_busy, t, 2).iter().filter(|q| q.a == 0).map(|q| q.b).collect();
        assert_eq!(kept, [41, 80]);
        assert_eq!(cap_per_sprite(&pairs, t, 0).len(), pairs.len(), "0 keeps all");
    }

    use super::*;
    use crate::build::shape::describe;

    /// A `w`×40 sprite at `frame`: a solid rectangle of grey `shade`.
    fn rect(frame: u32, w: usize, shade: u8) -> SpriteShape {
        let h = 40;
        let rgba: Vec<u8> = (0..w * h).flat_map(|_| [shade, shade, shade, 255]).collect();
        let mask = vec![255u8; w * h];
        let (_, contexts) = describe(&mask, w, h, 48);
        SpriteShape { frame, size: [w as u32, h as u32], anchor: [w as f32 / 2.0, h as f32], contexts, sprite: MatchSprite::new(&rgba, w, h, false), mirrored: MatchSprite::new(&rgba, w, h, true), landmarks: Vec::new() }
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
    fn a_run_no_crossover_reaches_is_joined_by_its_nearest_pair() {
        // A run of 30 frames, and after a gap one of 10 whose figure is lighter: their widths
        // come back, but no pair passes the colour threshold (half the two shades' difference).
        let mut shapes: Vec<SpriteShape> = (0..30).map(|f| rect(f, 12 + f as usize % 15, 100)).collect();
        shapes.extend((40..50).map(|f| rect(f, 14 + (f as usize - 40), 130)));
        let dt = align(&shapes[2].sprite, &shapes[30].sprite, 6).dt;
        let t = Thresholds { aspect: 0.05, shape: 0.5, colour: 0.5 * dt };
        let opts = MatchOptions { mirrors: false, ..MatchOptions::default() };
        let piece = pieces(&shapes, &[], false);
        assert_eq!((piece[29], piece[30], piece[39]), (0, 30, 30), "two runs: {piece:?}");
        let (joins, factor) = join_pairs(&shapes, &opts, t, &[]);
        assert_eq!(joins.len(), 1, "{joins:?}");
        let j = joins[0];
        assert!(j.a < 30 && j.b >= 30, "{j:?}");
        assert_eq!(shapes[j.a].size, shapes[j.b].size, "the nearest pair: the same width");
        assert!((1.9..=2.1).contains(&factor), "twice the colour threshold: ×{factor}");
        assert!(pieces(&shapes, &joins, false).iter().all(|&p| p == 0), "one piece once joined");
        // Nothing to join when the runs are one piece, or joins are off, or too far apart.
        assert!(join_pairs(&shapes, &opts, t, &joins).0.is_empty());
        assert!(join_pairs(&shapes, &MatchOptions { max_join_loosen: 0.0, ..opts.clone() }, t, &[]).0.is_empty());
        assert!(join_pairs(&shapes, &MatchOptions { max_join_loosen: 1.5, ..opts.clone() }, t, &[]).0.is_empty());
        // With mirrors, one join for the run and its mirror image: each sprite, or its mirror,
        // is then in the first run's piece.
        let (mj, _) = join_pairs(&shapes, &MatchOptions { mirrors: true, ..opts.clone() }, t, &[]);
        let pm = pieces(&shapes, &mj, true);
        assert!(mj.len() == 1 && (0..40).all(|a| pm[a] == 0 || pm[40 + a] == 0), "{mj:?} {pm:?}");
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

    /// A 40 px tall figure at `frame`: a red body 8 px wide and, to its right, a blue arm
    /// `arm` px long (a figure seen from one side: its mirror holds the arm to the left).
    fn one_sided(frame: u32, arm: usize) -> SpriteShape {
        let (w, h) = (8 + arm, 40);
        let mut rgba = vec![0u8; w * h * 4];
        for y in 0..h {
            for x in 0..w {
                let c = if x < 8 { Some([200, 40, 40]) } else if (10..15).contains(&y) { Some([40, 40, 200]) } else { None };
                if let Some(c) = c {
                    rgba[(y * w + x) * 4..][..4].copy_from_slice(&[c[0], c[1], c[2], 255]);
                }
            }
        }
        let mask: Vec<u8> = rgba.chunks_exact(4).map(|p| p[3]).collect();
        let (_, contexts) = describe(&mask, w, h, 48);
        SpriteShape { frame, size: [w as u32, h as u32], anchor: [w as f32 / 2.0, h as f32], contexts, sprite: MatchSprite::new(&rgba, w, h, false), mirrored: MatchSprite::new(&rgba, w, h, true), landmarks: Vec::new() }
    }

    /// A figure that holds its arm out to one side but for two moments (frames 10 and 25) when
    /// it is drawn in to a stub: the turns are the pairs of those moments with their mirrors,
    /// chosen within the loosened thresholds only, at different moments, and only where no
    /// similar pair already joins an original to a mirror.
    #[test]
    fn turns_join_the_originals_to_the_mirrors_where_the_figure_is_nearest_its_mirror() {
        let shapes: Vec<SpriteShape> = (0..30).map(|f| one_sided(f, if f == 10 || f == 25 { 2 } else { 14 })).collect();
        let opts = MatchOptions::default();
        let stub = |i: usize| i == 10 || i == 25;
        // Every pair passes thresholds of 10: the nearest are the stubs with the stubs' mirrors.
        let wide = Thresholds { aspect: 10.0, shape: 10.0, colour: 10.0 };
        let (all, factor) = turn_pairs(&shapes, &opts, wide, &[]);
        assert!(!all.is_empty() && all.iter().all(|p| p.mirror), "{all:?}");
        assert_eq!(factor, 1.0, "every turn passes the thresholds themselves");
        let best = all[0];
        assert!(stub(best.a) && stub(best.b), "the nearest turn is not at the stubs: {best:?}");
        // Thresholds the best turn passes only at 1.5 times.
        let t = Thresholds { aspect: 0.05, shape: best.dc / 1.5, colour: best.dt / 1.5 };
        let (turns, factor) = turn_pairs(&shapes, &opts, t, &[]);
        assert!(!turns.is_empty() && turns.iter().all(|p| p.mirror && stub(p.a) && stub(p.b)), "{turns:?}");
        assert!((factor - 1.5).abs() < 0.2, "factor {factor}");
        assert!(turns.iter().all(|p| p.da <= 2.0 * t.aspect && p.dc <= 2.0 * t.shape && p.dt <= 2.0 * t.colour));
        // Different moments: (10, 25′) and (25, 10′) are one (each is the other's mirror twin).
        for (i, p) in turns.iter().enumerate() {
            for q in &turns[..i] {
                assert!(!((p.a == q.a && p.b == q.b) || (p.a == q.b && p.b == q.a)), "one moment twice: {p:?} {q:?}");
            }
        }
        let (one, _) = turn_pairs(&shapes, &MatchOptions { max_turns: 1, ..opts.clone() }, t, &[]);
        assert_eq!(one, turns[..1]);
        // Not loosened far enough, not asked for, or not needed: none.
        assert!(turn_pairs(&shapes, &MatchOptions { max_turn_loosen: 1.25, ..opts.clone() }, t, &[]).0.is_empty());
        assert!(turn_pairs(&shapes, &MatchOptions { max_turns: 0, ..opts.clone() }, t, &[]).0.is_empty());
        assert!(turn_pairs(&shapes, &MatchOptions { mirrors: false, ..opts.clone() }, t, &[]).0.is_empty());
        let joined = Pair { mirror: true, ..best };
        assert_eq!(turn_pairs(&shapes, &opts, t, &[joined]), (Vec::new(), 0.0));
    }

    /// A figure with body landmarks: every one at `x` px from its left, spread down the height.
    fn with_landmarks(mut shape: SpriteShape, x: f32) -> SpriteShape {
        let h = shape.size[1] as f32;
        shape.landmarks = (0..crate::core::graph::LANDMARKS).map(|j| [x, h * (0.05 + 0.025 * j as f32), 0.9]).collect();
        shape
    }

    /// With body landmarks, a pair that Eq. 1–4 like best but whose bodies lie apart (a pop) gives
    /// way to one whose bodies agree; where every pair pops, the figure still turns.
    #[test]
    fn turns_with_landmarks_leave_out_pairs_whose_bodies_lie_apart() {
        let stub = |i: usize| i == 10 || i == 25;
        let figure = |f: u32| one_sided(f, if stub(f as usize) { 2 } else { 14 });
        let wide = Thresholds { aspect: 10.0, shape: 10.0, colour: 10.0 };
        let opts = MatchOptions::default();
        // The stubs' landmarks all down their arm's end (their mirrors' at the other side of the
        // body); the others' down the middle of the body (their mirrors' too). A stub with a
        // mirrored stub pops (9 to 11 px apart as aligned); a stub with another sprite's mirror lies 4.75 px
        // (0.12 of the height) apart, as near as the pose model's one-frame steps.
        let shapes: Vec<SpriteShape> = (0..30).map(|f| with_landmarks(figure(f), if stub(f as usize) { 9.5 } else { 4.0 })).collect();
        let stubs_pop = Pair { a: 10, b: 25, mirror: true, da: 0.0, dc: 0.0, dt: 0.0, d: [0.0; 2], s: 1.0 };
        assert!(pops(&shapes, &stubs_pop));
        let (turns, _) = turn_pairs(&shapes, &opts, wide, &[]);
        assert!(!turns.is_empty(), "no turn");
        for p in &turns {
            assert!(p.mirror && !(stub(p.a) && stub(p.b)), "the stubs turn, though their bodies lie apart: {p:?}");
            assert!(!pops(&shapes, p), "{p:?}");
        }
        // Without landmarks the stubs win (the test above); with landmarks that all pop, too.
        let plain: Vec<SpriteShape> = (0..30).map(figure).collect();
        assert!(turn_pairs(&shapes[..0], &opts, wide, &[]).0.is_empty());
        let (best, _) = turn_pairs(&plain, &opts, wide, &[]);
        assert!(stub(best[0].a) && stub(best[0].b), "{best:?}");
        let all_pop: Vec<SpriteShape> = (0..30).map(|f| { let s = figure(f); let x = s.size[0] as f32 - 0.5; with_landmarks(s, x) }).collect();
        let (turns, _) = turn_pairs(&all_pop, &opts, wide, &[]);
        assert!(!turns.is_empty() && turns.iter().all(|p| pops(&all_pop, p)), "{turns:?}");
        assert!(stub(turns[0].a) && stub(turns[0].b), "all pop: the joint cost decides: {turns:?}");
        // No two turns share a moment: none of one's sprites within DISTINCT_SPRITES of another's.
        let (many, _) = turn_pairs(&shapes, &MatchOptions { max_turns: 8, ..opts.clone() }, wide, &[]);
        for (i, p) in many.iter().enumerate() {
            for q in &many[..i] {
                assert!([q.a, q.b].iter().all(|&x| x.abs_diff(p.a) > DISTINCT_SPRITES && x.abs_diff(p.b) > DISTINCT_SPRITES), "{p:?} {q:?}");
            }
        }
    }

    /// A 40 px tall body 12 px wide leaning across a 20 px wide box (its left side at `y / 5`):
    /// its mirror image leans the other way and overlaps it by half the union.
    fn leaning(frame: u32) -> SpriteShape {
        let (w, h) = (20usize, 40usize);
        let mut rgba = vec![0u8; w * h * 4];
        for y in 0..h {
            for x in y / 5..y / 5 + 12 {
                rgba[(y * w + x) * 4..][..4].copy_from_slice(&[200, 40, 40, 255]);
            }
        }
        let mask: Vec<u8> = rgba.chunks_exact(4).map(|p| p[3]).collect();
        let (_, contexts) = describe(&mask, w, h, 48);
        SpriteShape { frame, size: [w as u32, h as u32], anchor: [w as f32 / 2.0, h as f32], contexts, sprite: MatchSprite::new(&rgba, w, h, false), mirrored: MatchSprite::new(&rgba, w, h, true), landmarks: Vec::new() }
    }

    /// A figure seen at an angle throughout (leaning one way) overlaps its own mirror image by
    /// about half the union, under the overlap floor: the floor gives way as the thresholds do,
    /// so turns still join the two halves.
    #[test]
    fn a_figure_seen_at_an_angle_turns_though_it_overlaps_its_mirror_little() {
        let shapes: Vec<SpriteShape> = (0..30).map(leaning).collect();
        let wide = Thresholds { aspect: 10.0, shape: 10.0, colour: 10.0 };
        // With the floor not loosened (the thresholds not either) nothing passes it.
        let strict = MatchOptions { max_turn_loosen: 1.0, ..MatchOptions::default() };
        assert!(turn_pairs(&shapes, &strict, wide, &[]).0.is_empty());
        let (turns, _) = turn_pairs(&shapes, &MatchOptions::default(), wide, &[]);
        assert!(!turns.is_empty() && turns.iter().all(|p| p.mirror), "{turns:?}");
    }

    #[test]
    fn thresholds_loosen_until_the_clip_has_crossovers() {
        // Widths 12..31 twice, the second time a little lighter: the twins 20 frames apart differ
        // by 1.25 times what three frames of motion cost in Eq. 4, so the calibrated thresholds
        // keep no pair; loosened, the twins are found.
        let shapes: Vec<SpriteShape> = (0..40).map(|f| rect(f, 12 + (f as usize % 20), if f >= 20 { 120 } else { 100 })).collect();
        let strict = MatchOptions { mirrors: false, min_crossovers_per_sprite: 0.0, ..MatchOptions::default() };
        let (pairs, _, cal) = find_pairs(&shapes, &strict);
        assert!(pairs.is_empty() && cal.loosened == 1.0, "{pairs:?}");
        // Local minima keep one pair of the twin diagonal: ask for one per 40 sprites.
        let want = MatchOptions { mirrors: false, min_crossovers_per_sprite: 1.0 / 40.0, ..MatchOptions::default() };
        let (pairs, _, loose) = find_pairs(&shapes, &want);
        assert!(loose.loosened > 1.0 && loose.loosened < MAX_LOOSEN, "{}", loose.loosened);
        assert!(!pairs.is_empty());
        assert!((loose.thresholds.colour / cal.thresholds.colour - loose.loosened).abs() < 1e-9 && (loose.thresholds.aspect / cal.thresholds.aspect - loose.loosened).abs() < 1e-9, "all calibrated thresholds scale together");
        assert!(pairs.iter().all(|p| p.b == p.a + 20 && p.dt <= loose.thresholds.colour), "{pairs:?}");
        // The least factor that reaches the target: one step less keeps none.
        if let Some(k) = LOOSEN_STEPS.iter().copied().rfind(|&k| k < loose.loosened) {
            let (p, _, _) = find_pairs(&shapes, &MatchOptions { max_loosen: k, ..want.clone() });
            assert!(p.is_empty(), "×{k} already gives {p:?}");
        }
        // A joint check that keeps too few is dropped before the thresholds loosen: the same
        // pairs as without it.
        let joint = MatchOptions { max_joint: 0.5, ..want.clone() };
        let (jp, _, jc) = find_pairs(&shapes, &joint);
        assert_eq!((jc.joint, jc.loosened), (JOINT_OFF, loose.loosened));
        assert_eq!(jp, find_pairs(&shapes, &MatchOptions { max_joint: JOINT_OFF, ..want.clone() }).0);
        assert_eq!(loose.joint, JOINT_OFF, "a loosened matching never has the joint check");
        let (_, _, kept) = find_pairs(&shapes, &MatchOptions { min_crossovers_per_sprite: 0.0, ..joint.clone() });
        assert_eq!(kept.joint, 0.5, "not asked for crossovers, it stays");
        // Fixed thresholds are never loosened.
        let fixed = MatchOptions { mirrors: false, max_aspect: Threshold::Fixed(cal.thresholds.aspect), max_shape: Threshold::Fixed(cal.thresholds.shape), max_colour: Threshold::Fixed(cal.thresholds.colour), ..MatchOptions::default() };
        let (p, _, c) = find_pairs(&shapes, &fixed);
        assert!(p.is_empty() && c.loosened == 1.0);
    }

    #[test]
    fn landmark_distance_places_b_on_a_by_d_and_s() {
        use crate::core::graph::{LANDMARKS, LANDMARK_MIRROR};
        // A 40×100 sprite whose landmarks spread over it, seen everywhere.
        let mut a = rect(0, 40, 100);
        a.size = [40, 100];
        a.anchor = [20.0, 100.0];
        a.landmarks = (0..LANDMARKS).map(|j| [5.0 + (j % 6) as f32 * 6.0, 3.0 * j as f32, 0.9]).collect();
        // The same figure in a sprite twice as big and 10 px further right: s = 1/2, d = 0 brings
        // it back exactly.
        let mut b = a.clone();
        b.size = [80, 200];
        b.anchor = [50.0, 200.0];
        b.landmarks = a.landmarks.iter().map(|l| [10.0 + 2.0 * l[0], 2.0 * l[1], l[2]]).collect();
        assert!(landmark_distance(&a, &b, false, [0.0, 0.0], 0.5).unwrap() < 1e-6);
        // Displaced by d: every landmark 5 px off, 0.05 of a's height.
        assert!((landmark_distance(&a, &b, false, [3.0, 4.0], 0.5).unwrap() - 0.05).abs() < 1e-6);
        // The mirror image, compared as a mirror: left and right swap back.
        let mut m = a.clone();
        let flip = Mirror::new(40);
        m.landmarks = (0..LANDMARKS).map(|j| { let l = a.landmarks[LANDMARK_MIRROR[j]]; let p = flip.point([l[0], l[1]]); [p[0], p[1], l[2]] }).collect();
        m.anchor = flip.point(a.anchor);
        assert!(landmark_distance(&a, &m, true, [0.0, 0.0], 1.0).unwrap() < 1e-5);
        // The pose model naming b's left and right arms, legs or both the other way round moves
        // nothing on screen: no distance. A wrist truly moved still counts.
        for (arms, legs) in [(true, false), (false, true), (true, true)] {
            let mut swapped = a.clone();
            for j in 0..LANDMARKS {
                if (arms && ARM_LANDMARKS.contains(&j)) || (legs && LEG_LANDMARKS.contains(&j)) {
                    swapped.landmarks[j] = a.landmarks[LANDMARK_MIRROR[j]];
                }
            }
            assert_ne!(swapped.landmarks, a.landmarks);
            assert!(landmark_distance(&a, &swapped, false, [0.0, 0.0], 1.0).unwrap() < 1e-6, "arms {arms} legs {legs}");
        }
        let mut moved = a.clone();
        moved.landmarks[15][1] += 46.0;
        let one = landmark_distance(&a, &moved, false, [0.0, 0.0], 1.0).unwrap();
        assert!(one > 0.01, "{one}");
        // Too few seen, or none at all: no judgement.
        let mut dim = b.clone();
        for l in &mut dim.landmarks[4..] {
            l[2] = 0.1;
        }
        assert_eq!(landmark_distance(&a, &dim, false, [0.0, 0.0], 0.5), None);
        assert_eq!(landmark_distance(&a, &rect(1, 40, 100), false, [0.0, 0.0], 1.0), None);
        // The check rejects a pair whose wrists differ even though its shapes agree.
        let mut raised = a.clone();
        raised.frame = 30;
        for j in [15, 16, 17, 18, 19, 20, 21, 22] {
            raised.landmarks[j][1] -= 60.0;
        }
        let shapes = vec![a.clone(), raised];
        let on = MatchOptions { mirrors: false, max_landmark_distance: Some(0.1), min_crossovers_per_sprite: 0.0, ..MatchOptions::fixed() };
        let (with, _, _) = find_pairs(&shapes, &on);
        let (without, _, _) = find_pairs(&shapes, &MatchOptions { max_landmark_distance: None, ..on });
        assert_eq!((with.len(), without.len()), (0, 1));
    }
}
