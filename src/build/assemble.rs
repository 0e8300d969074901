//! Assembling the 2D motion graph from the cut sprites (Sec. III-B, III-C): nodes for every sprite
//! and its mirror image, sequential edges both ways between temporally adjacent frames, crossover
//! edges from each similar pair `(S_i, S_j)` to the sequential neighbours of the other sprite (never
//! `S_i` to `S_j` itself), then dead ends pruned by keeping the largest strongly connected component
//! and, when no edge joins it to its mirror image, that mirror image as a second component.
//! Beyond the paper, where no similar pair joins an original to a mirror, the nearest such pairs
//! are added as crossovers that turn the figure round ([`turn_pairs`]), so one component holds
//! both directions.
//!
//! Displacements are of the anchor, in source pixels with y down; sequential `s = 1`; crossover
//! `s_{i,j} = h_i / h_j` (Sec. III-C).

use crate::build::align::MatchSprite;
use crate::build::crossover::{find_pairs, join_pairs, turn_pairs, near_pairs, Calibration, MatchOptions, Pair, SpriteShape, StageCounts, Threshold};
use crate::core::graph::{BBox, Edge, EdgeKind, GraphMeta, MotionGraph, Node, SpriteImage};
use crate::build::shape::describe;
use crate::build::stats::scc_sizes;
use crate::core::mirror::{self, Mirror};
use rayon::prelude::*;
use std::collections::{HashMap, HashSet};

/// Contour points per sprite for the shape contexts.
pub const CONTOUR_POINTS: usize = 96;

/// One cut-out sprite: its source frame, box in the frame, and RGBA8 straight-alpha pixels.
#[derive(Debug, Clone, PartialEq)]
pub struct SpriteCut {
    /// Source frame.
    pub frame: u32,
    /// Box in the frame.
    pub bbox: BBox,
    /// `bbox.w × bbox.h × 4` bytes.
    pub rgba: Vec<u8>,
    /// The 33 body landmarks `[x, y, presence]` in sprite pixels, when the learned segmenter's
    /// pose model saw the person; else empty.
    pub landmarks: Vec<[f32; 3]>,
}

impl SpriteCut {
    /// The anchor: bottom centre of the box, in sprite pixels.
    #[must_use]
    pub fn anchor(&self) -> [f32; 2] {
        [self.bbox.w as f32 / 2.0, self.bbox.h as f32]
    }
}

/// What assembling found.
#[derive(Debug, Clone)]
pub struct AssembleReport {
    /// Per-stage pair counts.
    pub counts: StageCounts,
    /// The thresholds used and how many sprite pairs calibrated them.
    pub calibration: Calibration,
    /// The similar pairs kept (original indices).
    pub pairs: Vec<Pair>,
    /// The pairs of the looser band (original indices) that in-between sprites may join
    /// ([`crate::build::crossover::near_pairs`]; empty unless
    /// [`MatchOptions::inbetween_band`] is set).
    pub near_pairs: Vec<Pair>,
    /// Nodes before pruning.
    pub nodes_before_prune: usize,
    /// Nodes removed by the largest-SCC prune.
    pub pruned_nodes: usize,
    /// Edges removed with them.
    pub pruned_edges: usize,
    /// Nodes kept as the mirror image of the largest strongly connected component, where no edge
    /// joins the two (a figure seen from one side only never turns into its mirror); 0 when the
    /// mirrors lie in the largest component itself or there are none.
    pub mirror_component: usize,
    /// Of [`AssembleReport::pairs`], those that turn the figure into its mirror image where no
    /// other pair did ([`crate::build::crossover::turn_pairs`]), the last ones.
    pub turns: usize,
    /// The factor over the crossovers' thresholds the loosest turn needed (0: no turns).
    pub turn_loosened: f64,
    /// Of [`AssembleReport::pairs`], those that join a run of sprites the prune would have dropped
    /// to the rest ([`crate::build::crossover::join_pairs`]), after the turns.
    pub joins: usize,
    /// The factor over the crossovers' thresholds the loosest join needed (0: no joins).
    pub join_loosened: f64,
}

/// The matcher's description of each cut.
#[must_use]
pub fn shapes(cuts: &[SpriteCut]) -> Vec<SpriteShape> {
    cuts.par_iter().map(|c| shape_of(c, &c.rgba)).collect()
}

/// The matcher's description of one cut whose pixels are `rgba`.
#[must_use]
pub fn shape_of(c: &SpriteCut, rgba: &[u8]) -> SpriteShape {
    let (w, h) = (c.bbox.w as usize, c.bbox.h as usize);
    let mask: Vec<u8> = rgba.chunks_exact(4).map(|p| if p[3] >= 128 { 255 } else { 0 }).collect();
    let (_, contexts) = describe(&mask, w, h, CONTOUR_POINTS);
    SpriteShape {
        frame: c.frame,
        size: [c.bbox.w, c.bbox.h],
        anchor: c.anchor(),
        contexts,
        sprite: MatchSprite::new(rgba, w, h, false),
        mirrored: MatchSprite::new(rgba, w, h, true),
        landmarks: c.landmarks.clone(),
    }
}

/// Builds the graph, its sprites' pixels in it (each cut's, and each mirror's flipped).
/// `frame_width` is the source width (mirrored boxes are mirrored about it).
#[must_use]
pub fn assemble(cuts: &[SpriteCut], frame_width: u32, opts: &MatchOptions, meta: GraphMeta) -> (MotionGraph, AssembleReport) {
    let (mut graph, report) = assemble_graph(cuts, shapes(cuts), frame_width, opts, meta);
    let cut_of: HashMap<u32, &SpriteCut> = cuts.iter().map(|c| (c.frame, c)).collect();
    for (n, s) in graph.nodes.iter().zip(&mut graph.sprites) {
        if let Some(c) = cut_of.get(&n.source_frame) {
            s.rgba = if n.mirrored { Mirror::new(c.bbox.w).image(&c.rgba, 4) } else { c.rgba.clone() };
        }
    }
    (graph, report)
}

/// Builds the graph from the cuts and their [`shapes`] (`shp[i]` cut `i`'s), its sprites
/// carrying their sizes only: the pixels are kept elsewhere while a clip is built
/// ([`crate::build::sprite_store`]), and a mirror's are its original's flipped.
#[must_use]
pub fn assemble_graph(cuts: &[SpriteCut], shp: Vec<SpriteShape>, frame_width: u32, opts: &MatchOptions, mut meta: GraphMeta) -> (MotionGraph, AssembleReport) {
    let n = cuts.len();
    assert_eq!(shp.len(), n, "one shape per cut");
    let total = if opts.mirrors { 2 * n } else { n };
    let mut nodes = Vec::with_capacity(total);
    let mut sprites = Vec::with_capacity(total);
    for (i, c) in cuts.iter().enumerate() {
        nodes.push(Node { id: i as u32, source_frame: c.frame, mirrored: false, bbox: c.bbox, anchor: c.anchor() });
        sprites.push(SpriteImage { width: c.bbox.w, height: c.bbox.h, rgba: Vec::new() });
    }
    if opts.mirrors {
        for (i, c) in cuts.iter().enumerate() {
            // The sprite flips within its box, the box within the frame (one convention, core::mirror).
            let (in_sprite, in_frame) = (Mirror::new(c.bbox.w), Mirror::new(frame_width));
            let b = BBox { x: in_frame.box_x(c.bbox.x, c.bbox.w), ..c.bbox };
            nodes.push(Node { id: (n + i) as u32, source_frame: c.frame, mirrored: true, bbox: b, anchor: in_sprite.point(c.anchor()) });
            sprites.push(SpriteImage { width: c.bbox.w, height: c.bbox.h, rgba: Vec::new() });
        }
    }

    // Sequential edges, both ways, between temporally adjacent frames.
    let mut edges = Vec::new();
    let mut seen = HashSet::new();
    let mut seq: HashMap<u32, Vec<(u32, [f32; 2])>> = HashMap::new();
    let global = |c: &SpriteCut| [c.bbox.x as f32 + c.anchor()[0], c.bbox.y as f32 + c.anchor()[1]];
    for k in 0..n.saturating_sub(1) {
        if cuts[k + 1].frame != cuts[k].frame + 1 {
            continue;
        }
        let (a, b) = (global(&cuts[k]), global(&cuts[k + 1]));
        let d = [b[0] - a[0], b[1] - a[1]];
        let mut add = |from: u32, to: u32, d: [f32; 2], edges: &mut Vec<Edge>| {
            if seen.insert((from, to)) {
                edges.push(Edge { from, to, kind: EdgeKind::Sequential, d, s: 1.0 });
                seq.entry(from).or_default().push((to, d));
            }
        };
        add(k as u32, k as u32 + 1, d, &mut edges);
        add(k as u32 + 1, k as u32, [-d[0], -d[1]], &mut edges);
        if opts.mirrors {
            let (ma, mb) = ((n + k) as u32, (n + k + 1) as u32);
            add(ma, mb, mirror::displacement(d), &mut edges);
            add(mb, ma, mirror::displacement([-d[0], -d[1]]), &mut edges);
        }
    }

    // Crossover edges.
    let (pairs, counts, calibration) = find_pairs(&shp, opts);
    let near_pairs = near_pairs(&shp, opts, calibration.thresholds, &pairs);
    let (turns, turn_loosened) = turn_pairs(&shp, opts, calibration.thresholds, &pairs);
    let turn_count = turns.len();
    let mut pairs = pairs;
    pairs.extend(turns);
    if turn_count > 0 {
        meta.params.insert("turns".to_string(), turn_count.to_string());
        meta.params.insert("turn_loosened".to_string(), format!("{turn_loosened:.3}"));
    }
    let (joins, join_loosened) = join_pairs(&shp, opts, calibration.thresholds, &pairs);
    let join_count = joins.len();
    pairs.extend(joins);
    if join_count > 0 {
        meta.params.insert("joins".to_string(), join_count.to_string());
        meta.params.insert("join_loosened".to_string(), format!("{join_loosened:.3}"));
    }
    record_thresholds(&mut meta, opts, &calibration);
    let mut joins: Vec<(u32, u32, [f32; 2], f32)> = Vec::new();
    for p in &pairs {
        let (a, b) = (p.a as u32, p.b as u32);
        let bn = if p.mirror { n as u32 + b } else { b };
        joins.push((a, bn, p.d, p.s));
        if opts.mirrors {
            // The mirror-symmetric pair: a′ with b′ (or a′ with b), displacement mirrored.
            let an = n as u32 + a;
            let bm = if p.mirror { b } else { n as u32 + b };
            joins.push((an, bm, mirror::displacement(p.d), p.s));
        }
    }
    for (i, j, d_ij, s_ij) in joins {
        let d_ji = [-d_ij[0] / s_ij, -d_ij[1] / s_ij];
        let s_ji = 1.0 / s_ij;
        for (from, via, d0, s0) in [(i, j, d_ij, s_ij), (j, i, d_ji, s_ji)] {
            for &(to, dseq) in seq.get(&via).map(Vec::as_slice).unwrap_or(&[]) {
                if to == from || !seen.insert((from, to)) {
                    continue;
                }
                edges.push(Edge { from, to, kind: EdgeKind::Crossover, d: [d0[0] + s0 * dseq[0], d0[1] + s0 * dseq[1]], s: s0 });
            }
        }
    }

    let mut report = AssembleReport { counts, calibration, pairs, near_pairs, nodes_before_prune: nodes.len(), pruned_nodes: 0, pruned_edges: 0, mirror_component: 0, turns: turn_count, turn_loosened, joins: join_count, join_loosened };
    let landmarks = node_landmarks(cuts, opts.mirrors);
    let graph = MotionGraph { meta, nodes, edges, sprites, landmarks, ..MotionGraph::default() };
    let graph = prune_to_largest_scc(graph, &mut report);
    (graph, report)
}

/// The nodes' body landmarks: each original's, then (with mirrors) each mirror's — the original's
/// flipped within its box with left and right swapped ([`Mirror::landmarks`]). Empty when no cut
/// has landmarks.
fn node_landmarks(cuts: &[SpriteCut], mirrors: bool) -> Vec<Vec<[f32; 3]>> {
    if cuts.iter().all(|c| c.landmarks.is_empty()) {
        return Vec::new();
    }
    let mut out: Vec<Vec<[f32; 3]>> = cuts.iter().map(|c| c.landmarks.clone()).collect();
    if mirrors {
        for c in cuts {
            out.push(Mirror::new(c.bbox.w).landmarks(&c.landmarks));
        }
    }
    out
}

/// Writes the thresholds used into the META parameters: `max_aspect`, `max_shape`, `max_colour`
/// (the values), and per threshold whether it was `fixed` or `calibrated` (`*_from`), with the
/// calibration's gap and pair count.
fn record_thresholds(meta: &mut GraphMeta, opts: &MatchOptions, c: &Calibration) {
    let t = c.thresholds;
    for (name, value, how) in [("max_aspect", t.aspect, opts.max_aspect), ("max_shape", t.shape, opts.max_shape), ("max_colour", t.colour, opts.max_colour)] {
        let from = match how {
            Threshold::Fixed(_) => "fixed",
            Threshold::Calibrated if c.pairs == 0 => "tuned (too few frames to calibrate)",
            Threshold::Calibrated if c.loosened > 1.0 => "loosened (calibrated, then loosened to reach the least crossovers per sprite)",
            Threshold::Calibrated => "calibrated",
        };
        meta.params.insert(name.to_string(), format!("{value:.4}"));
        meta.params.insert(format!("{name}_from"), from.to_string());
    }
    meta.params.insert("calibration_gap".to_string(), opts.calibration_gap.to_string());
    meta.params.insert("calibration_pairs".to_string(), c.pairs.to_string());
    meta.params.insert("threshold_loosened".to_string(), format!("{:.3}", c.loosened));
    meta.params.insert("min_crossovers_per_sprite".to_string(), format!("{}", opts.min_crossovers_per_sprite));
    meta.params.insert("max_joint".to_string(), format!("{}", c.joint));
    meta.params.insert("minima_radius".to_string(), opts.minima_radius.to_string());
    meta.params.insert("max_crossovers_per_sprite".to_string(), opts.max_crossovers_per_sprite.to_string());
    if let Some(v) = opts.max_landmark_distance {
        meta.params.insert("max_landmark_distance".to_string(), format!("{v}"));
    }
}

/// Keeps only the nodes of the largest strongly connected component, renumbering them in order,
/// and with them the component's mirror image when that is a component of its own.
///
/// The graph is mirror-symmetric (every edge has its mirrored twin), so the mirror image of a
/// strongly connected component is one too: either the same component, or one as large that no
/// edge joins to it. In the second case the source shows the figure from one side only (no
/// sprite matches a mirror); keeping both halves keeps both directions of travel, each free of
/// dead ends, and the start sprite chooses which one a performance uses.
fn prune_to_largest_scc(g: MotionGraph, report: &mut AssembleReport) -> MotionGraph {
    if g.nodes.is_empty() {
        return g;
    }
    let mut pg = petgraph::graph::DiGraph::<(), ()>::new();
    for _ in 0..g.nodes.len() {
        pg.add_node(());
    }
    for e in &g.edges {
        pg.add_edge(petgraph::graph::NodeIndex::new(e.from as usize), petgraph::graph::NodeIndex::new(e.to as usize), ());
    }
    let sccs = petgraph::algo::tarjan_scc(&pg);
    // Ties go to the component holding the earliest node (the originals come first).
    let Some(best) = sccs.iter().max_by_key(|c| (c.len(), std::cmp::Reverse(c.iter().map(|i| i.index()).min().unwrap_or(0)))) else { return g };
    debug_assert_eq!(best.len(), scc_sizes(g.nodes.len(), &g.edges)[0]);
    let mut keep: HashSet<usize> = best.iter().map(|i| i.index()).collect();
    let image = mirror_image(&g.nodes, &sccs, &keep);
    report.mirror_component = image.len();
    keep.extend(image);
    let mut remap = vec![u32::MAX; g.nodes.len()];
    let mut nodes = Vec::new();
    let mut sprites = Vec::new();
    for (i, (node, sprite)) in g.nodes.into_iter().zip(g.sprites).enumerate() {
        if keep.contains(&i) {
            remap[i] = nodes.len() as u32;
            nodes.push(Node { id: nodes.len() as u32, ..node });
            sprites.push(sprite);
        }
    }
    let before = g.edges.len();
    let edges: Vec<Edge> = g.edges.into_iter().filter(|e| remap[e.from as usize] != u32::MAX && remap[e.to as usize] != u32::MAX).map(|e| Edge { from: remap[e.from as usize], to: remap[e.to as usize], ..e }).collect();
    let landmarks = if g.landmarks.is_empty() { Vec::new() } else { g.landmarks.into_iter().enumerate().filter(|(i, _)| keep.contains(i)).map(|(_, l)| l).collect() };
    report.pruned_nodes = report.nodes_before_prune - nodes.len();
    report.pruned_edges = before - edges.len();
    MotionGraph { meta: g.meta, nodes, edges, sprites, landmarks, ..MotionGraph::default() }
}

/// The nodes of `component`'s mirror image when that is another strongly connected component of
/// the same size (each node's mirror: the same source frame, the other `mirrored`), else none.
fn mirror_image(nodes: &[Node], sccs: &[Vec<petgraph::graph::NodeIndex>], component: &HashSet<usize>) -> Vec<usize> {
    let index: HashMap<(u32, bool), usize> = nodes.iter().enumerate().map(|(i, n)| ((n.source_frame, n.mirrored), i)).collect();
    let mut scc_of = vec![usize::MAX; nodes.len()];
    for (k, c) in sccs.iter().enumerate() {
        for i in c {
            scc_of[i.index()] = k;
        }
    }
    let image: Option<Vec<usize>> = component.iter().map(|&i| index.get(&(nodes[i].source_frame, !nodes[i].mirrored)).copied()).collect();
    let Some(image) = image else { return Vec::new() };
    let Some(&first) = image.first() else { return Vec::new() };
    let k = scc_of[first];
    let whole = image.iter().all(|&i| scc_of[i] == k) && sccs[k].len() == component.len();
    if !whole || component.len() < 2 || component.contains(&first) {
        return Vec::new();
    }
    image
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::core::graph::{LANDMARKS, LANDMARK_MIRROR};

    fn cut(frame: u32, w: u32, landmarks: Vec<[f32; 3]>) -> SpriteCut {
        SpriteCut { frame, bbox: BBox { x: 10, y: 5, w, h: 40 }, rgba: vec![255; (w * 40 * 4) as usize], landmarks }
    }

    /// Frames `0..n` and their mirrors (nodes `n..2n`), sequential edges both ways along each
    /// half, and a crossover pair 0 ↔ `n - 1` in each.
    fn two_halves(n: u32) -> MotionGraph {
        let node = |id: u32| Node { id, source_frame: id % n, mirrored: id >= n, bbox: BBox { x: 0, y: 0, w: 1, h: 1 }, anchor: [0.5, 1.0] };
        let edge = |from: u32, to: u32, kind: EdgeKind| Edge { from, to, kind, d: [0.0, 0.0], s: 1.0 };
        let mut edges = Vec::new();
        for half in [0, n] {
            for i in 0..n - 1 {
                edges.push(edge(half + i, half + i + 1, EdgeKind::Sequential));
                edges.push(edge(half + i + 1, half + i, EdgeKind::Sequential));
            }
            edges.push(edge(half + n - 1, half, EdgeKind::Crossover));
        }
        let sprites = (0..2 * n).map(|_| SpriteImage { width: 1, height: 1, rgba: vec![255; 4] }).collect();
        MotionGraph { nodes: (0..2 * n).map(node).collect(), edges, sprites, ..MotionGraph::default() }
    }

    fn report(nodes: usize) -> AssembleReport {
        AssembleReport { counts: StageCounts::default(), calibration: Calibration { thresholds: crate::build::crossover::Thresholds { aspect: 0.0, shape: 0.0, colour: 0.0 }, pairs: 0, loosened: 1.0, joint: 0.0 }, pairs: Vec::new(), near_pairs: Vec::new(), nodes_before_prune: nodes, pruned_nodes: 0, pruned_edges: 0, mirror_component: 0, turns: 0, turn_loosened: 0.0, joins: 0, join_loosened: 0.0 }
    }

    #[test]
    fn a_mirror_image_no_edge_reaches_is_kept_as_its_own_component() {
        // Two halves, each strongly connected, nothing between them: both stay, every node
        // keeps an edge out, and a stray original frame 5 with no way back is pruned.
        let mut g = two_halves(4);
        g.nodes.push(Node { id: 8, source_frame: 5, mirrored: false, bbox: BBox { x: 0, y: 0, w: 1, h: 1 }, anchor: [0.5, 1.0] });
        g.sprites.push(SpriteImage { width: 1, height: 1, rgba: vec![255; 4] });
        g.edges.push(Edge { from: 3, to: 8, kind: EdgeKind::Sequential, d: [0.0, 0.0], s: 1.0 });
        let mut r = report(9);
        let out = prune_to_largest_scc(g, &mut r);
        assert_eq!(out.nodes.len(), 8);
        assert_eq!(r.mirror_component, 4);
        assert_eq!((r.pruned_nodes, r.pruned_edges), (1, 1));
        assert_eq!(out.nodes.iter().filter(|n| n.mirrored).count(), 4);
        assert!(out.nodes.iter().enumerate().all(|(i, n)| n.id as usize == i));
        for n in &out.nodes {
            assert!(out.edges.iter().any(|e| e.from == n.id), "node {} is a dead end", n.id);
        }
        assert_eq!(scc_sizes(out.nodes.len(), &out.edges), vec![4, 4]);
    }

    #[test]
    fn a_mirror_image_joined_to_the_originals_is_one_component() {
        // One crossover each way between the halves: a single component of all 8, none kept apart.
        let mut g = two_halves(4);
        g.edges.push(Edge { from: 1, to: 6, kind: EdgeKind::Crossover, d: [0.0, 0.0], s: 1.0 });
        g.edges.push(Edge { from: 5, to: 2, kind: EdgeKind::Crossover, d: [0.0, 0.0], s: 1.0 });
        let mut r = report(8);
        let out = prune_to_largest_scc(g, &mut r);
        assert_eq!((out.nodes.len(), r.mirror_component, r.pruned_nodes), (8, 0, 0));
        // A one-way join leaves the halves apart as components: the originals, reaching the
        // mirrors but not reached back, are the larger-or-earlier one, and their image is kept.
        let mut g = two_halves(4);
        g.edges.push(Edge { from: 1, to: 6, kind: EdgeKind::Crossover, d: [0.0, 0.0], s: 1.0 });
        let mut r = report(8);
        let out = prune_to_largest_scc(g, &mut r);
        assert_eq!((out.nodes.len(), r.mirror_component), (8, 4));
        // Without mirrors there is no image to keep.
        let mut g = two_halves(4);
        g.nodes.truncate(4);
        g.sprites.truncate(4);
        g.edges.retain(|e| e.from < 4 && e.to < 4);
        let mut r = report(4);
        let out = prune_to_largest_scc(g, &mut r);
        assert_eq!((out.nodes.len(), r.mirror_component), (4, 0));
    }

    /// A figure seen from one side: a red body with a blue arm out to its right, raised and
    /// lowered three times over 36 frames. Its poses come back (crossovers), no sprite looks like
    /// a mirror (the arm points the other way), so the mirrors are their own component: kept.
    #[test]
    fn a_figure_seen_from_one_side_keeps_its_mirrors_as_a_second_component() {
        let cuts = one_sided(|_| 28);
        let (g, r) = assemble(&cuts, 320, &MatchOptions::default(), GraphMeta::default());
        assert_eq!(r.turns, 0, "a turn where the arm always reaches out: {:?}", &r.pairs[r.pairs.len() - r.turns..]);
        let crossing = g.edges.iter().filter(|e| g.nodes[e.from as usize].mirrored != g.nodes[e.to as usize].mirrored).count();
        assert_eq!(crossing, 0, "an edge joins a sprite to a mirror");
        assert!(g.edges.iter().filter(|e| e.kind == EdgeKind::Crossover).count() >= 8, "too few crossovers: {:?}", r.counts);
        assert_eq!((g.nodes.len(), r.mirror_component, r.pruned_nodes), (72, 36, 0));
        assert_eq!(g.nodes.iter().filter(|n| n.mirrored).count(), 36);
        assert_eq!(scc_sizes(g.nodes.len(), &g.edges), vec![36, 36]);
        // Without mirrors: one component, nothing kept beside it.
        let (g, r) = assemble(&cuts, 320, &MatchOptions { mirrors: false, ..MatchOptions::default() }, GraphMeta::default());
        assert_eq!((g.nodes.len(), r.mirror_component), (36, 0));
    }

    /// The same figure, but at two moments (frames 9 and 27) the arm is drawn in to a 3 px stub, and
    /// the figure is nearly its own mirror: those moments become turns, crossovers from the
    /// originals to the mirrors and back, and the graph is one strongly connected component.
    #[test]
    fn a_figure_that_comes_near_its_mirror_turns_into_it() {
        let cuts = one_sided(|k| if k == 9 || k == 27 { 13 } else { 28 });
        let (g, r) = assemble(&cuts, 320, &MatchOptions::default(), GraphMeta::default());
        let turns = &r.pairs[r.pairs.len() - r.turns..];
        assert!(r.turns > 0 && turns.iter().all(|p| p.mirror), "{:?}", r.pairs);
        assert!(turns.iter().all(|p| [9, 27].contains(&p.a) && [9, 27].contains(&p.b)), "turns away from the stubs: {turns:?}");
        assert!(r.turn_loosened > 1.0 && r.turn_loosened <= 2.0, "{}", r.turn_loosened);
        assert_eq!((g.nodes.len(), r.mirror_component, r.pruned_nodes), (72, 0, 0));
        assert_eq!(scc_sizes(g.nodes.len(), &g.edges), vec![72]);
        let crossing: Vec<&Edge> = g.edges.iter().filter(|e| g.nodes[e.from as usize].mirrored != g.nodes[e.to as usize].mirrored).collect();
        assert!(crossing.iter().any(|e| !g.nodes[e.from as usize].mirrored) && crossing.iter().any(|e| g.nodes[e.from as usize].mirrored), "turns one way only");
        assert!(crossing.iter().all(|e| e.kind == EdgeKind::Crossover));
        assert_eq!(g.meta.params.get("turns"), Some(&r.turns.to_string()));
        // Turns off: the mirrors are a component of their own again.
        let (g, r) = assemble(&cuts, 320, &MatchOptions { max_turns: 0, ..MatchOptions::default() }, GraphMeta::default());
        assert_eq!((r.turns, r.mirror_component), (0, 36));
        assert_eq!(scc_sizes(g.nodes.len(), &g.edges), vec![36, 36]);
    }

    /// 36 frames of a figure seen from one side: a red body and a blue arm to its right, up to
    /// `reach(k)` px from the box's left edge (the box 2 px wider), raised and lowered three times.
    fn one_sided(reach: impl Fn(u32) -> u32) -> Vec<SpriteCut> {
        (0..36u32)
            .map(|k| {
                let reach = reach(k);
                let (w, h) = (reach + 2, 40u32);
                let arm = (10.0 + 8.0 * (std::f32::consts::TAU * k as f32 / 12.0).sin()).round() as u32;
                let mut rgba = vec![0u8; (w * h * 4) as usize];
                for y in 0..h {
                    for x in 0..w {
                        let c = if (2..10).contains(&x) { Some([200, 40, 40]) } else if x >= 10 && x < reach && (arm..arm + 5).contains(&y) { Some([40, 40, 200]) } else { None };
                        if let Some(c) = c {
                            rgba[((y * w + x) * 4) as usize..][..4].copy_from_slice(&[c[0], c[1], c[2], 255]);
                        }
                    }
                }
                SpriteCut { frame: k, bbox: BBox { x: 100 + k as i32, y: 50, w, h }, rgba, landmarks: Vec::new() }
            })
            .collect()
    }

    #[test]
    fn a_mirrors_left_wrist_is_the_originals_right_wrist_flipped() {
        let l: Vec<[f32; 3]> = (0..LANDMARKS).map(|j| [j as f32 * 0.5, 40.0 - j as f32, 0.9]).collect();
        let out = node_landmarks(&[cut(0, 20, l.clone()), cut(1, 20, Vec::new())], true);
        assert_eq!(out.len(), 4);
        assert!(out[1].is_empty() && out[3].is_empty(), "a cut without landmarks has none, nor its mirror");
        let m = &out[2];
        // 15 is the left wrist, 16 the right one; 0 the nose stays the nose.
        assert_eq!(m[15], [20.0 - l[16][0], l[16][1], l[16][2]]);
        assert_eq!(m[16], [20.0 - l[15][0], l[15][1], l[15][2]]);
        assert_eq!(m[0], [20.0 - l[0][0], l[0][1], l[0][2]]);
        // The table is an involution that swaps only left and right.
        for j in 0..LANDMARKS {
            assert_eq!(LANDMARK_MIRROR[LANDMARK_MIRROR[j]], j);
        }
        assert!(node_landmarks(&[cut(0, 20, Vec::new())], true).is_empty(), "no landmarks at all: an empty list");
    }
}
