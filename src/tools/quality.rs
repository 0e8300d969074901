//! Scoring a build against the synthetic actor's ground truth (`spritegraph bench quality` and
//! the quality tests).
//!
//! - **Segmentation**: IoU of each cut mask against the true mask.
//! - **Crossover precision**: the share of similar pairs the builder joined whose true poses are
//!   within [`POSE_RMSE_OK`] radians joint-angle RMSE (mirrored pairs compare with the mirrored pose).
//! - **Crossover recall**: the truly similar pairs are the local minima of the true pose RMSE
//!   (among pairs at least `min_gap` frames apart, 8-neighbourhood in the pair matrix) below
//!   [`POSE_RMSE_SIMILAR`]; one is found when the builder joined a pair within
//!   [`RECALL_TOLERANCE`] frames of it in both coordinates, same mirror family.
//! - **Sequential d**: mean |d − true anchor motion| over sequential edges between originals,
//!   where the true anchor is the bottom centre of the true mask's box (the builder's anchor
//!   definition applied to the truth); also the mean |d − true root motion| for reference.

use crate::build::crossover::Pair;
use crate::tools::synth::{mirror_pose, Truth};
use crate::core::mirror::{to_pixel_centres, Mirror};
use serde::Serialize;

/// Joint-angle RMSE (radians) under which a joined pair counts as correct.
pub const POSE_RMSE_OK: f32 = 0.25;
/// Joint-angle RMSE (radians) under which a pair counts as truly similar.
pub const POSE_RMSE_SIMILAR: f32 = 0.12;
/// Frames of slack when matching found pairs to true pairs.
pub const RECALL_TOLERANCE: i64 = 3;

/// The quality figures (keys named by issue 3 are part of the interface).
#[derive(Debug, Clone, Serialize)]
pub struct Quality {
    /// Mean segmentation IoU.
    pub iou: f64,
    /// Worst frame IoU.
    pub iou_worst: f64,
    /// The frames whose whole figure is in view ([`Framing`]): IoU there, and what the skip rule
    /// did elsewhere.
    pub framing: Framing,
    /// Crossover precision.
    pub crossover_precision: f64,
    /// Crossover recall.
    pub crossover_recall: f64,
    /// Pairs joined.
    pub pairs_found: usize,
    /// Truly similar pairs.
    pub pairs_true: usize,
    /// Mean sequential displacement error against the true anchor motion (pixels).
    pub sequential_d_error_px: f64,
    /// Mean sequential displacement error against the true root (pelvis) motion (pixels).
    pub sequential_root_error_px: f64,
    /// The same matching with the optional landmark check on, at a few settings (only when the
    /// sprites have body landmarks: the learned segmenter).
    #[serde(skip_serializing_if = "Vec::is_empty")]
    pub landmark_check: Vec<LandmarkCheck>,
    /// Each frame's score (`bench quality --per-frame`).
    #[serde(skip)]
    pub frames: Vec<FrameScore>,
}

/// One frame's cut against its true mask.
#[derive(Debug, Clone, Copy, PartialEq, Serialize)]
pub struct FrameScore {
    /// IoU (0 where no figure was cut).
    pub iou: f64,
    /// Whether a figure was cut.
    pub cut: bool,
    /// Whether the true figure touches the frame's edge (see [`Framing`]).
    pub at_edge: bool,
    /// Pixels cut over true pixels (0 where nothing was cut).
    pub area_ratio: f64,
}

/// Each frame's [`FrameScore`] of cut masks against true `w × h` masks.
#[must_use]
pub fn frame_scores(cut: &[Option<Vec<u8>>], truth: &[Vec<u8>], w: usize, h: usize) -> Vec<FrameScore> {
    let count = |m: &[u8]| m.iter().filter(|&&v| v > 127).count();
    cut.iter()
        .zip(truth)
        .zip(frame_iou(cut, truth))
        .map(|((c, t), iou)| FrameScore { iou, cut: c.is_some(), at_edge: touches_edge(t, w, h), area_ratio: c.as_ref().map_or(0.0, |c| count(c) as f64 / count(t).max(1) as f64) })
        .collect()
}

/// Whether a true mask is empty or within [`EDGE_MARGIN`] of the frame's edge.
fn touches_edge(t: &[u8], w: usize, h: usize) -> bool {
    !t.iter().any(|&v| v > 127)
        || t.iter().enumerate().any(|(i, &v)| {
            let (x, y) = (i % w.max(1), i / w.max(1));
            v > 127 && (x < EDGE_MARGIN || y < EDGE_MARGIN || x + EDGE_MARGIN >= w || y + EDGE_MARGIN >= h)
        })
}

/// Crossover precision and recall with `--max-landmark-distance` at one setting.
#[derive(Debug, Clone, Serialize)]
pub struct LandmarkCheck {
    /// The setting (share of the sprite's height).
    pub max_landmark_distance: f64,
    /// Crossover precision.
    pub crossover_precision: f64,
    /// Crossover recall.
    pub crossover_recall: f64,
    /// Pairs joined.
    pub pairs_found: usize,
}

/// Segmentation split by whether the true figure is wholly in view. A figure within
/// [`EDGE_MARGIN`] pixels of the frame's edge is leaving it (or entering), and the learned
/// segmenter skips such frames on purpose (issue 9: a person leaving the frame is skipped and
/// reported, never passed off as a fragment), so the all-frames IoU counts those skips as 0.
#[derive(Debug, Clone, Default, PartialEq, Serialize)]
pub struct Framing {
    /// Frames whose true figure is wholly in view.
    pub inside: usize,
    /// Mean IoU over them (a frame with no cut scores 0).
    pub iou_inside: f64,
    /// Worst of them.
    pub iou_inside_worst: f64,
    /// Of them, frames with no cut: figures missed.
    pub missed_inside: usize,
    /// Frames whose true figure touches the edge (or is out of view).
    pub at_edge: usize,
    /// Of them, frames with no cut (skipped as the rule asks).
    pub skipped_at_edge: usize,
}

/// Pixels from the frame's edge within which a true figure counts as leaving the frame.
pub const EDGE_MARGIN: usize = 2;

/// [`Framing`] of cut masks against true `w × h` masks.
#[must_use]
pub fn framing(cut: &[Option<Vec<u8>>], truth: &[Vec<u8>], w: usize, h: usize) -> Framing {
    let scores = frame_iou(cut, truth);
    let mut f = Framing { iou_inside_worst: 1.0, ..Framing::default() };
    let mut sum = 0.0;
    for ((c, t), s) in cut.iter().zip(truth).zip(scores) {
        if touches_edge(t, w, h) {
            f.at_edge += 1;
            f.skipped_at_edge += usize::from(c.is_none());
        } else {
            f.inside += 1;
            f.missed_inside += usize::from(c.is_none());
            sum += s;
            f.iou_inside_worst = f.iou_inside_worst.min(s);
        }
    }
    f.iou_inside = sum / f.inside.max(1) as f64;
    if f.inside == 0 {
        f.iou_inside_worst = 0.0;
    }
    f
}

/// Mean and worst IoU of cut masks against true masks (a frame with no cut scores 0).
#[must_use]
pub fn segmentation_iou(cut: &[Option<Vec<u8>>], truth: &[Vec<u8>]) -> (f64, f64) {
    let scores = frame_iou(cut, truth);
    let mean = scores.iter().sum::<f64>() / scores.len().max(1) as f64;
    (mean, scores.iter().copied().fold(1.0, f64::min))
}

/// Each frame's IoU of `cut` against `truth` (0 where no figure was cut).
#[must_use]
pub fn frame_iou(cut: &[Option<Vec<u8>>], truth: &[Vec<u8>]) -> Vec<f64> {
    cut.iter().zip(truth).map(|(c, t)| c.as_ref().map_or(0.0, |c| crate::build::segment::iou(c, t))).collect()
}

/// The truly similar pairs `(a, b, mirror)` of the truth (see the module docs).
#[must_use]
pub fn true_pairs(truth: &Truth, min_gap: u32) -> Vec<(usize, usize, bool)> {
    let n = truth.frames.len();
    let poses: Vec<_> = truth.frames.iter().map(|f| f.pose).collect();
    let mirrored: Vec<_> = poses.iter().map(mirror_pose).collect();
    let rmse = |a: usize, b: usize, m: bool| if m { poses[a].rmse(&mirrored[b]) } else { poses[a].rmse(&poses[b]) };
    let mut out = Vec::new();
    for m in [false, true] {
        for a in 0..n {
            for b in 0..n {
                let ok = if m { b >= a } else { b > a && (b - a) as u32 >= min_gap };
                if !ok {
                    continue;
                }
                let v = rmse(a, b, m);
                if v > POSE_RMSE_SIMILAR {
                    continue;
                }
                let mut minimum = true;
                'n: for da in -1i64..=1 {
                    for db in -1i64..=1 {
                        let (x, y) = (a as i64 + da, b as i64 + db);
                        if (da, db) == (0, 0) || x < 0 || y < 0 || x as usize >= n || y as usize >= n {
                            continue;
                        }
                        let o = rmse(x as usize, y as usize, m);
                        if o < v || (o == v && (da, db) < (0, 0)) {
                            minimum = false;
                            break 'n;
                        }
                    }
                }
                if minimum {
                    out.push((a, b, m));
                }
            }
        }
    }
    out
}

/// Precision and recall of found pairs (indices are frames of the cut sprites).
#[must_use]
pub fn crossover_scores(found: &[Pair], frame_of: &[u32], truth: &Truth, min_gap: u32) -> (f64, f64, usize) {
    let pose = |f: u32| truth.frames[f as usize].pose;
    let good = found
        .iter()
        .filter(|p| {
            let (a, b) = (pose(frame_of[p.a]), pose(frame_of[p.b]));
            let r = if p.mirror { a.rmse(&mirror_pose(&b)) } else { a.rmse(&b) };
            r <= POSE_RMSE_OK
        })
        .count();
    let precision = if found.is_empty() { 0.0 } else { good as f64 / found.len() as f64 };
    let t = true_pairs(truth, min_gap);
    let hit = t
        .iter()
        .filter(|(a, b, m)| {
            found.iter().any(|p| {
                let (fa, fb) = (i64::from(frame_of[p.a]), i64::from(frame_of[p.b]));
                p.mirror == *m && ((fa - *a as i64).abs() <= RECALL_TOLERANCE && (fb - *b as i64).abs() <= RECALL_TOLERANCE || p.mirror && (fb - *a as i64).abs() <= RECALL_TOLERANCE && (fa - *b as i64).abs() <= RECALL_TOLERANCE)
            })
        })
        .count();
    let recall = if t.is_empty() { 1.0 } else { hit as f64 / t.len() as f64 };
    (precision, recall, t.len())
}

/// Mean displacement errors of sequential edges between originals: against the true anchor and
/// against the true root. `true_masks[f]` are full-frame masks of width `w`.
#[must_use]
pub fn sequential_errors(graph: &crate::core::graph::MotionGraph, truth: &Truth) -> (f64, f64) {
    let anchor = |f: usize| {
        let [x, y, w, h] = truth.frames[f].bbox;
        [x as f32 + w as f32 / 2.0, (y + h) as f32]
    };
    let (mut ea, mut er, mut n) = (0.0f64, 0.0f64, 0usize);
    for e in &graph.edges {
        let (a, b) = (&graph.nodes[e.from as usize], &graph.nodes[e.to as usize]);
        if e.kind != crate::core::graph::EdgeKind::Sequential || a.mirrored || b.source_frame != a.source_frame + 1 {
            continue;
        }
        let (fa, fb) = (a.source_frame as usize, b.source_frame as usize);
        let (ta, tb) = (anchor(fa), anchor(fb));
        let (ra, rb) = (truth.frames[fa].root, truth.frames[fb].root);
        ea += f64::from(((e.d[0] - (tb[0] - ta[0])).powi(2) + (e.d[1] - (tb[1] - ta[1])).powi(2)).sqrt());
        er += f64::from(((e.d[0] - (rb[0] - ra[0])).powi(2) + (e.d[1] - (rb[1] - ra[1])).powi(2)).sqrt());
        n += 1;
    }
    let n = n.max(1) as f64;
    (ea / n, er / n)
}

/// The capsule of each body part as a pair of joints (same order as [`crate::tools::synth::PARTS`]).
const PART_JOINTS: [(&str, &str); 10] = [
    ("shoulder_l", "elbow_l"),
    ("elbow_l", "hand_l"),
    ("hip_l", "knee_l"),
    ("knee_l", "ankle_l"),
    ("root", "neck"),
    ("neck", "head"),
    ("hip_r", "knee_r"),
    ("knee_r", "ankle_r"),
    ("shoulder_r", "elbow_r"),
    ("elbow_r", "hand_r"),
];

/// The part id (1-based, as in the part maps) on the other side of the body.
#[must_use]
pub fn opposite_part(id: u8) -> u8 {
    match id {
        1 => 9,
        2 => 10,
        3 => 7,
        4 => 8,
        7 => 3,
        8 => 4,
        9 => 1,
        10 => 2,
        other => other,
    }
}

fn part_frame(truth: &Truth, frame: usize, part: u8) -> Option<([f32; 2], [f32; 2], [f32; 2])> {
    let (ja, jb) = PART_JOINTS.get(usize::from(part).checked_sub(1)?)?;
    let j = &truth.frames[frame].joints;
    let (a, b) = (j.get(*ja)?, j.get(*jb)?);
    let (dx, dy) = (b[0] - a[0], b[1] - a[1]);
    let l = (dx * dx + dy * dy).sqrt().max(1e-6);
    let u = [dx / l, dy / l];
    Some((*a, u, [-u[1], u[0]]))
}

/// Figures of the feature-point stage (keys named by issue 4 are part of the interface).
#[derive(Debug, Clone, Serialize)]
pub struct PointQuality {
    /// Median distance between a tracked point and where its body part really carried it, over
    /// the runs between re-seeds (pixels).
    pub median_track_error_px: f64,
    /// Share of crossover correspondences whose two points lie on the same body part.
    pub crossover_same_part: f64,
    /// Mean points per sprite.
    pub points_per_sprite: f64,
    /// Tracked (point, frame) samples scored.
    pub track_samples: usize,
    /// Crossover correspondences scored.
    pub crossover_samples: usize,
}

/// Scores tracking and crossover correspondences against the truth. `cut_points[c]` are the
/// points of cut `c` (frame pixels) with `forward[c]` its correspondences to cut `c + 1`;
/// `seeded[c]` marks cuts whose points were freshly detected; `parts[f]` is the part map of frame
/// `f` (width `truth.width`).
#[must_use]
pub fn point_quality(truth: &Truth, parts: &[Vec<u8>], cut_frames: &[u32], cut_points: &[Vec<[f32; 2]>], forward: &[Vec<[u16; 2]>], seeded: &[bool], graph: &crate::core::graph::MotionGraph) -> PointQuality {
    let w = truth.width as usize;
    let part_at = |f: usize, p: [f32; 2]| -> u8 {
        let (x, y) = (p[0].round().max(0.0) as usize, p[1].round().max(0.0) as usize);
        parts.get(f).and_then(|m| m.get(y * w + x.min(w - 1))).copied().unwrap_or(0)
    };
    // Tracking: follow each point of a segment start forward until the next re-seed.
    let mut errors = Vec::new();
    let n = cut_frames.len();
    let mut c = 0;
    while c < n {
        let f0 = cut_frames[c];
        if !seeded[c] {
            c += 1;
            continue;
        }
        for (k0, &p0) in cut_points[c].iter().enumerate() {
            let part = part_at(f0 as usize, p0);
            let Some((a, u, nn)) = part_frame(truth, f0 as usize, part) else { continue };
            let local = [(p0[0] - a[0]) * u[0] + (p0[1] - a[1]) * u[1], (p0[0] - a[0]) * nn[0] + (p0[1] - a[1]) * nn[1]];
            let mut k = k0;
            let mut cc = c;
            while cc + 1 < n && cut_frames[cc + 1] == cut_frames[cc] + 1 && !seeded[cc + 1] {
                let Some(next) = forward[cc].iter().find(|m| usize::from(m[0]) == k).map(|m| usize::from(m[1])) else { break };
                cc += 1;
                k = next;
                let f = cut_frames[cc] as usize;
                let Some((a2, u2, n2)) = part_frame(truth, f, part) else { break };
                let truth_p = [a2[0] + local[0] * u2[0] + local[1] * n2[0], a2[1] + local[0] * u2[1] + local[1] * n2[1]];
                let p = cut_points[cc][k];
                errors.push(f64::from(((p[0] - truth_p[0]).powi(2) + (p[1] - truth_p[1]).powi(2)).sqrt()));
            }
        }
        c += 1;
    }
    errors.sort_by(f64::total_cmp);
    let median = errors.get(errors.len() / 2).copied().unwrap_or(f64::NAN);

    // Crossovers: do both ends of each correspondence lie on the same body part?
    // A graph point (continuous sprite coordinates) in its source frame, at pixel centres as the
    // truth's maps are indexed; a mirrored node's point goes back to the original sprite first.
    let frame_pos = |node: usize, p: [f32; 2]| -> (usize, [f32; 2]) {
        let nd = &graph.nodes[node];
        let (x, p) = if nd.mirrored { (Mirror::new(truth.width).box_x(nd.bbox.x, nd.bbox.w), Mirror::new(nd.bbox.w).point(p)) } else { (nd.bbox.x, p) };
        (nd.source_frame as usize, to_pixel_centres([x as f32 + p[0], nd.bbox.y as f32 + p[1]]))
    };
    let (mut same, mut total) = (0usize, 0usize);
    for (e, m) in graph.edges.iter().zip(&graph.matches) {
        if e.kind != crate::core::graph::EdgeKind::Crossover {
            continue;
        }
        let (a, b) = (e.from as usize, e.to as usize);
        for [k, k2] in m {
            let (fa, pa) = frame_pos(a, graph.points[a][usize::from(*k)]);
            let (fb, pb) = frame_pos(b, graph.points[b][usize::from(*k2)]);
            let (qa, mut qb) = (part_at(fa, pa), part_at(fb, pb));
            if qa == 0 || qb == 0 {
                continue;
            }
            if graph.nodes[a].mirrored != graph.nodes[b].mirrored {
                qb = opposite_part(qb);
            }
            total += 1;
            same += usize::from(qa == qb);
        }
    }
    let pps = if graph.points.is_empty() { 0.0 } else { graph.points.iter().map(Vec::len).sum::<usize>() as f64 / graph.points.len() as f64 };
    PointQuality { median_track_error_px: median, crossover_same_part: if total == 0 { 0.0 } else { same as f64 / total as f64 }, points_per_sprite: pps, track_samples: errors.len(), crossover_samples: total }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// A 10×8 mask with the box `x0..x1 × y0..y1` set.
    fn mask(x0: usize, x1: usize, y0: usize, y1: usize) -> Vec<u8> {
        (0..80).map(|i| if (x0..x1).contains(&(i % 10)) && (y0..y1).contains(&(i / 10)) { 255 } else { 0 }).collect()
    }

    #[test]
    fn framing_counts_skips_at_the_edge_apart_from_misses_in_view() {
        let inside = mask(3, 6, 2, 6);
        let edge = mask(0, 4, 2, 6);
        let truth = vec![inside.clone(), inside.clone(), edge.clone(), edge, vec![0; 80]];
        // Cut well, missed in view, skipped at the edge, cut at the edge, nothing to cut.
        let cut = vec![Some(inside.clone()), None, None, Some(mask(0, 4, 2, 6)), None];
        let f = framing(&cut, &truth, 10, 8);
        assert_eq!((f.inside, f.missed_inside, f.at_edge, f.skipped_at_edge), (2, 1, 3, 2));
        assert!((f.iou_inside - 0.5).abs() < 1e-12 && f.iou_inside_worst == 0.0, "{f:?}");
        // The all-frames mean counts every skip as 0.
        assert!((segmentation_iou(&cut, &truth).0 - 0.4).abs() < 1e-12);
    }
}
