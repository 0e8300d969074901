//! The synthetic actor synthesised and built once, then scored against its ground truth
//! (`bench quality`, `bench build`, `bench points`).

use crate::build::{BuildOptions, BuildReport};
use crate::core::graph::MotionGraph;
use crate::tools::quality::{self, PointQuality, Quality};
use crate::tools::synth::Truth;
use anyhow::Result;
use serde::Serialize;
use std::path::{Path, PathBuf};

/// A built synthetic actor: its data folder, truth, graph and build report.
#[derive(Debug)]
pub struct BuiltActor {
    /// Where the frames, masks and part maps are.
    pub dir: PathBuf,
    /// Frames synthesised.
    pub frames: u32,
    /// Width of the clip (height is ¾ of it).
    pub width: u32,
    /// The ground truth.
    pub truth: Truth,
    /// The options the build ran with.
    pub opts: BuildOptions,
    /// The graph built.
    pub graph: MotionGraph,
    /// What the build reported.
    pub report: BuildReport,
    /// Wall seconds of the whole build.
    pub wall_seconds: f64,
    _tmp: Option<tempfile::TempDir>,
}

/// Synthesises the actor (seed 1) into `keep` (or a temporary folder) and builds its graph with
/// the default options.
///
/// # Errors
/// Synthesis, build and I/O failures.
pub fn build_actor(frames: u32, width: u32, keep: Option<&Path>, progress: bool) -> Result<BuiltActor> {
    let tmp = if keep.is_none() { Some(tempfile::tempdir()?) } else { None };
    let dir = keep.map_or_else(|| tmp.as_ref().map(|t| t.path().to_path_buf()).unwrap_or_default(), Path::to_path_buf);
    std::fs::create_dir_all(&dir)?;
    let truth = crate::tools::synth::write_clip(&dir, frames, width, 1, false)?;
    let opts = BuildOptions { progress, ..Default::default() };
    let t = std::time::Instant::now();
    let (graph, report) = crate::build::build(&dir.join("frames/frame_%04d.png"), &dir.join("bench.sgraph"), &opts)?;
    let wall_seconds = t.elapsed().as_secs_f64();
    Ok(BuiltActor { dir, frames, width, truth, opts, graph, report, wall_seconds, _tmp: tmp })
}

/// Reads `folder/prefix_NNNN.png` for every frame as grey bytes.
fn grey_images(b: &BuiltActor, folder: &str, prefix: &str) -> Result<Vec<Vec<u8>>> {
    (0..b.frames).map(|f| Ok(image::open(b.dir.join(format!("{folder}/{prefix}_{f:04}.png")))?.to_luma8().into_raw())).collect()
}

/// Segmentation IoU, crossover precision and recall, sequential d error (see [`quality`]).
///
/// # Errors
/// When the true masks cannot be read.
pub fn quality(b: &BuiltActor) -> Result<Quality> {
    let masks = grey_images(b, "masks", "mask")?;
    let (iou, iou_worst) = quality::segmentation_iou(&b.report.masks, &masks);
    let frame_of: Vec<u32> = b.report.cuts.iter().map(|c| c.frame).collect();
    let (crossover_precision, crossover_recall, pairs_true) = quality::crossover_scores(&b.report.assemble.pairs, &frame_of, &b.truth, b.opts.matching.min_gap);
    let (sequential_d_error_px, sequential_root_error_px) = quality::sequential_errors(&b.graph, &b.truth);
    Ok(Quality { iou, iou_worst, crossover_precision, crossover_recall, pairs_found: b.report.assemble.pairs.len(), pairs_true, sequential_d_error_px, sequential_root_error_px })
}

/// Feature points: tracking error against the truth, crossover correspondences on the same part.
///
/// # Errors
/// When the true part maps cannot be read.
pub fn points(b: &BuiltActor) -> Result<PointQuality> {
    let parts = grey_images(b, "parts", "parts")?;
    let frames: Vec<u32> = b.report.cuts.iter().map(|c| c.frame).collect();
    let fp = &b.report.frame_points;
    Ok(quality::point_quality(&b.truth, &parts, &frames, &fp.points, &fp.forward, &fp.seeded, &b.graph))
}

/// `bench build --json`: milliseconds per frame per stage and the shortlist's recall.
#[derive(Debug, Clone, Serialize)]
pub struct BuildSpeed {
    /// Frames read.
    pub frames: usize,
    /// Wall time of the whole build per frame.
    pub ms_per_frame: f64,
    /// Decoding per frame.
    pub decode_ms_per_frame: f64,
    /// Segmentation per frame.
    pub segment_ms_per_frame: f64,
    /// Crossover matching and attributes per frame.
    pub match_ms_per_frame: f64,
    /// Feature points per frame.
    pub points_ms_per_frame: f64,
    /// Writing per frame.
    pub write_ms_per_frame: f64,
    /// Share of the exhaustive matcher's pairs that the shortlist keeps.
    pub shortlist_recall: f64,
    /// Pairs exhaustive matching finds.
    pub exhaustive_pairs: usize,
    /// Exhaustive matching per frame.
    pub exhaustive_match_ms_per_frame: f64,
    /// Worker threads.
    pub threads: usize,
}

/// Stage timings of the build, and the shortlist's recall against exhaustive matching.
#[must_use]
pub fn speed(b: &BuiltActor) -> BuildSpeed {
    let mut matching = b.opts.matching.clone();
    matching.shortlist = 0;
    let shapes = crate::build::assemble::shapes(&b.report.cuts);
    let t = std::time::Instant::now();
    let (exhaustive, _, _) = crate::build::crossover::find_pairs(&shapes, &matching);
    let exhaustive_s = t.elapsed().as_secs_f64();
    let found = |p: &crate::build::crossover::Pair| b.report.assemble.pairs.iter().any(|q| q.a == p.a && q.b == p.b && q.mirror == p.mirror);
    let kept = exhaustive.iter().filter(|p| found(p)).count();
    let shortlist_recall = if exhaustive.is_empty() { 1.0 } else { kept as f64 / exhaustive.len() as f64 };
    let n = b.report.frames.max(1) as f64;
    let s = b.report.seconds;
    BuildSpeed {
        frames: b.report.frames,
        ms_per_frame: b.wall_seconds * 1000.0 / n,
        decode_ms_per_frame: s.decode * 1000.0 / n,
        segment_ms_per_frame: s.segment * 1000.0 / n,
        match_ms_per_frame: s.matching * 1000.0 / n,
        points_ms_per_frame: s.points * 1000.0 / n,
        write_ms_per_frame: s.write * 1000.0 / n,
        shortlist_recall,
        exhaustive_pairs: exhaustive.len(),
        exhaustive_match_ms_per_frame: exhaustive_s * 1000.0 / n,
        threads: rayon::current_num_threads(),
    }
}
