//! Feature points on every sprite (Sec. IV-A), the OpenCV half: Harris corners inside each matte
//! (`goodFeaturesToTrack` with the Harris detector), pyramidal Lucas–Kanade tracking from frame to
//! frame with a forward–backward check and the paper's flow-norm rejection, re-seeding every N
//! frames with Eq. (5) joining the tracked and the new set, and correspondences across crossover
//! edges by carrying the points with the edge's displacement and scale, refining by optical flow
//! and mapping by Eq. (5).
//!
//! References: C. Harris, M. Stephens, "A combined corner and edge detector", Alvey 1988;
//! J.-Y. Bouguet, "Pyramidal implementation of the Lucas Kanade feature tracker", Intel 2000.

use super::BuildError;
use crate::build::assemble::SpriteCut;
use crate::core::graph::{EdgeKind, MotionGraph, SpriteSource};
use crate::core::mirror::{from_pixel_centres, to_pixel_centres, Mirror};
use crate::core::point_map::{carry, correspondences, nearest};
use opencv::core::{Mat, Point2f, Size, TermCriteria, Vector, CV_8UC1};
use opencv::prelude::*;
use opencv::{imgproc, video};
use rayon::prelude::*;
use std::collections::HashMap;

/// Options of the point stage.
#[derive(Debug, Clone, PartialEq)]
pub struct PointOptions {
    /// Most corners detected per sprite.
    pub max_points: i32,
    /// Minimum distance between detected corners (pixels).
    pub min_distance: f64,
    /// Re-seed every this many frames (the paper's N = 30).
    pub reseed_every: u32,
    /// Forward–backward round-trip error above which a tracked point is dropped (pixels).
    pub max_fb_error: f32,
    /// Flow vectors longer than this are rejected as erroneous (pixels), the paper's rule.
    pub max_flow: f32,
    /// Eq. (5) gate: nearest points farther than this are not joined (pixels).
    pub map_gate: f32,
}

impl Default for PointOptions {
    fn default() -> Self {
        PointOptions { max_points: 60, min_distance: 7.0, reseed_every: 30, max_fb_error: 1.0, max_flow: 30.0, map_gate: 4.0 }
    }
}

fn cv(e: opencv::Error) -> BuildError {
    BuildError::Segment(e.message)
}

fn gray_mat(rgb: &[u8], w: usize, h: usize) -> Result<Mat, BuildError> {
    let m = Mat::new_rows_cols_with_data(h as i32, (w * 3) as i32, rgb).map_err(cv)?;
    let m = m.reshape(3, h as i32).map_err(cv)?;
    let mut g = Mat::default();
    imgproc::cvt_color_def(&m, &mut g, imgproc::COLOR_RGB2GRAY).map_err(cv)?;
    Ok(g)
}

/// Gray image of a straight-alpha RGBA sprite over black.
fn sprite_gray(rgba: &[u8], w: usize, h: usize) -> Result<Mat, BuildError> {
    let g: Vec<u8> = rgba.chunks_exact(4).map(|p| ((u32::from(p[0]) * 77 + u32::from(p[1]) * 150 + u32::from(p[2]) * 29) * u32::from(p[3]) / (256 * 255)) as u8).collect();
    let m = Mat::new_rows_cols_with_data(h as i32, w as i32, &g).map_err(cv)?;
    m.try_clone().map_err(cv)
}

/// Pyramidal LK from `a` to `b` with a forward–backward check and the flow-norm rule.
fn track(a: &Mat, b: &Mat, pts: &[[f32; 2]], o: &PointOptions) -> Result<Vec<Option<[f32; 2]>>, BuildError> {
    if pts.is_empty() {
        return Ok(Vec::new());
    }
    let prev: Vector<Point2f> = pts.iter().map(|p| Point2f::new(p[0], p[1])).collect();
    let (mut next, mut back) = (Vector::<Point2f>::new(), Vector::<Point2f>::new());
    let (mut st1, mut st2) = (Vector::<u8>::new(), Vector::<u8>::new());
    let (mut e1, mut e2) = (Vector::<f32>::new(), Vector::<f32>::new());
    let crit = TermCriteria::new(3, 30, 0.01).map_err(cv)?;
    let win = Size::new(15, 15);
    video::calc_optical_flow_pyr_lk(a, b, &prev, &mut next, &mut st1, &mut e1, win, 3, crit, 0, 1e-4).map_err(cv)?;
    video::calc_optical_flow_pyr_lk(b, a, &next, &mut back, &mut st2, &mut e2, win, 3, crit, 0, 1e-4).map_err(cv)?;
    Ok((0..pts.len())
        .map(|i| {
            let (p, n, q) = (prev.get(i).ok()?, next.get(i).ok()?, back.get(i).ok()?);
            let ok = st1.get(i).ok()? == 1 && st2.get(i).ok()? == 1;
            let fb = ((q.x - p.x).powi(2) + (q.y - p.y).powi(2)).sqrt();
            let flow = ((n.x - p.x).powi(2) + (n.y - p.y).powi(2)).sqrt();
            (ok && fb <= o.max_fb_error && flow <= o.max_flow).then_some([n.x, n.y])
        })
        .collect())
}

fn detect(gray: &Mat, matte: &[u8], w: usize, h: usize, bbox: [usize; 4], o: &PointOptions) -> Result<Vec<[f32; 2]>, BuildError> {
    let mut mask = Mat::new_rows_cols_with_default(h as i32, w as i32, CV_8UC1, opencv::core::Scalar::all(0.0)).map_err(cv)?;
    {
        let m = mask.data_bytes_mut().map_err(cv)?;
        for y in bbox[1]..bbox[1] + bbox[3] {
            for x in bbox[0]..bbox[0] + bbox[2] {
                // Two pixels inside the silhouette: corners on its edge mix in the background.
                let at = |xx: usize, yy: usize| matte.get(yy * w + xx).is_some_and(|v| *v >= 128);
                let inside = x >= 2 && y >= 2 && x + 2 < w && y + 2 < h && at(x, y) && at(x - 2, y) && at(x + 2, y) && at(x, y - 2) && at(x, y + 2);
                m[y * w + x] = if inside { 255 } else { 0 };
            }
        }
    }
    let mut corners = Vector::<Point2f>::new();
    imgproc::good_features_to_track(gray, &mut corners, o.max_points, 0.001, o.min_distance, &mask, 3, true, 0.04).map_err(cv)?;
    Ok(corners.iter().map(|p| [p.x, p.y]).collect())
}

/// Per-frame points in frame coordinates and the sequential correspondences `(c → c+1)` and
/// `(c+1 → c)` between consecutive cuts. These points are OpenCV's, measured at pixel centres
/// (column `i` at `x = i`); the graph stores them in the core's continuous convention
/// ([`crate::core::mirror`]), converted in [`attach`].
#[derive(Debug, Clone)]
pub struct FramePoints {
    /// Points of each cut (frame pixels, pixel-centre convention).
    pub points: Vec<Vec<[f32; 2]>>,
    /// Forward correspondences of cut `c` to `c + 1` (when consecutive).
    pub forward: Vec<Vec<[u16; 2]>>,
    /// Backward correspondences of cut `c + 1` to `c`.
    pub backward: Vec<Vec<[u16; 2]>>,
    /// Whether cut `c`'s points were freshly detected (segment start or re-seed).
    pub seeded: Vec<bool>,
}

/// Tracks points through the cut frames (all in memory; [`PointTracker`] is the same a chunk at a
/// time). `mattes` is per frame from `first_frame` (full frame, ≥ 128 inside).
///
/// # Errors
/// OpenCV failures.
pub fn track_frames(frames: &[Vec<u8>], first_frame: u32, w: usize, h: usize, cuts: &[SpriteCut], mattes: &[Option<Vec<u8>>], o: &PointOptions) -> Result<FramePoints, BuildError> {
    let mut t = PointTracker::new(w, h, o);
    let inputs: Vec<(&SpriteCut, &[u8], &[u8])> = cuts.iter().map(|c| {
        let k = (c.frame - first_frame) as usize;
        (c, &frames[k][..], mattes[k].as_deref().unwrap_or(&[]))
    }).collect();
    t.push(&inputs)?;
    Ok(t.finish())
}

/// The point stage fed in frame order, a chunk of cuts at a time (Harris detection, LK tracking,
/// re-seeding with Eq. 5), holding only the last frame's grey image between chunks.
#[derive(Debug)]
pub struct PointTracker {
    w: usize,
    h: usize,
    o: PointOptions,
    /// The last cut's source frame and grey image.
    last: Option<(u32, Mat)>,
    /// Source frame where the current run of tracked points began.
    seg_start: u32,
    out: FramePoints,
}

impl PointTracker {
    /// A tracker for `w`×`h` frames.
    #[must_use]
    pub fn new(w: usize, h: usize, o: &PointOptions) -> PointTracker {
        PointTracker { w, h, o: o.clone(), last: None, seg_start: 0, out: FramePoints { points: Vec::new(), forward: Vec::new(), backward: Vec::new(), seeded: Vec::new() } }
    }

    /// Adds cuts in frame order, each with its frame (RGB8) and the frame's figure matte (full
    /// frame, ≥ 128 inside); their grey images are made in parallel.
    ///
    /// # Errors
    /// OpenCV failures.
    pub fn push(&mut self, cuts: &[(&SpriteCut, &[u8], &[u8])]) -> Result<(), BuildError> {
        let (w, h) = (self.w, self.h);
        let grays: Vec<Mat> = cuts.par_iter().map(|(_, f, _)| gray_mat(f, w, h)).collect::<Result<_, _>>()?;
        for ((cut, _, matte), gray) in cuts.iter().zip(grays) {
            self.push_one(cut, matte, gray)?;
        }
        Ok(())
    }

    fn push_one(&mut self, cut: &SpriteCut, matte: &[u8], gray: Mat) -> Result<(), BuildError> {
        let (w, h, o) = (self.w, self.h, &self.o);
        let f = cut.frame;
        let b = cut.bbox;
        let bbox = [b.x as usize, b.y as usize, b.w as usize, b.h as usize];
        let inside = |p: [f32; 2]| {
            let (x, y) = (p[0].round() as i64, p[1].round() as i64);
            x >= 0 && y >= 0 && (x as usize) < w && (y as usize) < h && matte.get(y as usize * w + x as usize).is_some_and(|v| *v >= 128)
        };
        let out = &mut self.out;
        let c = out.points.len();
        out.forward.push(Vec::new());
        out.backward.push(Vec::new());
        let prev = self.last.take().filter(|(pf, _)| pf + 1 == f);
        let Some((_, prev_gray)) = prev else {
            self.seg_start = f;
            out.seeded.push(true);
            out.points.push(detect(&gray, matte, w, h, bbox, o)?);
            self.last = Some((f, gray));
            return Ok(());
        };
        let tracked: Vec<Option<[f32; 2]>> = track(&prev_gray, &gray, &out.points[c - 1], o)?.into_iter().map(|p| p.filter(|&p| inside(p))).collect();
        // Re-seed every N frames, and early when occlusion has eaten most of the set.
        let survivors = tracked.iter().flatten().count();
        let starved = survivors < 8.max(out.points[c - 1].len() / 3);
        if starved {
            self.seg_start = f;
        }
        if starved || (f - self.seg_start).is_multiple_of(o.reseed_every.max(1)) {
            // Re-seed: a fresh set, joined to the tracked one both ways by Eq. (5).
            let fresh = detect(&gray, matte, w, h, bbox, o)?;
            out.seeded.push(true);
            let (fw, bw) = correspondences(&tracked, &fresh, o.map_gate);
            out.forward[c - 1] = fw;
            out.backward[c - 1] = bw;
            out.points.push(fresh);
        } else {
            out.seeded.push(false);
            let mut kept = Vec::new();
            for (k, p) in tracked.iter().enumerate() {
                if let Some(p) = p {
                    out.forward[c - 1].push([k as u16, kept.len() as u16]);
                    out.backward[c - 1].push([kept.len() as u16, k as u16]);
                    kept.push(*p);
                }
            }
            out.points.push(kept);
        }
        self.last = Some((f, gray));
        Ok(())
    }

    /// The points of every cut pushed.
    #[must_use]
    pub fn finish(self) -> FramePoints {
        self.out
    }
}

/// The correspondences between the feature points of nodes `a` and `b` when `S_b` is placed on
/// `S_a` by `(d, s)` (Sec. III-C): `S_a`'s points carried into `S_b` by the placement, refined by
/// pyramidal Lucas–Kanade between `S_a` drawn in `S_b`'s frame and `S_b` (`ga`, `gb` their grey
/// images), then mapped to `S_b`'s nearest point within the gate by Eq. (5): pairs `[k, k′]`.
///
/// # Errors
/// OpenCV failures.
#[allow(clippy::too_many_arguments)]
pub fn across(graph: &MotionGraph, a: usize, b: usize, d: [f32; 2], s: f32, ga: &Mat, gb: &Mat, o: &PointOptions) -> Result<Vec<[u16; 2]>, BuildError> {
    let (na, nb) = (&graph.nodes[a], &graph.nodes[b]);
    // LK works at pixel centres: carry in continuous coordinates, then convert.
    let carried: Vec<[f32; 2]> = graph.points[a].iter().map(|&p| to_pixel_centres(carry(p, na.anchor, d, s, nb.anchor))).collect();
    // S_a drawn in S_b's frame: p′ = p / s + t with t = A_b − (A_a + d) / s (continuous
    // coordinates); at pixel centres (p = c + ½) the offset gains ½ / s − ½.
    let t = [nb.anchor[0] - (na.anchor[0] + d[0]) / s + 0.5 / s - 0.5, nb.anchor[1] - (na.anchor[1] + d[1]) / s + 0.5 / s - 0.5];
    let m = Mat::from_slice_2d(&[[1.0 / f64::from(s), 0.0, f64::from(t[0])], [0.0, 1.0 / f64::from(s), f64::from(t[1])]]).map_err(cv)?;
    let mut warped = Mat::default();
    imgproc::warp_affine(ga, &mut warped, &m, Size::new(nb.bbox.w as i32, nb.bbox.h as i32), imgproc::INTER_LINEAR, opencv::core::BORDER_CONSTANT, opencv::core::Scalar::all(0.0)).map_err(cv)?;
    let refined = track(&warped, gb, &carried, o)?;
    let targets = &graph.points[b];
    Ok(refined.iter().enumerate().filter_map(|(k, p)| p.and_then(|p| nearest(targets, from_pixel_centres(p), o.map_gate)).map(|k2| [k as u16, k2 as u16])).collect())
}

/// A sprite's grey image for [`across`].
///
/// # Errors
/// OpenCV failures.
pub fn grey(sprite: &crate::core::graph::SpriteImage) -> Result<Mat, BuildError> {
    sprite_gray(&sprite.rgba, sprite.width as usize, sprite.height as usize)
}

/// Fills `graph.points` and `graph.matches` from the tracked frame points: sequential edges take
/// the tracking correspondences (mirrored nodes the same, with mirrored points); crossover edges
/// carry the source sprite's points by the edge's `(d, s)`, refine them by optical flow from the
/// carried sprite to the destination sprite, and map them by Eq. (5).
///
/// # Errors
/// OpenCV failures.
pub fn attach(graph: &mut MotionGraph, cuts: &[SpriteCut], fp: &FramePoints, o: &PointOptions, source: &dyn SpriteSource) -> Result<(), BuildError> {
    let cut_of: HashMap<u32, usize> = cuts.iter().enumerate().map(|(i, c)| (c.frame, i)).collect();
    let node_cut: Vec<usize> = graph.nodes.iter().map(|n| cut_of[&n.source_frame]).collect();
    graph.points = graph
        .nodes
        .iter()
        .zip(&node_cut)
        .map(|(n, &c)| {
            // In the original sprite's continuous coordinates; a mirrored node's points flip with
            // its sprite (its box is the original's, flipped about the frame).
            let orig = cuts[c].bbox;
            let local: Vec<[f32; 2]> = fp.points[c].iter().map(|&p| from_pixel_centres(p)).map(|p| [p[0] - orig.x as f32, p[1] - orig.y as f32]).collect();
            if n.mirrored {
                Mirror::new(n.bbox.w).points(&local)
            } else {
                local
            }
        })
        .collect();
    // Each crossover's two sprites are read and made grey when the edge is refined: the grey
    // images of every sprite at once would be a quarter of their pixels again.
    let g: &MotionGraph = graph;
    let gray = |i: usize| -> Result<Mat, BuildError> {
        let s = source.sprite(g, i).map_err(|cause| BuildError::SpriteStore { what: format!("reading sprite {i} back"), cause })?;
        grey(&s)
    };
    let matches: Vec<Vec<[u16; 2]>> = g
        .edges
        .par_iter()
        .map(|e| {
            let (a, b) = (e.from as usize, e.to as usize);
            let (ca, cb) = (node_cut[a], node_cut[b]);
            if e.kind == EdgeKind::Sequential {
                let m = if cb == ca + 1 { fp.forward[ca].clone() } else if ca == cb + 1 { fp.backward[cb].clone() } else { Vec::new() };
                return Ok(m);
            }
            across(g, a, b, e.d, e.s, &gray(a)?, &gray(b)?, o)
        })
        .collect::<Result<_, BuildError>>()?;
    graph.matches = matches;
    Ok(())
}
