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

use crate::core::crossover::Pair;
use crate::synth::{mirror_pose, Truth};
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
}

/// Mean and worst IoU of cut masks against true masks (a frame with no cut scores 0).
#[must_use]
pub fn segmentation_iou(cut: &[Option<Vec<u8>>], truth: &[Vec<u8>]) -> (f64, f64) {
    let scores: Vec<f64> = cut.iter().zip(truth).map(|(c, t)| c.as_ref().map_or(0.0, |c| crate::core::segment::iou(c, t))).collect();
    let mean = scores.iter().sum::<f64>() / scores.len().max(1) as f64;
    (mean, scores.iter().copied().fold(1.0, f64::min))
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
