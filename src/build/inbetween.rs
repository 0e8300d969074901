//! In-between sprites (the paper's Sec. V, Fig. 10): for two sprites `S_i`, `S_j` whose shapes
//! are close but not close enough for a crossover (Sec. V's "trade-off between the variety of
//! available motions and frame consistency"), `k` interpolated sprites `I_1 … I_k` are made by
//! moving-least-squares warps ([`crate::core::mls`], similarity, Schaefer et al. 2006 Sec. 2.2)
//! and inserted as nodes joined `S_i → I_1 → … → I_k → S_j` and back, so the search and the
//! overlay treat them as any other sprite.
//!
//! In-between `I_m` lies `α = m / (k + 1)` of the way from `S_i` to `S_j`: placed at `δ = α·d`
//! from `S_i`'s anchor with scale `σ = s^α` (the pair's displacement `d` and scale ratio `s`,
//! Sec. III-C). Its control points are the pair's feature-point correspondences (carried by the
//! alignment, refined by Lucas–Kanade and mapped by Eq. 5 as for a crossover), at
//! `(1 − α)·p_i + α·p_j` in its own pixels; both sprites are warped onto them and blended
//! `(1 − α, α)`. The matte stays solid: where only one warped sprite covers a pixel (its matte at
//! least ½, the other's under), it shows only if that sprite's weight is the larger (at `α = ½`,
//! the nearer end `S_i`) and then with its own matte, so a limb that differs is seen in one place,
//! never as two half-transparent ghosts.
//!
//! Correspondences are dropped, as the paper drops erroneous flow vectors, when the residual
//! motion between the two sprites (once aligned by `d` and `s`) is longer than the tracker's
//! `max_flow`; and when they break the local rigidity: a point whose distances to most of its
//! four nearest neighbours change by more than a factor [`RIGIDITY`] between the sprites.

use crate::build::crossover::{Pair, Thresholds};
use crate::build::tracking::{self, PointOptions};
use crate::build::sprite_store::{sized, SpriteStore};
use crate::build::BuildError;
use crate::core::graph::{BBox, Edge, EdgeKind, InGraph, Inbetween, MotionGraph, Node, SpriteImage, SpriteSource, LANDMARKS};
use crate::core::mirror;
use crate::core::mls::{grid_step, warp_rgba, Kind, Plan};
use glam::Vec2;
use rayon::prelude::*;
use std::collections::HashMap;

/// In-between options (the band itself is [`crate::build::crossover::MatchOptions::inbetween_band`]).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct InbetweenOptions {
    /// Most in-between sprites per pair; a pair at the band's edge gets this many, one just over
    /// the crossover thresholds one.
    pub max_steps: usize,
    /// Fewest correspondences a pair needs to be morphed.
    pub min_points: usize,
}

impl Default for InbetweenOptions {
    fn default() -> Self {
        InbetweenOptions { max_steps: 3, min_points: 4 }
    }
}

/// What inserting in-betweens did.
#[derive(Debug, Clone, Copy, Default, PartialEq, serde::Serialize)]
pub struct InbetweenReport {
    /// Pairs of the looser band offered (each with its mirror-symmetric pair).
    pub candidates: usize,
    /// Chains inserted.
    pub chains: usize,
    /// In-between sprites inserted.
    pub sprites: usize,
    /// Chains left out for too few correspondences.
    pub too_few_points: usize,
    /// New transitions between sprites of the source: two per chain (`S_i → S_j` and back).
    pub transitions_gained: usize,
    /// Seconds spent.
    pub seconds: f64,
}

/// In-betweens for a pair: 1 just over the crossover thresholds, `max_steps` at the band's edge
/// (the pair's worst dissimilarity as a share of its threshold, from 1 to `band`).
#[must_use]
pub fn steps_for(p: &Pair, t: Thresholds, band: f64, max_steps: usize) -> usize {
    let over = (p.da / t.aspect.max(1e-12)).max(p.dc / t.shape.max(1e-12)).max(p.dt / t.colour.max(1e-12));
    let f = ((over - 1.0) / (band - 1.0).max(1e-12)).clamp(0.0, 1.0);
    1 + (f * (max_steps.max(1) - 1) as f64).round() as usize
}

pub use crate::core::morph::{rigid, RIGIDITY};

/// One end of a morph: a sprite, its anchor, and where it stands relative to `S_i` (its anchor at
/// `S_i`'s anchor plus `offset`, one of its pixels spanning `scale` of `S_i`'s).
struct End<'a> {
    sprite: &'a SpriteImage,
    anchor: Vec2,
    offset: Vec2,
    scale: f32,
}

impl End<'_> {
    /// A point of this sprite, relative to `S_i`'s anchor, in `S_i`'s pixels.
    fn in_i(&self, p: Vec2) -> Vec2 {
        self.offset + self.scale * (p - self.anchor)
    }
}

/// One in-between sprite: its image, anchor, feature points and landmarks.
#[derive(Debug, Clone)]
pub struct Interpolated {
    /// The image.
    pub sprite: SpriteImage,
    /// Its anchor, in its pixels.
    pub anchor: [f32; 2],
    /// Its feature points, one per correspondence used, in order.
    pub points: Vec<[f32; 2]>,
    /// Its body landmarks (both ends' interpolated), or empty.
    pub landmarks: Vec<[f32; 3]>,
}

/// The in-between `α` of the way from `S_i` (`si`, anchor `ai`) to `S_j` (`sj`, `aj`, placed on
/// `S_i` by `d` and `s`), warped onto the interpolated correspondences `qi[k] ↔ qj[k]`; landmarks
/// `li`, `lj` interpolated when both have them. Returns `None` when fewer than two distinct
/// control points remain.
#[allow(clippy::too_many_arguments)]
#[must_use]
pub fn interpolate(si: &SpriteImage, ai: [f32; 2], sj: &SpriteImage, aj: [f32; 2], d: [f32; 2], s: f32, qi: &[[f32; 2]], qj: &[[f32; 2]], li: &[[f32; 3]], lj: &[[f32; 3]], alpha: f32) -> Option<Interpolated> {
    let (a, b) = (End { sprite: si, anchor: Vec2::from(ai), offset: Vec2::ZERO, scale: 1.0 }, End { sprite: sj, anchor: Vec2::from(aj), offset: Vec2::from(d), scale: s });
    // I's pixels relative to its anchor: (x − δ) / σ, x relative to S_i's anchor in S_i's pixels.
    let (delta, sigma) = (Vec2::from(d) * alpha, s.powf(alpha));
    let to_i = |x: Vec2| (x - delta) / sigma;
    let corners = |e: &End<'_>| {
        let (w, h) = (e.sprite.width as f32, e.sprite.height as f32);
        [Vec2::ZERO, Vec2::new(w, 0.0), Vec2::new(0.0, h), Vec2::new(w, h)].map(|c| to_i(e.in_i(c)))
    };
    let all: Vec<Vec2> = corners(&a).into_iter().chain(corners(&b)).collect();
    let (lo, hi) = all.iter().fold((Vec2::splat(f32::INFINITY), Vec2::splat(f32::NEG_INFINITY)), |(lo, hi), &c| (lo.min(c), hi.max(c)));
    let margin = 2.0;
    let anchor = -lo + Vec2::splat(margin);
    let (w, h) = (((hi - lo).x + 2.0 * margin).ceil() as usize, ((hi - lo).y + 2.0 * margin).ceil() as usize);
    if w == 0 || h == 0 || w > 8192 || h > 8192 {
        return None;
    }
    let (mut targets, mut from_a, mut from_b) = (Vec::new(), Vec::new(), Vec::new());
    for (p, q) in qi.iter().zip(qj) {
        let t = anchor + to_i(a.in_i(Vec2::from(*p))) * (1.0 - alpha) + to_i(b.in_i(Vec2::from(*q))) * alpha;
        if targets.iter().any(|u: &Vec2| (*u - t).length_squared() < 0.25) {
            continue;
        }
        targets.push(t);
        from_a.push(Vec2::from(*p));
        from_b.push(Vec2::from(*q));
    }
    if targets.len() < 2 {
        return None;
    }
    let plan = Plan::new(Kind::Similarity, &targets, w, h, grid_step(w, h));
    let wa = warp_rgba(&si.rgba, si.width as usize, si.height as usize, &plan, &from_a);
    let wb = warp_rgba(&sj.rgba, sj.width as usize, sj.height as usize, &plan, &from_b);
    let rgba = crate::core::morph::blend(&wa, &wb, alpha);
    let landmarks = if li.len() == LANDMARKS && lj.len() == LANDMARKS {
        li.iter().zip(lj).map(|(p, q)| { let t = anchor + to_i(a.in_i(Vec2::new(p[0], p[1]))) * (1.0 - alpha) + to_i(b.in_i(Vec2::new(q[0], q[1]))) * alpha; [t.x, t.y, p[2].min(q[2])] }).collect()
    } else {
        Vec::new()
    };
    Some(Interpolated { sprite: SpriteImage { width: w as u32, height: h as u32, rgba }, anchor: anchor.into(), points: targets.iter().map(|t| [t.x, t.y]).collect(), landmarks })
}

/// A chain ready to insert: the in-betweens from node `from` to node `to`, with the pair's
/// placement and the correspondences used (`[k_from, k_to]`, in the order of each in-between's
/// points).
struct Chain {
    from: u32,
    to: u32,
    d: [f32; 2],
    s: f32,
    used: Vec<[u16; 2]>,
    steps: Vec<Interpolated>,
}

/// Makes the chain between nodes `i` and `j` (`S_j` placed on `S_i` by `d`, `s`) with `k`
/// in-betweens, or says why not.
fn chain(g: &MotionGraph, source: &dyn SpriteSource, i: u32, j: u32, d: [f32; 2], s: f32, k: usize, o: &InbetweenOptions, po: &PointOptions) -> Result<Option<Chain>, BuildError> {
    let (ni, nj) = (&g.nodes[i as usize], &g.nodes[j as usize]);
    let read = |n: u32| source.sprite(g, n as usize).map_err(|cause| BuildError::SpriteStore { what: format!("reading sprite {n} back"), cause });
    let (si, sj) = (read(i)?, read(j)?);
    let (si, sj) = (&*si, &*sj);
    let m = tracking::across(g, i as usize, j as usize, d, s, &tracking::grey(si)?, &tracking::grey(sj)?, po)?;
    let (pi, pj) = (&g.points[i as usize], &g.points[j as usize]);
    let end_j = End { sprite: sj, anchor: Vec2::from(nj.anchor), offset: Vec2::from(d), scale: s };
    let pj_in_i: Vec<[f32; 2]> = pj.iter().map(|p| (Vec2::from(ni.anchor) + end_j.in_i(Vec2::from(*p))).into()).collect();
    let used = rigid(pi, &pj_in_i, &m, po.max_flow);
    if used.len() < o.min_points {
        return Ok(None);
    }
    let qi: Vec<[f32; 2]> = used.iter().map(|c| pi[usize::from(c[0])]).collect();
    let qj: Vec<[f32; 2]> = used.iter().map(|c| pj[usize::from(c[1])]).collect();
    let (li, lj) = (g.landmarks.get(i as usize).map_or(&[][..], Vec::as_slice), g.landmarks.get(j as usize).map_or(&[][..], Vec::as_slice));
    let mut steps = Vec::with_capacity(k);
    for step in 1..=k {
        let alpha = step as f32 / (k + 1) as f32;
        let Some(x) = interpolate(si, ni.anchor, sj, nj.anchor, d, s, &qi, &qj, li, lj, alpha) else { return Ok(None) };
        // Every in-between must carry every correspondence, so the chain's edges map one to one.
        if x.points.len() != used.len() {
            return Ok(None);
        }
        steps.push(x);
    }
    Ok(Some(Chain { from: i, to: j, d, s, used, steps }))
}

/// Appends a chain's nodes and edges (both ways) to the graph; with a `store`, the in-between
/// sprites' pixels go into it and the graph keeps their sizes.
fn insert(g: &mut MotionGraph, c: Chain, store: Option<&mut SpriteStore>) -> Result<(), BuildError> {
    let mut store = store;
    let k = c.steps.len();
    let base = g.nodes.len() as u32;
    let ni = g.nodes[c.from as usize];
    let has_landmarks = !g.landmarks.is_empty();
    for (m, x) in c.steps.iter().enumerate() {
        let alpha = (m + 1) as f32 / (k + 1) as f32;
        let (delta, sigma) = ([c.d[0] * alpha, c.d[1] * alpha], c.s.powf(alpha));
        // The box in the source frame: S_i's, moved and scaled as the in-between is placed.
        let x0 = ni.bbox.x as f32 + ni.anchor[0] + delta[0] - sigma * x.anchor[0];
        let y0 = ni.bbox.y as f32 + ni.anchor[1] + delta[1] - sigma * x.anchor[1];
        let id = base + m as u32;
        g.nodes.push(Node { id, source_frame: ni.source_frame, mirrored: ni.mirrored, bbox: BBox { x: x0.round() as i32, y: y0.round() as i32, w: x.sprite.width, h: x.sprite.height }, anchor: x.anchor });
        match store.as_deref_mut() {
            Some(st) => {
                st.put_node(id, &x.sprite).map_err(|cause| BuildError::SpriteStore { what: format!("keeping in-between sprite {id}"), cause })?;
                g.sprites.push(sized(&x.sprite));
            }
            None => g.sprites.push(x.sprite.clone()),
        }
        g.points.push(x.points.clone());
        if has_landmarks {
            g.landmarks.push(x.landmarks.clone());
        }
        g.meta.inbetweens.push(Inbetween { node: id, from: c.from, to: c.to, step: (m + 1) as u16, steps: k as u16 });
    }
    // The chain S_i = N_0, I_1 … I_k, N_{k+1} = S_j; N_m at δ_m = α_m·d with scale σ_m = s^α_m.
    let node = |m: usize| if m == 0 { c.from } else if m == k + 1 { c.to } else { base + (m - 1) as u32 };
    let place = |m: usize| { let a = m as f32 / (k + 1) as f32; ([c.d[0] * a, c.d[1] * a], c.s.powf(a)) };
    let ids = |m: usize, side: usize| -> Vec<u16> { if m == 0 || m == k + 1 { c.used.iter().map(|u| u[side]).collect() } else { (0..c.used.len() as u16).collect() } };
    for m in 0..=k {
        let ((d0, s0), (d1, s1)) = (place(m), place(m + 1));
        let step_d = [(d1[0] - d0[0]) / s0, (d1[1] - d0[1]) / s0];
        let step_s = s1 / s0;
        let (ka, kb) = (ids(m, 0), ids(m + 1, 1));
        let pairs: Vec<[u16; 2]> = ka.iter().zip(&kb).map(|(&x, &y)| [x, y]).collect();
        g.edges.push(Edge { from: node(m), to: node(m + 1), kind: EdgeKind::Inbetween, d: step_d, s: step_s });
        g.matches.push(pairs.clone());
        g.edges.push(Edge { from: node(m + 1), to: node(m), kind: EdgeKind::Inbetween, d: [-step_d[0] / step_s, -step_d[1] / step_s], s: 1.0 / step_s });
        g.matches.push(pairs.iter().map(|p| [p[1], p[0]]).collect());
    }
    Ok(())
}

/// Inserts the in-betweens of the looser band's `pairs` (original sprite indices into `frames`,
/// the cut sprites' source frames) into a built graph that carries feature points: each pair and
/// (with mirrors) its mirror-symmetric pair gets a chain when both its sprites survived the prune
/// and enough correspondences pass ([`rigid`]). `t` and `band` are the thresholds and the band
/// factor the pairs were found with.
///
/// # Errors
/// OpenCV failures while refining correspondences.
#[allow(clippy::too_many_arguments)]
pub fn add_inbetweens(g: &mut MotionGraph, pairs: &[Pair], frames: &[u32], t: Thresholds, band: f64, mirrors: bool, o: &InbetweenOptions, po: &PointOptions, store: Option<&mut SpriteStore>) -> Result<InbetweenReport, BuildError> {
    let t0 = std::time::Instant::now();
    let mut report = InbetweenReport { candidates: pairs.len(), ..InbetweenReport::default() };
    if pairs.is_empty() || g.points.len() != g.nodes.len() {
        return Ok(report);
    }
    let node_of: HashMap<(u32, bool), u32> = g.nodes.iter().map(|n| ((n.source_frame, n.mirrored), n.id)).collect();
    let mut jobs = Vec::new();
    for p in pairs {
        let (fa, fb) = (frames[p.a], frames[p.b]);
        let k = steps_for(p, t, band, o.max_steps);
        jobs.push(((fa, false), (fb, p.mirror), p.d, p.s, k));
        if mirrors {
            jobs.push(((fa, true), (fb, !p.mirror), mirror::displacement(p.d), p.s, k));
        }
    }
    let mut store = store;
    let made: Vec<Result<Option<Chain>, BuildError>> = {
        let g: &MotionGraph = g;
        let source: &dyn SpriteSource = match store.as_deref() {
            Some(st) => st,
            None => &InGraph,
        };
        jobs.par_iter()
            .map(|&(a, b, d, s, k)| match (node_of.get(&a), node_of.get(&b)) {
                (Some(&i), Some(&j)) => chain(g, source, i, j, d, s, k, o, po),
                _ => Ok(None),
            })
            .collect()
    };
    for (c, job) in made.into_iter().zip(&jobs) {
        match c? {
            Some(c) => {
                report.chains += 1;
                report.sprites += c.steps.len();
                report.transitions_gained += 2;
                insert(g, c, store.as_deref_mut())?;
            }
            None if node_of.contains_key(&job.0) && node_of.contains_key(&job.1) => report.too_few_points += 1,
            None => {}
        }
    }
    report.seconds = t0.elapsed().as_secs_f64();
    Ok(report)
}

#[cfg(test)]
mod tests {
    use super::*;

    /// A `w × h` sprite: a solid upright bar of colour `c`, `bar` pixels wide, centred at `cx`.
    fn bar(w: u32, h: u32, cx: f32, bar: f32, c: [u8; 3]) -> SpriteImage {
        let rgba = (0..h).flat_map(|_| (0..w).flat_map(move |x| if ((x as f32 + 0.5) - cx).abs() <= bar / 2.0 { [c[0], c[1], c[2], 255] } else { [0, 0, 0, 0] })).collect();
        SpriteImage { width: w, height: h, rgba }
    }

    fn cover_columns(s: &SpriteImage) -> Vec<u32> {
        (0..s.width).filter(|&x| (0..s.height).any(|y| s.rgba[((y * s.width + x) * 4 + 3) as usize] > 127)).collect()
    }

    #[test]
    fn the_in_between_lies_between_its_ends_and_stays_solid() {
        // S_i a red bar at x = 10, S_j a blue bar at x = 30 of a 40-wide box, the same points moved
        // 20 px right: halfway, one purple bar at x = 20, fully opaque, no ghost at 10 or 30.
        let (si, sj) = (bar(40, 60, 10.0, 6.0, [220, 20, 20]), bar(40, 60, 30.0, 6.0, [20, 20, 220]));
        let qi = [[8.0, 5.0], [12.0, 5.0], [8.0, 55.0], [12.0, 55.0], [10.0, 30.0]];
        let qj: Vec<[f32; 2]> = qi.iter().map(|p| [p[0] + 20.0, p[1]]).collect();
        let x = interpolate(&si, [20.0, 60.0], &sj, [20.0, 60.0], [0.0, 0.0], 1.0, &qi, &qj, &[], &[], 0.5).unwrap();
        let cols = cover_columns(&x.sprite);
        let centre = cols.iter().sum::<u32>() as f32 / cols.len() as f32 - (x.anchor[0] - 20.0);
        assert!((centre - 20.0).abs() < 1.5, "bar at {centre}, columns {cols:?}");
        assert!(cols.len() <= 8, "one bar, not two: {cols:?}");
        let mid = ((30 * x.sprite.width + cols[cols.len() / 2]) * 4) as usize;
        let px = &x.sprite.rgba[mid..mid + 4];
        assert_eq!(px[3], 255);
        assert!(px[0] > 90 && px[2] > 90, "blended colour {px:?}");
        // A third of the way: the bar a third of the way, redder.
        let y = interpolate(&si, [20.0, 60.0], &sj, [20.0, 60.0], [0.0, 0.0], 1.0, &qi, &qj, &[], &[], 1.0 / 3.0).unwrap();
        let cols = cover_columns(&y.sprite);
        let centre = cols.iter().sum::<u32>() as f32 / cols.len() as f32 - (y.anchor[0] - 20.0);
        assert!((centre - 16.67).abs() < 1.5, "bar at {centre}");
    }

    #[test]
    fn the_in_between_keeps_the_size_between_the_ends() {
        // S_j the same bar at twice the resolution (s = 0.5: one S_j pixel spans half an S_i
        // pixel): the in-between's height in S_i's pixels stays that of the bar.
        let si = bar(20, 60, 10.0, 6.0, [200, 200, 200]);
        let sj = bar(40, 120, 20.0, 12.0, [200, 200, 200]);
        let qi = [[8.0, 5.0], [12.0, 5.0], [8.0, 55.0], [12.0, 55.0]];
        let qj: Vec<[f32; 2]> = qi.iter().map(|p| [p[0] * 2.0, p[1] * 2.0]).collect();
        let x = interpolate(&si, [10.0, 60.0], &sj, [20.0, 120.0], [0.0, 0.0], 0.5, &qi, &qj, &[], &[], 0.5).unwrap();
        let rows = (0..x.sprite.height).filter(|&y| (0..x.sprite.width).any(|c| x.sprite.rgba[((y * x.sprite.width + c) * 4 + 3) as usize] > 127)).count() as f32;
        // σ = 0.5^0.5: 60 S_i pixels are 60 / σ ≈ 84.9 of the in-between's.
        assert!((rows - 60.0 / 0.5f32.sqrt()).abs() < 3.0, "{rows} rows");
    }

    #[test]
    fn a_point_that_breaks_the_local_rigidity_is_dropped() {
        let pi: Vec<[f32; 2]> = (0..6).map(|k| [10.0 * k as f32, 0.0]).collect();
        let mut pj = pi.clone();
        pj[3] = [30.0, 25.0];
        let m: Vec<[u16; 2]> = (0..6).map(|k| [k, k]).collect();
        let kept = rigid(&pi, &pj, &m, 30.0);
        assert!(!kept.contains(&[3, 3]) && kept.len() == 5, "{kept:?}");
        // A flow longer than the limit goes too.
        assert_eq!(rigid(&pi, &pj, &m, 20.0).len(), 5);
        pj[0] = [0.0, 40.0];
        assert!(!rigid(&pi, &pj, &m, 30.0).contains(&[0, 0]));
    }

    #[test]
    fn the_band_sets_the_number_of_in_betweens() {
        let t = Thresholds { aspect: 0.1, shape: 0.1, colour: 0.1 };
        let p = |x: f64| Pair { a: 0, b: 20, mirror: false, da: 0.05, dc: x, dt: 0.05, d: [0.0, 0.0], s: 1.0 };
        assert_eq!(steps_for(&p(0.101), t, 1.5, 3), 1);
        assert_eq!(steps_for(&p(0.125), t, 1.5, 3), 2);
        assert_eq!(steps_for(&p(0.15), t, 1.5, 3), 3);
    }
}
