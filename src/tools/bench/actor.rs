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

/// Synthesises the standard actor (seed 1) into `keep` (or a temporary folder) and builds its
/// graph with the default options.
///
/// # Errors
/// Synthesis, build and I/O failures.
pub fn build_actor(frames: u32, width: u32, keep: Option<&Path>, progress: bool, base: &BuildOptions) -> Result<BuiltActor> {
    build_seed(1, frames, width, keep, progress, base)
}

/// [`build_actor`] for the actor of `seed`; an actor whose style is compressed is built from the
/// mp4 written beside its frames.
///
/// # Errors
/// Synthesis, build and I/O failures.
pub fn build_seed(seed: u64, frames: u32, width: u32, keep: Option<&Path>, progress: bool, base: &BuildOptions) -> Result<BuiltActor> {
    let tmp = if keep.is_none() { Some(tempfile::tempdir()?) } else { None };
    let dir = keep.map_or_else(|| tmp.as_ref().map(|t| t.path().to_path_buf()).unwrap_or_default(), Path::to_path_buf);
    std::fs::create_dir_all(&dir)?;
    let compressed = crate::tools::synth::Style::from_seed(seed).compressed;
    let truth = crate::tools::synth::write_clip(&dir, frames, width, seed, compressed)?;
    let opts = BuildOptions { progress, ..base.clone() };
    let input = if compressed { dir.join("video.mp4") } else { dir.join("frames/frame_%04d.png") };
    let t = std::time::Instant::now();
    let (graph, report) = crate::build::build(&input, &dir.join("bench.sgraph"), &opts)?;
    let wall_seconds = t.elapsed().as_secs_f64();
    Ok(BuiltActor { dir, frames, width, truth, opts, graph, report, wall_seconds, _tmp: tmp })
}

/// Reads `folder/prefix_NNNN.png` for every frame as grey bytes.
fn grey_images(b: &BuiltActor, folder: &str, prefix: &str) -> Result<Vec<Vec<u8>>> {
    (0..b.frames).map(|f| Ok(image::open(b.dir.join(format!("{folder}/{prefix}_{f:04}.png")))?.to_luma8().into_raw())).collect()
}

/// The `--max-landmark-distance` settings [`quality`] scores the landmark check at.
pub const LANDMARK_SETTINGS: [f64; 3] = [0.05, 0.08, 0.12];

/// Segmentation IoU, crossover precision and recall, sequential d error (see [`quality`]); with
/// landmarks, the same with the landmark check at each of [`LANDMARK_SETTINGS`].
///
/// # Errors
/// When the true masks cannot be read.
pub fn quality(b: &BuiltActor) -> Result<Quality> {
    let masks = grey_images(b, "masks", "mask")?;
    let (iou, iou_worst) = quality::segmentation_iou(&b.report.masks, &masks);
    let (w, h) = (b.width as usize, masks.first().map_or(0, |m| m.len() / (b.width as usize).max(1)));
    let framing = quality::framing(&b.report.masks, &masks, w, h);
    let frames = quality::frame_scores(&b.report.masks, &masks, w, h);
    let frame_of: Vec<u32> = b.report.cuts.iter().map(|c| c.frame).collect();
    let (crossover_precision, crossover_recall, pairs_true) = quality::crossover_scores(&b.report.assemble.pairs, &frame_of, &b.truth, b.opts.matching.min_gap);
    let (sequential_d_error_px, sequential_root_error_px) = quality::sequential_errors(&b.graph, &b.truth);
    let landmark_check = if b.report.cuts.iter().any(|c| !c.landmarks.is_empty()) {
        let shapes = crate::build::assemble::shapes(&b.report.cuts);
        LANDMARK_SETTINGS
            .iter()
            .map(|&x| {
                let opts = crate::build::crossover::MatchOptions { max_landmark_distance: Some(x), ..b.opts.matching.clone() };
                let (pairs, _, _) = crate::build::crossover::find_pairs(&shapes, &opts);
                let (p, r, _) = quality::crossover_scores(&pairs, &frame_of, &b.truth, b.opts.matching.min_gap);
                quality::LandmarkCheck { max_landmark_distance: x, crossover_precision: p, crossover_recall: r, pairs_found: pairs.len() }
            })
            .collect()
    } else {
        Vec::new()
    };
    Ok(Quality { iou, iou_worst, framing, crossover_precision, crossover_recall, pairs_found: b.report.assemble.pairs.len(), pairs_true, sequential_d_error_px, sequential_root_error_px, landmark_check, frames })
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
    /// Share of the exhaustive matcher's pairs with a pair of the shortlisted matching within
    /// [`quality::RECALL_TOLERANCE`] sprites of both its sprites (same mirror family): the same
    /// transition, one or two frames off, as crossover recall counts it.
    pub shortlist_recall_nearby: f64,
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
    let tol = quality::RECALL_TOLERANCE.unsigned_abs() as usize;
    let near = |p: &crate::build::crossover::Pair| b.report.assemble.pairs.iter().any(|q| q.mirror == p.mirror && q.a.abs_diff(p.a) <= tol && q.b.abs_diff(p.b) <= tol);
    let kept_nearby = exhaustive.iter().filter(|p| near(p)).count();
    let shortlist_recall_nearby = if exhaustive.is_empty() { 1.0 } else { kept_nearby as f64 / exhaustive.len() as f64 };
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
        shortlist_recall_nearby,
        exhaustive_pairs: exhaustive.len(),
        exhaustive_match_ms_per_frame: exhaustive_s * 1000.0 / n,
        threads: rayon::current_num_threads(),
    }
}

/// One actor of `bench quality --seeds`.
#[derive(Debug, Clone, Serialize)]
pub struct SeedQuality {
    /// The actor's seed.
    pub seed: u64,
    /// Figure size relative to the standard actor.
    pub scale: f32,
    /// Background kind (0 textured, 1 cluttered, 2 ground plane).
    pub background: u8,
    /// Sensor noise, 8-bit codes.
    pub noise: f32,
    /// Camera blur, pixels.
    pub blur: f32,
    /// Whether it was built from an mp4.
    pub compressed: bool,
    /// Mean segmentation IoU.
    pub iou: f64,
    /// Worst frame's IoU.
    pub iou_worst: f64,
    /// IoU where the whole figure is in view, and the frames skipped at the edge.
    pub framing: quality::Framing,
    /// Crossover precision.
    pub crossover_precision: f64,
    /// Crossover recall (one representative per truly similar stretch).
    pub crossover_recall: f64,
    /// Crossover edges per node of the graph.
    pub crossovers_per_node: f64,
    /// Share of the exhaustive matcher's pairs the shortlist keeps.
    pub shortlist_recall: f64,
    /// The same, counting a pair a few frames off as kept ([`BuildSpeed::shortlist_recall_nearby`]).
    pub shortlist_recall_nearby: f64,
    /// The factor the calibrated thresholds were loosened by (1: not).
    pub loosened: f64,
    /// With landmarks (the learned segmenter), precision and recall with the landmark check on at
    /// each of [`LANDMARK_SETTINGS`].
    #[serde(skip_serializing_if = "Vec::is_empty")]
    pub landmark_check: Vec<quality::LandmarkCheck>,
    /// Each frame's score (`bench quality --per-frame`).
    #[serde(skip)]
    pub frames: Vec<quality::FrameScore>,
}

/// Mean and worst over the seeds of `bench quality --seeds`.
#[derive(Debug, Clone, Serialize)]
pub struct FamilySummary {
    /// Segmentation IoU.
    pub iou: f64,
    /// Segmentation IoU where the whole figure is in view.
    pub iou_inside: f64,
    /// Crossover precision.
    pub crossover_precision: f64,
    /// Crossover recall.
    pub crossover_recall: f64,
    /// Crossover edges per node.
    pub crossovers_per_node: f64,
    /// Shortlist recall.
    pub shortlist_recall: f64,
    /// Shortlist recall, a few frames off counting as kept.
    pub shortlist_recall_nearby: f64,
}

/// `bench quality --seeds A..B --json`.
#[derive(Debug, Clone, Serialize)]
pub struct FamilyQuality {
    /// Each actor.
    pub seeds: Vec<SeedQuality>,
    /// Means over the actors.
    pub mean: FamilySummary,
    /// The worst actor's value of each (the lowest).
    pub worst: FamilySummary,
}

/// Builds and scores the actor of each seed (see [`build_seed`], [`quality`] and [`speed`]),
/// calling `done` after each.
///
/// # Errors
/// The first actor that fails to synthesise or build.
pub fn family(seeds: &[u64], frames: u32, width: u32, base: &BuildOptions, done: &dyn Fn(&SeedQuality)) -> Result<FamilyQuality> {
    let mut out = Vec::new();
    for &seed in seeds {
        let b = build_seed(seed, frames, width, None, false, base)?;
        let q = quality(&b)?;
        let sp = speed(&b);
        let st = crate::tools::synth::Style::from_seed(seed);
        let crossovers = b.graph.edges.iter().filter(|e| e.kind == crate::core::graph::EdgeKind::Crossover).count();
        let s = SeedQuality {
            seed,
            scale: st.scale,
            background: st.background,
            noise: st.noise,
            blur: st.blur,
            compressed: st.compressed,
            iou: q.iou,
            iou_worst: q.iou_worst,
            framing: q.framing.clone(),
            crossover_precision: q.crossover_precision,
            crossover_recall: q.crossover_recall,
            crossovers_per_node: crossovers as f64 / b.graph.nodes.len().max(1) as f64,
            shortlist_recall: sp.shortlist_recall,
            shortlist_recall_nearby: sp.shortlist_recall_nearby,
            loosened: b.report.assemble.calibration.loosened,
            landmark_check: q.landmark_check.clone(),
            frames: q.frames.clone(),
        };
        done(&s);
        out.push(s);
    }
    let n = out.len().max(1) as f64;
    let fold = |f: &dyn Fn(&SeedQuality) -> f64| (out.iter().map(f).sum::<f64>() / n, out.iter().map(f).fold(f64::INFINITY, f64::min));
    let inside = fold(&|s| s.framing.iou_inside);
    let (iou, crossover_precision, crossover_recall, crossovers_per_node, shortlist_recall, nearby) = (fold(&|s| s.iou), fold(&|s| s.crossover_precision), fold(&|s| s.crossover_recall), fold(&|s| s.crossovers_per_node), fold(&|s| s.shortlist_recall), fold(&|s| s.shortlist_recall_nearby));
    Ok(FamilyQuality {
        mean: FamilySummary { iou_inside: inside.0, iou: iou.0, crossover_precision: crossover_precision.0, crossover_recall: crossover_recall.0, crossovers_per_node: crossovers_per_node.0, shortlist_recall: shortlist_recall.0, shortlist_recall_nearby: nearby.0 },
        worst: FamilySummary { iou_inside: inside.1, iou: iou.1, crossover_precision: crossover_precision.1, crossover_recall: crossover_recall.1, crossovers_per_node: crossovers_per_node.1, shortlist_recall: shortlist_recall.1, shortlist_recall_nearby: nearby.1 },
        seeds: out,
    })
}
