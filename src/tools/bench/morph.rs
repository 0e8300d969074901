//! `bench morph`: the cost of the moving-least-squares warp ([`crate::core::mls`]) on a
//! 300×600 sprite with 40 control points, one thread (issue 13's `warp_ms`, goal ≤ 5 ms).

use crate::core::format::GraphFile;
use crate::core::graph::EdgeKind;
use crate::core::mls::{grid_step, warp_rgba, Kind, Plan};
use crate::core::traversal::{Path as Route, Step};
use glam::Vec2;
use serde::Serialize;

/// The temporal jump between two consecutive output frames (defined in `docs/measurements.md`): the sprites
/// `a` and `b` as placed on screen, compared pixel by pixel on a canvas of canonical units: the
/// mean colour difference over the union of their silhouettes, Eq. (4)'s way (RGB in 0..1, a
/// pixel outside one sprite counting as black, divided by `|A| + |B|`), and the silhouette change
/// `1 − IoU`.
#[must_use]
pub fn jump(g: &GraphFile, a: &Step, b: &Step) -> Option<(f64, f64)> {
    jump_shown(g, a, None, b, None)
}

/// [`jump`] with either sprite's pixels replaced (a morphed sprite, in its node's pixel grid).
#[must_use]
pub fn jump_shown(g: &GraphFile, a: &Step, a_img: Option<&crate::core::graph::SpriteImage>, b: &Step, b_img: Option<&crate::core::graph::SpriteImage>) -> Option<(f64, f64)> {
    let (spa, spb) = (g.sprite(a.node).ok()?, g.sprite(b.node).ok()?);
    let view = |plain: crate::core::format::SpriteRef<'_>, img: Option<&crate::core::graph::SpriteImage>| img.map_or((plain.width, plain.height, plain.rgba.to_vec()), |m| (m.width, m.height, m.rgba.clone()));
    let (va, vb) = (view(spa, a_img), view(spb, b_img));
    let px = |s: &Step, x: f64, y: f64| -> Option<[f32; 3]> {
        let n = &g.nodes()[s.node as usize];
        let v = if std::ptr::eq(s, a) { &va } else { &vb };
        let sp = crate::core::format::SpriteRef { width: v.0, height: v.1, rgba: &v.2 };
        // Canonical (x right, y up) to sprite pixels: the inverse of `traversal::screen`.
        let u = f64::from(n.anchor[0]) + (x - s.position[0]) / s.scale;
        let v = f64::from(n.anchor[1]) - (y - s.position[1]) / s.scale;
        if u < 0.0 || v < 0.0 || u >= f64::from(sp.width) || v >= f64::from(sp.height) {
            return None;
        }
        let i = (v as usize * sp.width as usize + u as usize) * 4;
        (sp.rgba[i + 3] >= 128).then(|| [f32::from(sp.rgba[i]) / 255.0, f32::from(sp.rgba[i + 1]) / 255.0, f32::from(sp.rgba[i + 2]) / 255.0])
    };
    let bounds = |s: &Step| {
        let n = &g.nodes()[s.node as usize];
        let (w, h) = (f64::from(n.bbox.w) * s.scale, f64::from(n.bbox.h) * s.scale);
        let x0 = s.position[0] - f64::from(n.anchor[0]) * s.scale;
        let y1 = s.position[1] + f64::from(n.anchor[1]) * s.scale;
        [x0, y1 - h, x0 + w, y1]
    };
    let (ba, bb) = (bounds(a), bounds(b));
    let (x0, y0, x1, y1) = (ba[0].min(bb[0]).floor(), ba[1].min(bb[1]).floor(), ba[2].max(bb[2]).ceil(), ba[3].max(bb[3]).ceil());
    if !(x1 > x0 && y1 > y0) || (x1 - x0) * (y1 - y0) > 1e8 {
        return None;
    }
    let (mut sum, mut na, mut nb, mut both) = (0.0f64, 0usize, 0usize, 0usize);
    let mut y = y0 + 0.5;
    while y < y1 {
        let mut x = x0 + 0.5;
        while x < x1 {
            let (pa, pb) = (px(a, x, y), px(b, x, y));
            if pa.is_some() || pb.is_some() {
                let (p, q) = (pa.unwrap_or([0.0; 3]), pb.unwrap_or([0.0; 3]));
                sum += f64::from(((p[0] - q[0]).powi(2) + (p[1] - q[1]).powi(2) + (p[2] - q[2]).powi(2)).sqrt());
                na += usize::from(pa.is_some());
                nb += usize::from(pb.is_some());
                both += usize::from(pa.is_some() && pb.is_some());
            }
            x += 1.0;
        }
        y += 1.0;
    }
    let union = (na + nb - both).max(1) as f64;
    Some((sum / (na + nb).max(1) as f64, 1.0 - both as f64 / union))
}

/// The mean [`jump`] over a route's consecutive frames, and over the frames within three after a
/// crossover edge only (`None` when it takes none); with `morph` frames, each frame shows what
/// the plugin shows with `morphFrames` set to it ([`crate::core::morph`]).
#[must_use]
pub fn route_jump(g: &GraphFile, adj: &crate::core::traversal::Adjacency, route: &Route, morph: usize) -> ((f64, f64), Option<(f64, f64)>) {
    let shown: Vec<Option<crate::core::graph::SpriteImage>> = (0..route.len()).map(|k| crate::core::morph::morphed(g, adj, route, k, morph).ok().flatten()).collect();
    let crossed = |k: usize| route[k].edge.is_some_and(|e| g.edges()[e as usize].kind == EdgeKind::Crossover);
    let (mut all, mut cross) = (Vec::new(), Vec::new());
    for k in 1..route.len() {
        if let Some(j) = jump_shown(g, &route[k - 1], shown[k - 1].as_ref(), &route[k], shown[k].as_ref()) {
            all.push(j);
            if (k.saturating_sub(2)..=k).any(|i| i >= 1 && crossed(i)) {
                cross.push(j);
            }
        }
    }
    let mean = |v: &[(f64, f64)]| (v.iter().map(|j| j.0).sum::<f64>() / v.len().max(1) as f64, v.iter().map(|j| j.1).sum::<f64>() / v.len().max(1) as f64);
    (mean(&all), (!cross.is_empty()).then(|| mean(&cross)))
}

/// `bench morph --json`.
#[derive(Debug, Clone, Serialize)]
pub struct MorphBench {
    /// Sprite width.
    pub sprite_width: usize,
    /// Sprite height.
    pub sprite_height: usize,
    /// Control points.
    pub control_points: usize,
    /// Grid spacing of the warp, pixels.
    pub grid_step: usize,
    /// Precomputing the weights and matrices of every grid vertex (once per set of output
    /// control points), rigid, ms (median).
    pub plan_ms: f64,
    /// Mapping the grid for new source control points and filling every output pixel, rigid, ms
    /// (median): the per-frame cost with a plan.
    pub warp_ms: f64,
    /// Plan and warp together, ms: the cost when the output control points change every frame.
    pub plan_and_warp_ms: f64,
    /// Repetitions.
    pub repeat: usize,
    /// With `--graph`: the temporal jump (colour, silhouette change) of the source played back.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub jump_source: Option<[f64; 2]>,
    /// The same over a performance without morphing (a random route with crossovers, as
    /// `bench search --reachable` draws it), all frames.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub jump_cut: Option<[f64; 2]>,
    /// The same over the three frames after each crossover only.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub jump_cut_at_crossovers: Option<[f64; 2]>,
    /// The same route with `morphFrames` 3, all frames.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub jump_morph: Option<[f64; 2]>,
    /// The same over the three frames after each crossover only.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub jump_morph_at_crossovers: Option<[f64; 2]>,
    /// With `--graph` holding in-between sprites (Sec. V): how many.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub inbetween_sprites: Option<usize>,
    /// Transitions between the source's sprites their chains add (two per chain).
    #[serde(skip_serializing_if = "Option::is_none")]
    pub transitions_gained: Option<usize>,
    /// Share of the source's sprites with a crossover edge out.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub share_nodes_with_crossover_before: Option<f64>,
    /// Share of the source's sprites with a crossover edge or an in-between chain out.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub share_nodes_with_crossover_after: Option<f64>,
    /// Making one chain's in-between sprites again from its ends and correspondences (the MLS
    /// warps and the blend, one thread), ms, median over up to 20 chains.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub inbetween_per_pair_ms: Option<f64>,
    /// The temporal jump per frame along the chains, `S_i → I_1 → … → S_j`, mean over chains.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub jump_inbetween: Option<[f64; 2]>,
    /// The jump of cutting straight from `S_i` to `S_j` (placed as the chain's end) instead.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub jump_inbetween_cut: Option<[f64; 2]>,
}

/// One chain of in-between sprites walked from `S_i`: each node placed (position, scale) as the
/// search places it, and the edges taken.
fn walk_chain(g: &GraphFile, from: u32, to: u32) -> Option<(Vec<Step>, Vec<u32>)> {
    let mut steps = vec![Step { node: from, position: [0.0, 0.0], scale: 1.0, edge: None }];
    let mut edges = Vec::new();
    for _ in 0..64 {
        let at = *steps.last()?;
        let step = g.inbetween(at.node).map_or(0, |r| r.step) + 1;
        let (ei, e) = g.edges().iter().enumerate().find(|(_, e)| e.from == at.node && e.kind == EdgeKind::Inbetween && g.inbetween(e.to).map_or(e.to == to, |r| r.from == from && r.to == to && r.step == step))?;
        steps.push(Step { node: e.to, position: [at.position[0] + at.scale * f64::from(e.d[0]), at.position[1] - at.scale * f64::from(e.d[1])], scale: at.scale * f64::from(e.s), edge: Some(ei as u32) });
        edges.push(ei as u32);
        if e.to == to {
            return Some((steps, edges));
        }
    }
    None
}

/// Adds the in-between figures of `g` to `b` (nothing when it has none).
fn with_inbetweens(mut b: MorphBench, g: &GraphFile) -> MorphBench {
    let records = &g.meta().inbetweens;
    if records.is_empty() {
        return b;
    }
    let mut chains: Vec<(u32, u32)> = records.iter().map(|r| (r.from, r.to)).collect();
    chains.sort_unstable();
    chains.dedup();
    let source: Vec<u32> = g.nodes().iter().filter(|n| g.inbetween(n.id).is_none()).map(|n| n.id).collect();
    let with = |kinds: &[EdgeKind]| source.iter().filter(|&&n| g.edges().iter().any(|e| e.from == n && kinds.contains(&e.kind))).count() as f64 / source.len().max(1) as f64;
    b.inbetween_sprites = Some(records.len());
    b.transitions_gained = Some(2 * chains.len());
    b.share_nodes_with_crossover_before = Some(with(&[EdgeKind::Crossover]));
    b.share_nodes_with_crossover_after = Some(with(&[EdgeKind::Crossover, EdgeKind::Inbetween]));
    let (mut along, mut cut, mut ms) = (Vec::new(), Vec::new(), Vec::new());
    for &(from, to) in &chains {
        let Some((steps, edges)) = walk_chain(g, from, to) else { continue };
        let js: Vec<(f64, f64)> = steps.windows(2).filter_map(|w| jump(g, &w[0], &w[1])).collect();
        if !js.is_empty() {
            along.push((js.iter().map(|j| j.0).sum::<f64>() / js.len() as f64, js.iter().map(|j| j.1).sum::<f64>() / js.len() as f64));
        }
        if let (Some(first), Some(last)) = (steps.first(), steps.last()) {
            cut.extend(jump(g, first, last));
        }
        if ms.len() < 20 {
            ms.extend(remake_ms(g, &steps, &edges));
        }
    }
    let mean = |v: &[(f64, f64)]| (!v.is_empty()).then(|| [v.iter().map(|j| j.0).sum::<f64>() / v.len() as f64, v.iter().map(|j| j.1).sum::<f64>() / v.len() as f64]);
    b.jump_inbetween = mean(&along);
    b.jump_inbetween_cut = mean(&cut);
    ms.sort_by(f64::total_cmp);
    b.inbetween_per_pair_ms = ms.get(ms.len() / 2).copied();
    b
}

/// Times making a chain's in-betweens again from its two ends and the correspondences its
/// first and last edges carry.
fn remake_ms(g: &GraphFile, steps: &[Step], edges: &[u32]) -> Option<f64> {
    let (from, to) = (steps.first()?.node, steps.last()?.node);
    let (first, last) = (*edges.first()?, *edges.last()?);
    let (mi, mj) = (g.matches(first as usize), g.matches(last as usize));
    // Point k of the in-betweens: S_i's point mi[k][0], S_j's point mj[k][1].
    let qi: Vec<[f32; 2]> = mi.iter().map(|m| g.points(from).get(usize::from(m[0])).copied()).collect::<Option<_>>()?;
    let qj: Vec<[f32; 2]> = mj.iter().map(|m| g.points(to).get(usize::from(m[1])).copied()).collect::<Option<_>>()?;
    if qi.len() != qj.len() {
        return None;
    }
    let (ni, nj) = (&g.nodes()[from as usize], &g.nodes()[to as usize]);
    let img = |n: u32| g.sprite(n).ok().map(|s| crate::core::graph::SpriteImage { width: s.width, height: s.height, rgba: s.rgba.to_vec() });
    let (si, sj) = (img(from)?, img(to)?);
    // The pair's placement: the end's position and scale along the chain, back in S_i's pixels.
    let end = steps.last()?;
    let d = [end.position[0] as f32, -end.position[1] as f32];
    let k = steps.len() - 2;
    let t = std::time::Instant::now();
    for m in 1..=k {
        let alpha = m as f32 / (k + 1) as f32;
        std::hint::black_box(crate::build::inbetween::interpolate(&si, ni.anchor, &sj, nj.anchor, d, end.scale as f32, &qi, &qj, &[], &[], alpha));
    }
    Some(t.elapsed().as_secs_f64() * 1e3)
}

/// Adds the temporal-jump figures of `g` to `b`: the source (its original sprites in frame order,
/// placed along their sequential edges) and a random route of `frames` frames from the first
/// original sprite with points.
#[must_use]
pub fn with_jumps(mut b: MorphBench, g: &GraphFile, frames: usize) -> MorphBench {
    use crate::core::traversal::{replay, Adjacency, Start};
    let adj = Adjacency::new(g);
    let Some(first) = g.nodes().iter().filter(|n| !n.mirrored).min_by_key(|n| n.source_frame) else { return b };
    let start = Start { node: first.id, position: [0.0, 0.0], scale: 1.0, depth: None };
    // The source: forward sequential edges from the first sprite as far as they go.
    let mut edges = Vec::new();
    let mut node = first.id;
    while let Some(&e) = adj.out(node).iter().find(|&&e| {
        let ed = g.edges()[e as usize];
        let (a, c) = (&g.nodes()[ed.from as usize], &g.nodes()[ed.to as usize]);
        ed.kind == EdgeKind::Sequential && c.source_frame == a.source_frame + 1 && !c.mirrored
    }) {
        edges.push(e);
        node = g.edges()[e as usize].to;
    }
    if let Some(src) = replay(g, &adj, &start, &[], &edges) {
        let (j, _) = route_jump(g, &adj, &src, 0);
        b.jump_source = Some([j.0, j.1]);
    }
    if let Some(route) = crate::tools::bench::search::random_route(g, &adj, first.id, frames, 0x7EAC).and_then(|r| replay(g, &adj, &start, &[], &r)) {
        let (j, x) = route_jump(g, &adj, &route, 0);
        b.jump_cut = Some([j.0, j.1]);
        b.jump_cut_at_crossovers = x.map(|x| [x.0, x.1]);
        let (j, x) = route_jump(g, &adj, &route, 3);
        b.jump_morph = Some([j.0, j.1]);
        b.jump_morph_at_crossovers = x.map(|x| [x.0, x.1]);
    }
    with_inbetweens(b, g)
}

/// Runs the benchmark `repeat` times and reports medians.
#[must_use]
pub fn run(repeat: usize) -> MorphBench {
    let (w, h, n) = (300usize, 600usize, 40usize);
    // A figure-like sprite: an opaque textured capsule.
    let src: Vec<u8> = (0..w * h)
        .flat_map(|i| {
            let (x, y) = ((i % w) as f32, (i / w) as f32);
            let inside = (x - 150.0).abs() < 60.0 + 30.0 * (y / 100.0).sin();
            [(x as u32 % 256) as u8, (y as u32 % 256) as u8, 128, if inside { 255 } else { 0 }]
        })
        .collect();
    // Control points along the body; the source ones bent like a knee and an arm.
    let p: Vec<Vec2> = (0..n).map(|k| Vec2::new(110.0 + 80.0 * ((k % 4) as f32 / 3.0), 20.0 + 560.0 * (k / 4) as f32 / 9.0)).collect();
    let q: Vec<Vec2> = p.iter().map(|v| *v + Vec2::new(25.0 * (v.y / 180.0).sin(), 6.0 * (v.x / 50.0).cos())).collect();
    let step = grid_step(w, h);
    let median = |mut v: Vec<f64>| {
        v.sort_by(f64::total_cmp);
        v[v.len() / 2]
    };
    let time = |f: &dyn Fn()| {
        let t = std::time::Instant::now();
        f();
        t.elapsed().as_secs_f64() * 1e3
    };
    let plan = Plan::new(Kind::Rigid, &p, w, h, step);
    let plan_ms = median((0..repeat.max(1)).map(|_| time(&|| drop(std::hint::black_box(Plan::new(Kind::Rigid, &p, w, h, step))))).collect());
    let warp_ms = median((0..repeat.max(1)).map(|_| time(&|| drop(std::hint::black_box(warp_rgba(&src, w, h, &plan, &q))))).collect());
    MorphBench { sprite_width: w, sprite_height: h, control_points: n, grid_step: step, plan_ms, warp_ms, plan_and_warp_ms: plan_ms + warp_ms, repeat: repeat.max(1), jump_source: None, jump_cut: None, jump_cut_at_crossovers: None, jump_morph: None, jump_morph_at_crossovers: None, inbetween_sprites: None, transitions_gained: None, share_nodes_with_crossover_before: None, share_nodes_with_crossover_after: None, inbetween_per_pair_ms: None, jump_inbetween: None, jump_inbetween_cut: None }
}

#[cfg(test)]
mod tests {
    use super::*;
    use std::sync::Arc;

    #[test]
    fn the_jump_is_zero_for_the_same_placement_and_grows_with_a_shift() {
        let g = GraphFile::from_bytes(Arc::new(crate::core::format::to_bytes(&crate::core::format::tests::sample(4)).unwrap())).unwrap();
        let at = |node: u32, x: f64| Step { node, position: [x, 0.0], scale: 1.0, edge: None };
        let (c, s) = jump(&g, &at(1, 0.0), &at(1, 0.0)).unwrap();
        assert!(c.abs() < 1e-12 && s.abs() < 1e-12, "{c} {s}");
        let (c1, s1) = jump(&g, &at(1, 0.0), &at(1, 2.0)).unwrap();
        let (c2, s2) = jump(&g, &at(1, 0.0), &at(1, 6.0)).unwrap();
        assert!(s1 > 0.0 && s2 > s1 && c2 >= c1, "{s1} {s2} {c1} {c2}");
        // Far apart: no overlap at all, silhouette change 1.
        assert!((jump(&g, &at(1, 0.0), &at(1, 1000.0)).unwrap().1 - 1.0).abs() < 1e-12);
    }
}
