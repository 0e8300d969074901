//! Graph statistics: the paper's Table I columns (frames, preprocessing seconds, sprites) plus
//! edge counts and the share of nodes in the largest strongly connected component.

use crate::core::graph::{Edge, EdgeKind, GraphMeta, Node};
use petgraph::graph::DiGraph;
use serde::Serialize;

/// What `spritegraph info` prints. Keys named by issues are part of the interface.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct GraphStats {
    /// Source frames read.
    pub frames: u32,
    /// Where the clip was cut together from several shots, the one the graph holds (META's
    /// `shot`: `k of n, source frames a–b`, [`crate::build::shots`]).
    pub shot: Option<String>,
    /// Nodes (sprites, mirrors included).
    pub sprites: usize,
    /// Of the source's sprites, how many are mirrored (in-betweens not counted).
    pub mirrored_sprites: usize,
    /// Sequential edges.
    pub sequential_edges: usize,
    /// Crossover edges.
    pub crossover_edges: usize,
    /// In-between sprites (Sec. V), counted in `sprites`.
    pub inbetween_sprites: usize,
    /// Edges along the chains of in-between sprites.
    pub inbetween_edges: usize,
    /// Transitions between sprites of the source that the in-between chains add: two per chain
    /// (`S_i → … → S_j` and back).
    pub transitions_gained: usize,
    /// Nodes in the largest strongly connected component, as a share of all nodes (0 for none).
    pub largest_scc_fraction: f64,
    /// Strongly connected components: 1 for a graph joined throughout, 2 where the build kept the
    /// mirror image of the largest component beside it (no edge joins a sprite to a mirror).
    pub components: usize,
    /// Build wall time in seconds.
    pub build_seconds: f64,
    /// Source width.
    pub width: u32,
    /// Source height.
    pub height: u32,
    /// Mean feature points per sprite (0 without points).
    pub points_per_sprite: f64,
    /// Share of edges carrying at least one correspondence (0 without points).
    pub edges_with_correspondences: f64,
    /// Share of sprites carrying body landmarks (0 without).
    pub sprites_with_landmarks: f64,
    /// Mean landmark presence over the sprites that carry landmarks (0 without).
    pub mean_landmark_presence: f64,
    /// The crossover thresholds the build used (from the META section; absent in files written
    /// before thresholds were calibrated).
    #[serde(skip_serializing_if = "Option::is_none")]
    pub thresholds: Option<ThresholdStats>,
    /// How closely the crossovers that turn the figure into its mirror image hold it in place
    /// (absent without such crossovers, or when not measured: `info` measures them).
    #[serde(skip_serializing_if = "Option::is_none")]
    pub mirror_crossovers: Option<MirrorCrossovers>,
}

/// Beyond the paper: `mirror_crossovers` in [`GraphStats`], over the crossover edges that join an
/// original sprite to a mirror image (each pair of sprites once), each measured as a performance
/// shows the cut: the second sprite placed on the first by the edge's displacement and scale ratio.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct MirrorCrossovers {
    /// How many pairs of sprites such edges join.
    pub edges: usize,
    /// Mean intersection over union of the two sprites' masks (alpha ≥ ½).
    pub mean_overlap: f64,
    /// The least of them.
    pub worst_overlap: f64,
    /// Mean distance between the two bodies' landmarks, a share of the first sprite's height
    /// ([`crate::build::crossover::landmarks_apart`]); absent without landmarks.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub mean_landmark_distance: Option<f64>,
    /// The largest of them.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub worst_landmark_distance: Option<f64>,
}

/// `thresholds` in [`GraphStats`]: the value of each threshold and where it came from
/// (`calibrated`, `fixed`, or `tuned` when the clip was too short to calibrate).
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct ThresholdStats {
    /// Eq. (1).
    pub max_aspect: f64,
    /// Eq. (2).
    pub max_shape: f64,
    /// Eq. (4).
    pub max_colour: f64,
    /// Where `max_aspect` came from.
    pub max_aspect_from: String,
    /// Where `max_shape` came from.
    pub max_shape_from: String,
    /// Where `max_colour` came from.
    pub max_colour_from: String,
    /// Source frames between the sprite pairs a calibration measured.
    pub calibration_gap: u32,
    /// Sprite pairs measured (0: none calibrated).
    pub calibration_pairs: usize,
    /// The factor the calibrated thresholds were loosened by to reach the least crossovers per
    /// sprite (1: not loosened; files older than this field read 1).
    pub loosened: f64,
    /// The joint check: the most the three dissimilarities' shares of their thresholds may add up
    /// to (absent in files written before it).
    #[serde(skip_serializing_if = "Option::is_none")]
    pub max_joint: Option<f64>,
    /// Sprites within which a kept pair is the most similar (absent in older files).
    #[serde(skip_serializing_if = "Option::is_none")]
    pub minima_radius: Option<u32>,
    /// Most crossover pairs each sprite keeps, 0 for all (absent in older files).
    #[serde(skip_serializing_if = "Option::is_none")]
    pub max_crossovers_per_sprite: Option<u32>,
    /// Crossover pairs that turn the figure into its mirror image, where no similar pair joined
    /// an original to a mirror ([`crate::build::crossover::turn_pairs`]); absent when there are none.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub turns: Option<u32>,
    /// The factor over the thresholds the loosest turn needed (with `turns`).
    #[serde(skip_serializing_if = "Option::is_none")]
    pub turn_loosened: Option<f64>,
    /// Crossover pairs that join a run of sprites the prune would have dropped to the rest
    /// ([`crate::build::crossover::join_pairs`]); absent when there are none.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub joins: Option<u32>,
    /// The factor over the thresholds the loosest join needed (with `joins`).
    #[serde(skip_serializing_if = "Option::is_none")]
    pub join_loosened: Option<f64>,
}

impl ThresholdStats {
    /// Reads them from the META parameters, `None` when any is missing or malformed.
    #[must_use]
    pub fn from_meta(meta: &GraphMeta) -> Option<ThresholdStats> {
        let p = |k: &str| meta.params.get(k);
        let num = |k: &str| p(k).and_then(|v| v.parse::<f64>().ok()).filter(|v| v.is_finite());
        let from = |k: &str| p(k).map(|v| v.split(' ').next().unwrap_or("").to_string());
        Some(ThresholdStats {
            max_aspect: num("max_aspect")?,
            max_shape: num("max_shape")?,
            max_colour: num("max_colour")?,
            max_aspect_from: from("max_aspect_from")?,
            max_shape_from: from("max_shape_from")?,
            max_colour_from: from("max_colour_from")?,
            calibration_gap: p("calibration_gap")?.parse().ok()?,
            calibration_pairs: p("calibration_pairs")?.parse().ok()?,
            loosened: num("threshold_loosened").unwrap_or(1.0),
            max_joint: num("max_joint"),
            minima_radius: p("minima_radius").and_then(|v| v.parse().ok()),
            max_crossovers_per_sprite: p("max_crossovers_per_sprite").and_then(|v| v.parse().ok()),
            turns: p("turns").and_then(|v| v.parse().ok()),
            turn_loosened: num("turn_loosened"),
            joins: p("joins").and_then(|v| v.parse().ok()),
            join_loosened: num("join_loosened"),
        })
    }
}

/// Sizes of the strongly connected components, largest first (Tarjan's algorithm).
#[must_use]
pub fn scc_sizes(nodes: usize, edges: &[Edge]) -> Vec<usize> {
    let mut g = DiGraph::<(), ()>::with_capacity(nodes, edges.len());
    for _ in 0..nodes {
        g.add_node(());
    }
    for e in edges {
        g.add_edge(petgraph::graph::NodeIndex::new(e.from as usize), petgraph::graph::NodeIndex::new(e.to as usize), ());
    }
    let mut sizes: Vec<usize> = petgraph::algo::tarjan_scc(&g).iter().map(Vec::len).collect();
    sizes.sort_unstable_by(|a, b| b.cmp(a));
    sizes
}

/// Computes the statistics of a graph.
#[must_use]
pub fn stats(meta: &GraphMeta, nodes: &[Node], edges: &[Edge]) -> GraphStats {
    let sizes = scc_sizes(nodes.len(), edges);
    let largest = sizes.first().copied().unwrap_or(0);
    let inbetween: std::collections::HashSet<u32> = meta.inbetweens.iter().map(|r| r.node).collect();
    GraphStats {
        frames: meta.frames,
        shot: meta.params.get("shot").cloned(),
        sprites: nodes.len(),
        mirrored_sprites: nodes.iter().filter(|n| n.mirrored && !inbetween.contains(&n.id)).count(),
        sequential_edges: edges.iter().filter(|e| e.kind == EdgeKind::Sequential).count(),
        crossover_edges: edges.iter().filter(|e| e.kind == EdgeKind::Crossover).count(),
        inbetween_sprites: meta.inbetweens.len(),
        inbetween_edges: edges.iter().filter(|e| e.kind == EdgeKind::Inbetween).count(),
        transitions_gained: 2 * meta.inbetweens.iter().map(|r| (r.from, r.to)).collect::<std::collections::HashSet<_>>().len(),
        largest_scc_fraction: if nodes.is_empty() { 0.0 } else { largest as f64 / nodes.len() as f64 },
        components: sizes.len(),
        build_seconds: meta.build_seconds,
        width: meta.width,
        height: meta.height,
        points_per_sprite: 0.0,
        edges_with_correspondences: 0.0,
        sprites_with_landmarks: 0.0,
        mean_landmark_presence: 0.0,
        thresholds: ThresholdStats::from_meta(meta),
        mirror_crossovers: None,
    }
}

/// Fills `mirror_crossovers` of `s` ([`MirrorCrossovers`]) from the nodes, edges, per-node
/// landmark lists (empty, or one per node) and each node's alpha plane (`None`: unreadable, the
/// edge is left out).
pub fn add_mirror_crossovers(s: &mut GraphStats, nodes: &[Node], edges: &[Edge], landmarks: &[&[[f32; 3]]], alpha: &dyn Fn(u32) -> Option<Vec<u8>>) {
    let mut seen = std::collections::BTreeSet::new();
    let (mut overlaps, mut apart) = (Vec::new(), Vec::new());
    for e in edges.iter().filter(|e| e.kind == EdgeKind::Crossover) {
        let (Some(a), Some(b)) = (nodes.get(e.from as usize), nodes.get(e.to as usize)) else { continue };
        if a.mirrored == b.mirrored || !seen.insert((e.from.min(e.to), e.from.max(e.to))) {
            continue;
        }
        let (Some(ma), Some(mb)) = (alpha(a.id), alpha(b.id)) else { continue };
        overlaps.push(placed_overlap(a, &ma, b, &mb, e.d, e.s));
        if let (Some(la), Some(lb)) = (landmarks.get(e.from as usize), landmarks.get(e.to as usize)) {
            apart.extend(crate::build::crossover::landmarks_apart(la, a.anchor, a.bbox.h, lb, b.anchor, e.d, e.s));
        }
    }
    if overlaps.is_empty() {
        return;
    }
    let mean = |v: &[f64]| v.iter().sum::<f64>() / v.len() as f64;
    s.mirror_crossovers = Some(MirrorCrossovers {
        edges: overlaps.len(),
        mean_overlap: mean(&overlaps),
        worst_overlap: overlaps.iter().copied().fold(f64::INFINITY, f64::min),
        mean_landmark_distance: (!apart.is_empty()).then(|| mean(&apart)),
        worst_landmark_distance: apart.iter().copied().reduce(f64::max),
    });
}

/// The intersection over union of sprite `a`'s mask and sprite `b`'s placed on it (`b`'s pixel
/// centre `p` on `A_a + d + s·(p − A_b)`, each counting `s²` of `a`'s pixels); masks are alpha ≥ ½.
fn placed_overlap(a: &Node, ma: &[u8], b: &Node, mb: &[u8], d: [f32; 2], s: f32) -> f64 {
    let (wa, ha) = (a.bbox.w as i64, a.bbox.h as i64);
    let inside_a = |x: i64, y: i64| x >= 0 && y >= 0 && x < wa && y < ha && ma.get((y * wa + x) as usize).is_some_and(|&v| v >= 128);
    let (mut inter, mut area_b) = (0u64, 0u64);
    for (i, _) in mb.iter().enumerate().filter(|(_, &v)| v >= 128) {
        let (x, y) = ((i % b.bbox.w.max(1) as usize) as f32 + 0.5, (i / b.bbox.w.max(1) as usize) as f32 + 0.5);
        area_b += 1;
        let px = a.anchor[0] + d[0] + s * (x - b.anchor[0]);
        let py = a.anchor[1] + d[1] + s * (y - b.anchor[1]);
        inter += u64::from(inside_a(px.floor() as i64, py.floor() as i64));
    }
    let s2 = f64::from(s * s);
    let area_a = ma.iter().filter(|&&v| v >= 128).count() as f64;
    let (i, ab) = (inter as f64 * s2, area_b as f64 * s2);
    let union = area_a + ab - i;
    if union > 0.0 { (i / union).clamp(0.0, 1.0) } else { 0.0 }
}

/// Fills the landmark figures of `s` from per-node landmark lists.
pub fn add_landmarks(s: &mut GraphStats, landmarks: &[&[[f32; 3]]]) {
    let with: Vec<&&[[f32; 3]]> = landmarks.iter().filter(|l| !l.is_empty()).collect();
    if landmarks.is_empty() || with.is_empty() {
        return;
    }
    s.sprites_with_landmarks = with.len() as f64 / landmarks.len() as f64;
    let n: usize = with.iter().map(|l| l.len()).sum();
    s.mean_landmark_presence = with.iter().flat_map(|l| l.iter()).map(|p| f64::from(p[2])).sum::<f64>() / n.max(1) as f64;
}

/// [`stats`] plus the feature-point figures.
#[must_use]
pub fn stats_with_points(meta: &GraphMeta, nodes: &[Node], edges: &[Edge], points: &[Vec<[f32; 2]>], matches: &[Vec<[u16; 2]>]) -> GraphStats {
    let mut s = stats(meta, nodes, edges);
    if !points.is_empty() {
        s.points_per_sprite = points.iter().map(Vec::len).sum::<usize>() as f64 / points.len() as f64;
    }
    if !matches.is_empty() {
        s.edges_with_correspondences = matches.iter().filter(|m| !m.is_empty()).count() as f64 / matches.len() as f64;
    }
    s
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::core::graph::BBox;

    fn node(id: u32) -> Node {
        Node { id, source_frame: id, mirrored: id % 2 == 1, bbox: BBox { x: 0, y: 0, w: 1, h: 1 }, anchor: [0.0, 0.0] }
    }

    #[test]
    fn counts_and_scc() {
        let nodes: Vec<Node> = (0..5).map(node).collect();
        let e = |from, to, kind| Edge { from, to, kind, d: [0.0; 2], s: 1.0 };
        // 0 -> 1 -> 2 -> 0 is a cycle of 3; 3 -> 4 is a dead end.
        let edges = vec![e(0, 1, EdgeKind::Sequential), e(1, 2, EdgeKind::Sequential), e(2, 0, EdgeKind::Crossover), e(3, 4, EdgeKind::Sequential)];
        let s = stats(&GraphMeta::default(), &nodes, &edges);
        assert_eq!((s.sprites, s.mirrored_sprites, s.sequential_edges, s.crossover_edges), (5, 2, 3, 1));
        assert!((s.largest_scc_fraction - 0.6).abs() < 1e-12);
        assert_eq!(scc_sizes(5, &edges), vec![3, 1, 1]);
        assert_eq!(s.components, 3);
        assert_eq!(stats(&GraphMeta::default(), &[], &[]).largest_scc_fraction, 0.0);
    }

    /// A 10×20 sprite and its mirror image, joined by a crossover that places the mirror on it
    /// by d: overlap 1 at d = 0, 1/3 with the mirror half a width aside; landmarks likewise.
    #[test]
    fn mirror_crossovers_measure_the_cut_as_placed() {
        use crate::core::graph::LANDMARKS;
        let n = |id: u32, mirrored: bool| Node { id, source_frame: 0, mirrored, bbox: BBox { x: 0, y: 0, w: 10, h: 20 }, anchor: [5.0, 20.0] };
        let nodes = [n(0, false), n(1, true), n(2, false)];
        let edge = |from: u32, to: u32, d: [f32; 2]| Edge { from, to, kind: EdgeKind::Crossover, d, s: 1.0 };
        let full = |_: u32| Some(vec![255u8; 200]);
        let lm: Vec<[f32; 3]> = (0..LANDMARKS).map(|j| [5.0, 0.5 * j as f32, 0.9]).collect();
        let lms: Vec<&[[f32; 3]]> = vec![&lm, &lm, &lm];
        let mut s = stats(&GraphMeta::default(), &nodes, &[]);
        // The pair 0–1 is counted once over its two directions; 0–2 joins two originals.
        let edges = [edge(0, 1, [0.0, 0.0]), edge(1, 0, [0.0, 0.0]), edge(0, 2, [5.0, 0.0])];
        add_mirror_crossovers(&mut s, &nodes, &edges, &lms, &full);
        let m = s.mirror_crossovers.clone().unwrap();
        assert_eq!(m.edges, 1);
        assert!((m.mean_overlap - 1.0).abs() < 1e-9 && m.mean_landmark_distance.unwrap() < 1e-9, "{m:?}");
        // Half a width aside: the masks share half of each, the landmarks lie 5 px = 0.25 apart.
        add_mirror_crossovers(&mut s, &nodes, &[edge(0, 1, [5.0, 0.0])], &lms, &full);
        let m = s.mirror_crossovers.clone().unwrap();
        assert!((m.worst_overlap - 1.0 / 3.0).abs() < 1e-9, "{m:?}");
        assert!((m.worst_landmark_distance.unwrap() - 0.25).abs() < 1e-6, "{m:?}");
        // No landmarks, no distance; no such edge or no readable sprite, nothing measured.
        let mut bare = stats(&GraphMeta::default(), &nodes, &[]);
        add_mirror_crossovers(&mut bare, &nodes, &edges, &[], &full);
        assert!(bare.mirror_crossovers.as_ref().is_some_and(|m| m.mean_landmark_distance.is_none()));
        let mut none = stats(&GraphMeta::default(), &nodes, &[]);
        add_mirror_crossovers(&mut none, &nodes, &edges[2..], &lms, &full);
        add_mirror_crossovers(&mut none, &nodes, &edges, &lms, &|_| None);
        assert_eq!(none.mirror_crossovers, None);
    }
}
