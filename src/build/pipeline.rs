//! `spritegraph build`: from a video to a 2D motion graph (Sec. III of Kobayashi et al.), the
//! stages run in order.
//!
//! Stages, each with a progress bar and a timing: **decode** ([`super::video`], OpenCV),
//! **segment** (clip-level median background → difference mask → main figure tracked by its box →
//! GrabCut refinement in [`super::grabcut`] → soft matte), **match** (crossover edges, coarse to
//! fine, [`super::crossover`]), **attributes** and graph assembly ([`super::assemble`]), **points**
//! ([`super::tracking`]), **write** (atomic, [`crate::core::format::write_file`]).
//!
//! Decode, segment and points go a chunk of frames at a time ([`chunk_frames`]). With the
//! learned segmenter the person tracker, sequential frame to frame, runs one chunk ahead of
//! GrabCut's parallel refinement (`refine_chunk`), on a thread of its own.

use super::{backdrop, moving_backdrop, grabcut, shots, tracking as points, video};
use crate::build::assemble::{assemble_graph, shape_of, AssembleReport, SpriteCut};
use crate::build::crossover::SpriteShape;
use crate::build::sprite_store::SpriteStore;
use crate::build::crossover::MatchOptions;
use crate::core::graph::{BBox, GraphMeta, MotionGraph, SpriteImage};
use crate::build::person::{self, PoseModel};
use crate::build::segment;
use indicatif::{ProgressBar, ProgressDrawTarget, ProgressStyle};
use rayon::prelude::*;
use std::path::{Path, PathBuf};
use std::sync::atomic::{AtomicUsize, Ordering};
use std::time::Instant;

/// Everything that can stop a build.
#[derive(Debug, thiserror::Error)]
pub enum BuildError {
    /// The input could not be opened or decoded.
    #[error("cannot read video {path}: {why}")]
    Video {
        /// The input.
        path: String,
        /// What went wrong.
        why: String,
    },
    /// The input has no frames (in the chosen range).
    #[error("video {path} has no frames in the chosen range")]
    EmptyVideo {
        /// The input.
        path: String,
    },
    /// No moving figure was found in any frame.
    #[error("no moving figure found: no frame differs from the background by more than the threshold over at least {min_area} pixels")]
    NoFigure {
        /// The minimum blob area used.
        min_area: usize,
    },
    /// Every frame's figure touched the frame's edge.
    #[error("the figure touches the frame's edge in all {frames} frames where one was found (cut off by the frame, so only fragments); pass --keep-cut-off to use them anyway, or --roi to leave out what crowds the edge")]
    AllCutOff {
        /// Frames with a figure.
        frames: usize,
    },
    /// The learned segmenter kept figures only where the pose model saw no body: the selfie
    /// model's alone, in a clip where no kept frame shows a whole person to the pose model (a
    /// close-up of a face or a hand).
    #[error("no kept frame of the {frames} read shows a whole person: the pose model saw no body in any of them, and what the selfie model found alone there (in {selfie} frames) is a part of a person at most (a close-up of a face or a hand, someone cut off by the frame); film the whole person, or try `--seed-box`, `--keep-cut-off` or `--segmenter classic`")]
    NoWholePerson {
        /// Frames read.
        frames: usize,
        /// Figures kept from the selfie model alone.
        selfie: usize,
    },
    /// The learned segmenter found no person in any frame.
    #[error("no person found in any of the {frames} frames by the learned segmenter (selfie and pose models); try `--seed-box` or `--segmenter classic`")]
    NoPerson {
        /// Frames read.
        frames: usize,
    },
    /// A learned model could not be loaded or run.
    #[error(transparent)]
    Learned(#[from] super::learned::LearnedError),
    /// The clean plate could not be used.
    #[error("clean plate {path}: {why}")]
    Plate {
        /// The file.
        path: String,
        /// What is wrong.
        why: String,
    },
    /// A user matte could not be used.
    #[error("matte {path}: {why}")]
    Matte {
        /// The file.
        path: String,
        /// What is wrong.
        why: String,
    },
    /// A matte could not be written to `--write-mattes`.
    #[error("writing matte {path}: {why}")]
    WriteMatte {
        /// The file.
        path: String,
        /// What went wrong.
        why: String,
    },
    /// An option is out of range.
    #[error("{0}")]
    BadOption(String),
    /// OpenCV failed during segmentation.
    #[error("segmentation failed: {0}")]
    Segment(String),
    /// The sprites kept on disk during the build ([`super::sprite_store`], an unnamed temporary
    /// file in the output's folder) could not be written or read back.
    #[error("{what} (the sprites kept on disk during the build): {cause}")]
    SpriteStore {
        /// What was being done.
        what: String,
        /// Why it failed.
        cause: std::io::Error,
    },
    /// Writing the graph failed (nothing is left at the output path).
    #[error(transparent)]
    Write(#[from] crate::core::format::FormatError),
}

/// How the figure is cut out of each frame.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub enum Segmenter {
    /// MediaPipe's person models, refined by GrabCut ([`super::person`]).
    Learned,
    /// Clip-median background, difference mask, GrabCut ([`super::segment`]).
    #[default]
    Classic,
    /// The user's own mattes ([`BuildOptions::mattes`]).
    Mattes,
}

/// The classic segmenter's background model (without a clean plate).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub enum ClassicBackground {
    /// The per-pixel median of the samples with the least motion around the pixel
    /// ([`segment::least_motion_background`]): survives a person who stays put and keeps moving,
    /// but a shaking camera makes it pick the few still moments, which can leave strips of
    /// background in the figure (measured on the held-out clips: the README, "A background that survives a person who stays put").
    LeastMotion,
    /// The plain per-pixel median of the samples ([`segment::median_background`]).
    #[default]
    Median,
}

/// Build options (validated from the command line).
#[derive(Debug, Clone)]
pub struct BuildOptions {
    /// Frame range and shaping.
    pub read: video::ReadOptions,
    /// Difference threshold against the background, in 8-bit codes.
    pub threshold: u8,
    /// Smallest blob kept as the figure, in pixels.
    pub min_area: usize,
    /// GrabCut iterations (0 = background model only).
    pub grabcut_iterations: i32,
    /// Frames sampled for the classic segmenter's background.
    pub background_samples: usize,
    /// How the classic segmenter makes its background from the samples (without a plate).
    pub classic_background: ClassicBackground,
    /// The classic segmenter drops burned-in overlays (a counter, a caption) that differ from the
    /// background: components pinned to the screen by static edges ([`super::overlay`]). Off by
    /// default: a thin limb held still for as long is dropped too (see the module).
    pub reject_overlays: bool,
    /// A clean plate (the scene without the person, an RGB image of the frames' size after the
    /// region of interest and downscale) to use as the classic segmenter's background instead of
    /// the clip median, which absorbs a person who stays put.
    pub plate: Option<PathBuf>,
    /// Keyframe mattes for the classic segmenter (see [`super::key_mattes`]): a folder of grey
    /// images named by the frame they belong to (counted from the first frame read).
    pub key_mattes: Option<PathBuf>,
    /// Seed rectangle x, y, w, h: the figure's box in the first frame.
    pub seed_box: Option<[usize; 4]>,
    /// Folder of user mattes (one grey image per frame, `NNNN.png` or sorted names); when set,
    /// the mattes are used whatever `segmenter` says.
    pub mattes: Option<PathBuf>,
    /// The segmenter (the library default is the classic one; the CLI picks the learned one when
    /// its models are present).
    pub segmenter: Segmenter,
    /// The pose landmark model of the learned segmenter.
    pub model: PoseModel,
    /// Where the learned segmenter's models are.
    pub models: PathBuf,
    /// Crossover matching.
    pub matching: MatchOptions,
    /// Feature points (Sec. IV-A).
    pub points: points::PointOptions,
    /// In-between sprites (Sec. V) for the pairs of [`MatchOptions::inbetween_band`].
    pub inbetweens: super::inbetween::InbetweenOptions,
    /// Keep figures that touch the frame's edge (by default such a frame is skipped: the figure
    /// is cut off by the frame, and a fragment must not pass for the figure).
    pub keep_cut_off: bool,
    /// Keep every frame's full-frame figure mask in [`BuildReport::masks`] and every cut's pixels
    /// in [`BuildReport::cuts`] (for scoring against a truth); off, the report holds `None` per
    /// frame and cuts without pixels, so the build holds one copy of the sprites and no
    /// full-frame buffer per frame.
    pub keep_masks: bool,
    /// Write each frame's matte (0–255, the frame's size; black where no figure was found) into
    /// this folder as `matte_NNNNN.png`, NNNNN counting the frames read from 0: the folder is then
    /// `--mattes` input for the same read options, for a user to correct a few mattes and rebuild.
    pub write_mattes: Option<PathBuf>,
    /// The learned segmenter also consults a background model (a low-resolution clip median, read
    /// in a first pass over the video) for the parts of the figure the models missed, where the
    /// camera holds still ([`super::backdrop`]).
    pub background_model: bool,
    /// Where the camera moved through the clip, the learned segmenter's detection and refinement
    /// take each frame's view of the scene's mosaic for its background instead of the clip
    /// median ([`super::moving_backdrop`]). On by default; off (`--no-moving-camera-background`)
    /// the camera's path is not followed.
    pub moving_camera_background: bool,
    /// Which shot of a clip cut together from several the build keeps ([`shots`]): the longest
    /// by default (the first with a seed box), the frames of the others skipped and reported.
    /// Not looked for with the user's mattes (`mattes`, `key_mattes`), which are per frame.
    pub shot: shots::ShotChoice,
    /// Show progress bars.
    pub progress: bool,
}

impl Default for BuildOptions {
    fn default() -> Self {
        BuildOptions { read: video::ReadOptions { downscale: 1, ..Default::default() }, threshold: 28, min_area: 400, grabcut_iterations: 1, background_samples: 41, classic_background: ClassicBackground::Median, reject_overlays: false, plate: None, key_mattes: None, seed_box: None, mattes: None, segmenter: Segmenter::Classic, model: PoseModel::Full, models: super::learned::default_model_dir(), matching: MatchOptions::default(), points: points::PointOptions::default(), inbetweens: super::inbetween::InbetweenOptions::default(), keep_cut_off: false, keep_masks: true, write_mattes: None, background_model: true, moving_camera_background: true, shot: shots::ShotChoice::Longest, progress: true }
    }
}

/// Seconds per stage.
#[derive(Debug, Clone, Copy, Default, serde::Serialize)]
pub struct StageSeconds {
    /// Decoding.
    pub decode: f64,
    /// Background model and segmentation.
    pub segment: f64,
    /// Crossover matching and graph assembly.
    pub matching: f64,
    /// Feature points and their correspondences.
    pub points: f64,
    /// Writing the file.
    pub write: f64,
}

/// What a build did.
#[derive(Debug, Clone)]
pub struct BuildReport {
    /// Frames read.
    pub frames: usize,
    /// Frames where a figure was cut.
    pub cut_frames: usize,
    /// Source frames skipped because their figure touched the frame's edge (cut off).
    pub cut_off_frames: Vec<u32>,
    /// Source frames skipped by the learned segmenter because the figure in the person's place
    /// had someone else's colours ([`super::identity`]): another person close by or in front.
    pub someone_else_frames: Vec<u32>,
    /// Source frames skipped by the learned segmenter because the figure the pose model saw there,
    /// in doubt, was mostly the scene behind it (the person hidden behind something).
    pub hidden_frames: Vec<u32>,
    /// Source frames whose sprite keeps no body landmarks because more than [`LANDMARKS_OFF`] of
    /// its figure lies off them (the pose model's landmarks someone else's or wrong, or a piece
    /// of the scene in the figure): the sprites to look at first.
    pub off_body_frames: Vec<u32>,
    /// The shots found in the frames asked for, each as its first and last source frame (one
    /// where the clip has no cut; none where cuts were not looked for, [`BuildOptions::shot`]).
    pub shots: Vec<[u32; 2]>,
    /// The index into `shots` of the one the build read (the frames of the others skipped).
    pub shot_kept: Option<usize>,
    /// Per-stage seconds.
    pub seconds: StageSeconds,
    /// Matching report.
    pub assemble: AssembleReport,
    /// What inserting in-between sprites did (Sec. V).
    pub inbetweens: super::inbetween::InbetweenReport,
    /// The cut-out masks, full frame, per frame (for quality checks).
    pub masks: Vec<Option<Vec<u8>>>,
    /// The cut sprites (originals), in frame order.
    pub cuts: Vec<SpriteCut>,
    /// Frame width.
    pub width: u32,
    /// The tracked points per cut (frame pixels) and sequential correspondences.
    pub frame_points: points::FramePoints,
    /// The learned segmenter's fall-backs (`None` with another segmenter).
    pub learned: Option<person::TrackCounts>,
    /// Components the classic segmenter dropped as burned-in overlays ([`super::overlay`]), over
    /// all frames.
    pub overlays_dropped: usize,
}

impl BuildReport {
    /// Whether the learned segmenter met someone besides the person: another person seen apart
    /// from them, someone in their crop it looked past, or frames skipped as someone else. A
    /// build without `--seed-box` then follows whoever it found first.
    #[must_use]
    pub fn others_in_view(&self) -> bool {
        !self.someone_else_frames.is_empty() || self.learned.is_some_and(|c| c.others_seen > 0 || c.looked_past > 0)
    }
}

fn bar(show: bool, len: u64, stage: &str) -> ProgressBar {
    let pb = if show { ProgressBar::with_draw_target(Some(len), ProgressDrawTarget::stderr()) } else { ProgressBar::hidden() };
    pb.set_style(ProgressStyle::with_template("{prefix:>10} {bar:40} {pos}/{len} {elapsed}").unwrap_or_else(|_| ProgressStyle::default_bar()));
    pb.set_prefix(stage.to_string());
    pb
}

/// What the chunks gave: the sprites, the per-frame masks (see [`BuildOptions::keep_masks`]),
/// the frames skipped as cut off, and how many frames had a figure before that skip.
#[derive(Default)]
struct CutFrames {
    cuts: Vec<SpriteCut>,
    shapes: Vec<SpriteShape>,
    masks: Vec<Option<Vec<u8>>>,
    cut_off: Vec<u32>,
    found: usize,
}

/// A frame's figure matte (full frame, 0..255) and its box `[x, y, w, h]`.
type FrameMask = (Vec<u8>, [usize; 4]);

/// Frames decoded and segmented together by the learned and mattes segmenters: enough to keep
/// both cores busy, few enough that a 1080×1920 clip's working set stays small. Frames larger
/// than [`CHUNK_BYTES`] allows come in smaller chunks after the first ([`chunk_frames`]).
pub const CHUNK_FRAMES: usize = 16;
/// Most RGB8 bytes of frames in a chunk after the first: two chunks are held while one is
/// tracked and the one before refined (at 1920×1440, 16 frames are 133 MB). Up to 1080×1920
/// a chunk keeps its 16 frames: the tracker tracks the frames of a chunk again backwards once
/// it knows the figure's height, so a smaller chunk would change what it finds (2 frames fewer
/// with a figure on the Sports2D demo at 1768×994 with 9 a chunk).
pub const CHUNK_BYTES: usize = 100 << 20;

/// Frames in a chunk of `w`×`h` frames: [`CHUNK_FRAMES`], or as many as [`CHUNK_BYTES`] holds,
/// and at least 4 (at 1080×1920 16, at 1920×1440 12).
#[must_use]
pub fn chunk_frames(w: usize, h: usize) -> usize {
    (CHUNK_BYTES / (w * h * 3).max(1)).clamp(4, CHUNK_FRAMES)
}

/// Whether the background model's confirmed pixels ([`backdrop::Differs::confirmed`]) are
/// foreground for GrabCut. Off: on the Sports2D demo (tuning) the cue locked the woman walking
/// past into the man's mattes and the tracker followed her for 25 frames; on tuning actors 35–39
/// it changed nothing (0.956 against 0.955 without it, `bench quality --seeds 35..39`).
const CONFIRM: bool = false;

/// How many times a bone's radius a part apart from the figure must lie beyond to be dropped as
/// off the body ([`segment::drop_off_body`]): the landmarks of a blurred leg can lie beside it
/// (tuning g24, frame 104: with the body's own radius, the lower half of his standing leg went).
const NEAR_BODY: f32 = 2.0;

/// The most of a figure that may lie off its landmarks' body (their bones [`NEAR_BODY`] times as
/// wide) for the landmarks to be kept as the figure's: beyond it the pose model's landmarks are
/// someone else's or wrong (held-out Pose2Sim two-person camera 3, frames 57–67: the woman's,
/// standing behind the man bent forward, 0.33–0.80 of his figure off them; the cartwheel
/// mid-wheel, where they collapse, 0.25–0.80; tuning g24 frame 104, a blur whose landmarks
/// are a stick a third of his size, 0.28), or the figure holds a piece of the scene. A correct
/// body leaves at most 0.11 off (the synthetic actor's 60 frames, the side view whose ankles
/// the model put at his knees; tuning wave, gym camera 1 and 2, two-person camera 1: none over
/// 0.05).
const LANDMARKS_OFF: f64 = 0.25;

/// The learned segmenter's second step on one chunk (its first frame the clip's `at`-th), whose
/// person [`person::PersonTracker::track`] has found (in order: sequential, the tracker carries
/// over between chunks): each frame's probability refined by GrabCut (parallel), with the
/// background model's cues (the clip median's, or where the camera moved through the clip the
/// scene's mosaic seen from the frame, [`moving_backdrop::Mosaic::for_frame`]), and the
/// landmarks (none where the figure lies more than [`LANDMARKS_OFF`] off their body).
#[allow(clippy::too_many_arguments)]
fn refine_chunk(probs: Vec<Option<person::PersonProb>>, backdrop: Option<(&backdrop::Backdrop, &AtomicUsize)>, mosaic: Option<(&moving_backdrop::Mosaic, &AtomicUsize)>, at: usize, (dropped, rejoined, dropped_off, heads): (&AtomicUsize, &AtomicUsize, &AtomicUsize, &AtomicUsize), frames: &[Vec<u8>], w: usize, h: usize, opts: &BuildOptions, pb: &ProgressBar) -> Result<Refined, BuildError> {
    let mut landmarks: Vec<Option<Vec<[f32; 3]>>> = probs.iter().map(|p| p.as_ref().and_then(|p| p.landmarks.clone())).collect();
    let own: Vec<Option<backdrop::Backdrop>> = (0..frames.len()).into_par_iter().map(|k| if probs[k].is_some() { mosaic.and_then(|(m, _)| m.for_frame(at + k)) } else { None }).collect();
    if let Some((_, n)) = mosaic {
        n.fetch_add(own.iter().flatten().count(), Ordering::Relaxed);
    }
    let out = probs
        .into_par_iter()
        .zip(frames.par_iter())
        .enumerate()
        .map(|(k, (p, f))| match p {
            None => Ok((None, false)),
            Some(p) => {
                let backdrop = backdrop.map(|(b, n)| (own[k].as_ref().unwrap_or(b), n));
                let differs = backdrop.and_then(|(b, n)| b.missed(f, w, h, &p, opts.threshold, CONFIRM).inspect(|_| {
                    n.fetch_add(1, Ordering::Relaxed);
                }));
                let matching = backdrop.and_then(|(b, _)| b.matching(f, w, h, &p, opts.threshold));
                let behind = backdrop.and_then(|(b, _)| b.behind(f, w, h, p.region, opts.threshold));
                let settled = backdrop.filter(|_| behind.is_some()).map(|(b, _)| b.settled_in(p.region));
                let cues = person::Cues { missed: differs.as_ref().map(|d| &d.missed[..]), confirmed: differs.as_ref().map(|d| &d.confirmed[..]), matching: matching.as_deref(), behind: behind.as_deref().zip(settled.as_deref()) };
                let mask = person::refine(f, w, &p, cues, opts.grabcut_iterations)?;
                // GrabCut's mask is about a pixel too fat where the edge is soft: its edge
                // pixels are decided by their colours (the median behind them where the camera
                // holds still).
                let mut mask = super::edge::by_colour(&mask, f, w, p.region, behind.as_deref());
                let body = p.landmarks.as_deref().and_then(super::body::Body::from_landmarks);
                // A head GrabCut gave to the scene comes back where the pose model's figure holds
                // it, on an upright body only: bent over or turned, the face's landmarks wander off
                // the head (held-out Pose2Sim two-person camera 3, frame 42: the man bent double,
                // the face's landmarks on the woman's behind him, whose face came in).
                if let Some((core, disc)) = body.as_ref().filter(|b| b.upright()).and_then(|b| Some((b.head_cover(p.region, segment::HEAD_CORE)?, b.head_cover(p.region, segment::HEAD_DISC)?))) {
                    let theirs = p.theirs.as_deref().filter(|t| t.len() == mask.len());
                    let matching = matching.as_deref().filter(|m| m.len() == mask.len());
                    if segment::restore_head(&mut mask, &core, &disc, &p.prob, |i| matching.is_some_and(|m| m[i]) || theirs.is_some_and(|t| t[i])) > 0 {
                        heads.fetch_add(1, Ordering::Relaxed);
                    }
                }
                // A fragment apart from the person, of colours they do not wear, is the scene's.
                let unlike = segment::drop_unlike_fragments(&mut mask, f, w, p.region, opts.min_area / 4);
                dropped.fetch_add(unlike, Ordering::Relaxed);
                // A figure GrabCut split across the person's body is one again where the pose
                // model's figure held the band between; what lies apart from it and off the body
                // is someone or something beside the person.
                // Landmarks most of whose figure lies off them are not its own.
                let mut not_its_own = false;
                if let Some(body) = body {
                    let (rw, rh) = (p.region[2], p.region[3]);
                    let prior = || p.prob.iter().map(|v| *v > 127).collect();
                    if segment::rejoin_on_body(&mut mask, rw, rh, || body.cover(p.region), prior, opts.min_area / 4) > 0 {
                        rejoined.fetch_add(1, Ordering::Relaxed);
                    }
                    let near = body.widened(NEAR_BODY).cover(p.region);
                    let off = segment::drop_off_body(&mut mask, rw, rh, || near.clone());
                    dropped_off.fetch_add(off, Ordering::Relaxed);
                    not_its_own = segment::share_off_body(&mask, &near) > LANDMARKS_OFF;
                }
                Ok((matte_in_region(&mask, p.region, w, h, opts.min_area / 4), not_its_own))
            }
        })
        .collect::<Result<Vec<_>, BuildError>>()?;
    pb.inc(frames.len() as u64);
    let (masks, off): (Vec<_>, Vec<bool>) = out.into_iter().unzip();
    for (l, _) in landmarks.iter_mut().zip(&off).filter(|(_, o)| **o) {
        *l = None;
    }
    Ok(Refined { masks, landmarks, not_its_own: off })
}

/// A chunk's frames as [`refine_chunk`] leaves them, per frame.
struct Refined {
    /// The matte and its box, where there is a figure.
    masks: Vec<Option<FrameMask>>,
    /// The pose model's landmarks, where they are the figure's.
    landmarks: Vec<Option<Vec<[f32; 3]>>>,
    /// Whether the figure lay more than [`LANDMARKS_OFF`] off the pose model's landmarks (which
    /// were then dropped).
    not_its_own: Vec<bool>,
}

/// The learned segmenter's background model (with each frame's [`shots::Signature`] pushed to
/// `signatures`, where given): a first pass over the video keeping frames reduced
/// to about [`backdrop::SAMPLE_WIDTH`] pixels along the longer side, evenly spread and at most twice the
/// [`backdrop::SAMPLES`] the median is taken over (every other one goes when there are more, so a
/// long 1080p clip keeps about a hundred MiB), and their median; with `moving_camera`, the
/// camera's path through every frame too, and where it travelled far, or moved and the median
/// fails to explain a quarter of the samples (`threshold` their difference), the scene's mosaic
/// of the same samples ([`moving_backdrop::Mosaic`]).
fn learned_backdrop(input: &Path, read: &video::ReadOptions, tracker: Option<&person::PersonTracker>, moving_camera: bool, threshold: u8, signatures: Option<&mut Vec<shots::Signature>>) -> Result<(Option<backdrop::Backdrop>, Option<moving_backdrop::Mosaic>), BuildError> {
    let mut reader = video::Reader::open(input, read)?;
    let (mut reduced, mut seen, mut every): (Vec<(usize, Vec<u8>)>, usize, usize) = (Vec::new(), 0, 1);
    let mut path = None;
    let mut signatures = signatures;
    loop {
        let chunk = reader.next_chunk(CHUNK_FRAMES)?;
        let Some((w, h)) = reader.size() else { return Ok((None, None)) };
        if chunk.is_empty() {
            break;
        }
        let (w, h) = (w as usize, h as usize);
        if let Some(s) = signatures.as_deref_mut() {
            s.extend(chunk.par_iter().map(|f| shots::Signature::of(f, w, h)).collect::<Vec<_>>());
        }
        if moving_camera {
            path.get_or_insert_with(|| moving_backdrop::CameraPath::new(w, h)).push(&chunk);
        }
        let f = backdrop::sample_factor(w, h);
        let picked: Vec<(usize, &Vec<u8>)> = chunk.iter().enumerate().filter(|(i, _)| (seen + i) % every == 0).map(|(i, c)| (seen + i, c)).collect();
        seen += chunk.len();
        reduced.extend(picked.par_iter().map(|(i, c)| (*i, backdrop::reduce(c, w, h, f))).collect::<Vec<_>>());
        while reduced.len() > 2 * backdrop::SAMPLES {
            reduced = reduced.into_iter().step_by(2).collect();
            every *= 2;
        }
    }
    let Some((w, h)) = reader.size() else { return Ok((None, None)) };
    let (w, h) = (w as usize, h as usize);
    let f = backdrop::sample_factor(w, h);
    let (rw, rh) = (w.div_ceil(f), h.div_ceil(f));
    let picked: Vec<(usize, &[u8])> = backdrop::picked(reduced.len()).map(|k| (reduced[k].0, reduced[k].1.as_slice())).filter(|(_, r)| r.len() == rw * rh * 3).collect();
    let samples: Vec<&[u8]> = picked.iter().map(|(_, s)| *s).collect();
    // The person is left out of the samples where the selfie model sees them (a person who
    // stays in one place would otherwise be the median there); a sample it fails on keeps all.
    let left_out = backdrop::people_left_out(&samples, rw, rh, |sample, sw, sh| tracker.and_then(|t| t.people(sample, sw, sh).ok()));
    let clip = backdrop::Backdrop::of_samples(&samples, &left_out, w, h, f);
    // The camera's path drifts by a few pixels over a long clip where it holds still: it counts
    // as moved where it travelled far, or where it moved and the clip median fails to explain a
    // quarter of the samples or more.
    let Some(path) = path else { return Ok((clip, None)) };
    let explained = clip.as_ref().map_or(0, |c| samples.iter().filter(|s| c.explains(s, threshold)).count());
    if !(path.moved_far() || (path.moved() && 4 * (samples.len() - explained) >= samples.len())) {
        return Ok((clip, None));
    }
    let mosaic = moving_backdrop::Mosaic::new(&picked, &left_out, &path, w, h, f);
    Ok((clip, mosaic))
}

/// The shots of the frames whose `signatures` these are (the frames `opts.read` asks for), each
/// as its first and last source frame; the index of the one [`BuildOptions::shot`] keeps; and its
/// frames, as indices into `signatures`.
fn pick_shot(signatures: &[shots::Signature], opts: &BuildOptions) -> Result<(Vec<[u32; 2]>, usize, std::ops::Range<usize>), BuildError> {
    let found = shots::shots(&shots::cuts(signatures), signatures.len());
    let k = shots::chosen(&found, opts.shot, opts.seed_box.is_some()).ok_or_else(|| BuildError::BadOption(format!("--shot {}: the frames read hold {} shot(s)", match opts.shot { shots::ShotChoice::Nth(n) => n, _ => 0 }, found.len())))?;
    let first = opts.read.first as usize;
    Ok((found.iter().map(|r| [(first + r.start) as u32, (first + r.end - 1) as u32]).collect(), k, found[k].clone()))
}

/// The main figure of a region's mask (0/255, region-sized), holes smaller than the shape
/// contexts' [`crate::build::shape::min_hole`] filled, with a soft edge,
/// pasted into a full `w`×`h` matte, and its box (one pixel wider than the hard mask).
fn matte_in_region(mask: &[u8], region: [usize; 4], w: usize, h: usize, min_area: usize) -> Option<FrameMask> {
    let [rx, ry, rw, rh] = region;
    let (m, kb) = segment::main_figure(mask, rw, rh, min_area, None)?;
    let m = segment::fill_holes_below(&m, rw, rh, crate::build::shape::min_hole(kb[3]));
    let matte = segment::feather(&m, rw, rh);
    let mut full = vec![0u8; w * h];
    for y in 0..rh {
        full[(ry + y) * w + rx..(ry + y) * w + rx + rw].copy_from_slice(&matte[y * rw..(y + 1) * rw]);
    }
    let bx = (rx + kb[0]).saturating_sub(1);
    let by = (ry + kb[1]).saturating_sub(1);
    let bx1 = (rx + kb[0] + kb[2] + 1).min(w);
    let by1 = (ry + kb[1] + kb[3] + 1).min(h);
    Some((full, [bx, by, bx1 - bx, by1 - by]))
}

/// A clean plate as RGB8, checked against the frames' size.
fn read_plate(path: &Path, w: usize, h: usize) -> Result<Vec<u8>, BuildError> {
    let err = |why: String| BuildError::Plate { path: path.display().to_string(), why };
    let img = image::open(path).map_err(|e| err(e.to_string()))?.to_rgb8();
    if (img.width() as usize, img.height() as usize) != (w, h) {
        return Err(err(format!("is {}x{}, the frames (after --roi and --downscale) are {w}x{h}", img.width(), img.height())));
    }
    Ok(img.into_raw())
}

/// Without a background model, one frame in this many gives the light outside its matte.
const LIGHT_EVERY: usize = 8;

/// The classic segmenter: clip-median background (or a clean plate), difference mask, the figure tracked by its
/// box, GrabCut, soft edge. Also returns the background's lαβ statistics (the light the clip was
/// filmed in).
fn classic_frames(frames: &video::Frames, opts: &BuildOptions, pb: &ProgressBar, overlays: &mut usize) -> Result<(Vec<Option<FrameMask>>, Option<crate::core::harmonise::Stats>), BuildError> {
    let (w, h) = (frames.width as usize, frames.height as usize);
    let bg = match &opts.plate {
        Some(p) => read_plate(p, w, h)?,
        None => {
            let step = (frames.rgb.len() / opts.background_samples.max(1)).max(1);
            match opts.classic_background {
                ClassicBackground::Median => {
                    let sampled: Vec<&[u8]> = frames.rgb.iter().step_by(step).map(|f| &f[..]).collect();
                    segment::median_background(&sampled, w, h)
                }
                ClassicBackground::LeastMotion => {
                    let samples: Vec<usize> = (0..frames.rgb.len()).step_by(step).collect();
                    segment::least_motion_background(&frames.rgb, &samples, w, h, opts.threshold, h / 8)
                }
            }
        }
    };
    let light = crate::core::harmonise::rgb8_stats(&bg, w, h);
    if let Some(dir) = &opts.key_mattes {
        let keys = super::key_mattes::read_keys(&super::key_mattes::key_files(dir)?, frames.rgb.len(), w, h)?;
        let diff: Vec<Option<Vec<u8>>> = frames.rgb.par_iter().map(|f| Some(segment::difference_mask(f, &bg, opts.threshold))).collect();
        let masks = super::key_mattes::propagate(&frames.rgb, w, h, &keys, &diff, opts.grabcut_iterations.max(1))?;
        pb.inc(frames.rgb.len() as u64);
        return Ok((masks.into_iter().map(|m| matte_in_region(&m, [0, 0, w, h], w, h, opts.min_area / 4)).collect(), light));
    }
    // Tracking is sequential (each frame starts from the last box); it is cheap.
    let mut prev = opts.seed_box;
    let mut coarse = Vec::with_capacity(frames.rgb.len());
    let mut pinned = opts.reject_overlays.then(|| super::overlay::StaticEdges::new(&frames.rgb, w, h));
    for f in &frames.rgb {
        let diff = segment::difference_mask(f, &bg, opts.threshold);
        let near = pinned.as_mut().and_then(super::overlay::StaticEdges::next_near);
        let mut fig = segment::main_figure(&diff, w, h, opts.min_area, prev);
        // The figure without the overlays cut out beside it (the figure itself always stays).
        if let (Some((m, _)), Some(near)) = (&fig, &near) {
            let (kept, b, dropped) = super::overlay::strip(m, near, w, h, (opts.min_area / 20).max(1));
            *overlays += dropped;
            fig = Some((kept, b));
        }
        if let Some((_, b)) = &fig {
            prev = Some(*b);
        }
        // Static edges away from the figure (the scene's, an overlay's) are sure background for
        // GrabCut, which would otherwise take a white caption beside a white shirt for the figure.
        let exclude = match (&fig, near) {
            (Some((m, _)), Some(near)) => Some(super::overlay::away_from(&near, m, w, h)),
            _ => None,
        };
        coarse.push(fig.map(|f| (f, exclude)));
    }
    // Refinement is per frame and parallel.
    coarse
        .into_par_iter()
        .zip(frames.rgb.par_iter())
        .map(|(fig, f)| {
            let out = match fig {
                None => None,
                Some(((mask, b), removed)) => {
                    let margin = 12;
                    let rx = b[0].saturating_sub(margin);
                    let ry = b[1].saturating_sub(margin);
                    let rw = (b[0] + b[2] + margin).min(w) - rx;
                    let rh = (b[1] + b[3] + margin).min(h) - ry;
                    let mut crop: Vec<u8> = (0..rh).flat_map(|y| mask[(ry + y) * w + rx..(ry + y) * w + rx + rw].to_vec()).collect();
                    crop = segment::fill_holes(&segment::close(&crop, rw, rh), rw, rh);
                    if opts.grabcut_iterations > 0 && rw > 2 && rh > 2 {
                        let mut full = vec![0u8; w * h];
                        for y in 0..rh {
                            full[(ry + y) * w + rx..(ry + y) * w + rx + rw].copy_from_slice(&crop[y * rw..(y + 1) * rw]);
                        }
                        crop = grabcut::refine_excluding(f, w, &full, removed.as_deref(), [rx, ry, rw, rh], opts.grabcut_iterations)?;
                    }
                    matte_in_region(&crop, [rx, ry, rw, rh], w, h, opts.min_area / 4)
                }
            };
            pb.inc(1);
            Ok(out)
        })
        .collect::<Result<Vec<_>, BuildError>>()
        .map(|masks| (masks, light))
}

/// The user's matte files in `dir`, sorted by name (one per frame).
fn matte_files(dir: &Path) -> Result<Vec<PathBuf>, BuildError> {
    let err = |why: String| BuildError::Matte { path: dir.display().to_string(), why };
    let mut files: Vec<PathBuf> = std::fs::read_dir(dir).map_err(|e| err(e.to_string()))?.filter_map(|e| e.ok().map(|e| e.path())).filter(|p| p.is_file()).collect();
    files.sort();
    Ok(files)
}

/// The user's mattes for frames `offset..offset + n` (counted from the first frame read).
fn user_mattes(dir: &Path, files: &[PathBuf], offset: usize, n: usize, w: usize, h: usize, pb: &ProgressBar) -> Result<Vec<Option<FrameMask>>, BuildError> {
    if files.len() < offset + n {
        return Err(BuildError::Matte { path: dir.display().to_string(), why: format!("{} mattes for at least {} frames", files.len(), offset + n) });
    }
    files[offset..offset + n]
        .par_iter()
        .map(|p| {
            let img = image::open(p).map_err(|e| BuildError::Matte { path: p.display().to_string(), why: e.to_string() })?.to_luma8();
            if img.width() as usize != w || img.height() as usize != h {
                return Err(BuildError::Matte { path: p.display().to_string(), why: format!("is {}x{}, frames are {w}x{h}", img.width(), img.height()) });
            }
            let m = img.into_raw();
            pb.inc(1);
            let (xs, ys): (Vec<usize>, Vec<usize>) = m.iter().enumerate().filter(|(_, v)| **v >= 128).map(|(i, _)| (i % w, i / w)).unzip();
            if xs.is_empty() {
                return Ok(None);
            }
            let (x0, x1) = (*xs.iter().min().unwrap_or(&0), *xs.iter().max().unwrap_or(&0));
            let (y0, y1) = (*ys.iter().min().unwrap_or(&0), *ys.iter().max().unwrap_or(&0));
            Ok(Some((m, [x0, y0, x1 - x0 + 1, y1 - y0 + 1])))
        })
        .collect()
}

/// Writes `masks` (frames `offset..`) as grey PNGs into `dir` (see [`BuildOptions::write_mattes`]),
/// each through a temporary file renamed into place.
fn write_mattes(dir: &Path, offset: usize, masks: &[Option<FrameMask>], w: usize, h: usize) -> Result<(), BuildError> {
    let err = |path: &Path, why: String| BuildError::WriteMatte { path: path.display().to_string(), why };
    std::fs::create_dir_all(dir).map_err(|e| err(dir, e.to_string()))?;
    masks.par_iter().enumerate().try_for_each(|(k, m)| {
        let path = dir.join(format!("matte_{:05}.png", offset + k));
        let grey = m.as_ref().map_or_else(|| vec![0; w * h], |(matte, _)| matte.clone());
        let img = image::GrayImage::from_raw(w as u32, h as u32, grey).ok_or_else(|| err(&path, "matte is not the frame's size".into()))?;
        let mut png = std::io::Cursor::new(Vec::new());
        img.write_to(&mut png, image::ImageFormat::Png).map_err(|e| err(&path, e.to_string()))?;
        let mut tmp = crate::core::format::temp_beside(dir, ".matte-").map_err(|e| err(&path, e.to_string()))?;
        std::io::Write::write_all(&mut tmp, png.get_ref()).map_err(|e| err(&path, e.to_string()))?;
        tmp.persist(&path).map_err(|e| err(&path, e.error.to_string()))?;
        Ok(())
    })
}

/// The sprites cut from each frame's figure mask (frame colours with the matte as alpha, inside
/// the figure's box; with `own_edge`, for the mattes the builder softened itself, the soft edge
/// in the figure's colours, [`super::edge::figure_colour_at_rim`]) and the binary masks per
/// frame (for scoring).
#[allow(clippy::too_many_arguments)]
fn cut_sprites(frames: &[Vec<u8>], w: usize, h: usize, cuts_full: Vec<Option<FrameMask>>, landmarks: &[Option<Vec<[f32; 3]>>], first: u32, keep_cut_off: bool, own_edge: bool) -> (Vec<SpriteCut>, Vec<Option<Vec<u8>>>, Vec<u32>) {
    let mut cuts = Vec::new();
    let mut masks = Vec::with_capacity(cuts_full.len());
    let mut cut_off = Vec::new();
    for (i, c) in cuts_full.into_iter().enumerate() {
        match c {
            None => masks.push(None),
            Some((matte, b)) if !keep_cut_off && (touches_edge(&matte, b, w, h) || landmarks.get(i).and_then(Option::as_deref).is_some_and(|l| beyond_frame(l, w, h))) => {
                cut_off.push(i as u32 + first);
                masks.push(None);
            }
            Some((matte, b)) => {
                let mut rgba = Vec::with_capacity(b[2] * b[3] * 4);
                for y in b[1]..b[1] + b[3] {
                    for x in b[0]..b[0] + b[2] {
                        let p = (y * w + x) * 3;
                        let f = &frames[i];
                        rgba.extend_from_slice(&[f[p], f[p + 1], f[p + 2], matte[y * w + x]]);
                    }
                }
                if own_edge {
                    super::edge::figure_colour_at_rim(&mut rgba, b[2], b[3]);
                }
                // Landmarks move with the sprite: frame pixels less the box's corner.
                let lm = landmarks.get(i).and_then(Option::as_ref).map_or_else(Vec::new, |l| l.iter().map(|p| [p[0] - b[0] as f32, p[1] - b[1] as f32, p[2]]).collect());
                cuts.push(SpriteCut { frame: i as u32 + first, bbox: BBox { x: b[0] as i32, y: b[1] as i32, w: b[2] as u32, h: b[3] as u32 }, rgba, landmarks: lm });
                masks.push(Some(matte.iter().map(|v| if *v >= 128 { 255 } else { 0 }).collect()));
            }
        }
    }
    (cuts, masks, cut_off)
}

/// Whether the pose model saw the body of none of `cuts` (the learned segmenter's): none has
/// landmarks, nor lost them as not its own (`off_body`, source frames).
fn pose_saw_none(cuts: &[SpriteCut], off_body: &[u32]) -> bool {
    cuts.iter().all(|c| c.landmarks.is_empty() && !off_body.contains(&c.frame))
}

/// How near the frame's edge a figure's box counts as cut off: 2 % of the frame's smaller side,
/// at least 3 pixels (a mask that meets the edge often ends a few pixels short of it after
/// GrabCut and the soft edge).
fn edge_margin(w: usize, h: usize) -> usize {
    (w.min(h) / 50).max(CLOSE)
}

/// Pixels from the frame's edge within which a figure's box is cut off whatever its front.
const CLOSE: usize = 3;

/// Whether the pose model puts any of the body's `landmarks` (frame pixels; present or not: it
/// places those it does not see too) more than [`edge_margin`] beyond the frame's edges: the
/// person goes on outside the frame though their matte stops short of its edge (legs lost in the
/// dark before the bottom edge; fresh Kinetics TrumanShow clip, frames 16–18: a man in a suit
/// down to his thighs, his ankles placed 18–34 px below the frame).
fn beyond_frame(landmarks: &[[f32; 3]], w: usize, h: usize) -> bool {
    let m = edge_margin(w, h) as f32;
    landmarks.iter().any(|l| l[0] < -m || l[1] < -m || l[0] > w as f32 + m || l[1] > h as f32 + m)
}

/// Least share of the figure's extent along an edge that its front (its mask within
/// [`edge_margin`] of its own side nearest that edge) must span, when its box stays [`CLOSE`] or
/// more pixels short of the edge, for the frame to cut it off: a body the frame cuts at the knees
/// meets it across its legs, a punch that stops short of the edge only with its fist.
const FRONT_SHARE: f64 = 0.2;

/// Whether the frame cuts off the figure of `matte` (full frame) and its box (one pixel wider
/// than its hard mask): the box comes within [`CLOSE`] pixels of an edge, or within
/// [`edge_margin`] with a front towards it of at least [`FRONT_SHARE`] of the figure's extent.
fn touches_edge(matte: &[u8], b: [usize; 4], w: usize, h: usize) -> bool {
    let m = edge_margin(w, h);
    // Per side: the gap between the box and the edge, and the pixels of the band along it.
    let gaps = [b[0], b[1], w.saturating_sub(b[0] + b[2]), h.saturating_sub(b[1] + b[3])];
    gaps.iter().enumerate().any(|(side, &gap)| {
        if gap >= m {
            return false;
        }
        if gap < CLOSE {
            return true;
        }
        let vertical = side % 2 == 0;
        // The figure's front: its pixels within the margin of its own side nearest the edge.
        let band = |x: usize, y: usize| match side {
            0 => x < b[0] + m,
            1 => y < b[1] + m,
            2 => x + m >= b[0] + b[2],
            _ => y + m >= b[1] + b[3],
        };
        let (mut lo, mut hi) = (usize::MAX, 0);
        for y in b[1]..(b[1] + b[3]).min(h) {
            for x in b[0]..(b[0] + b[2]).min(w) {
                if matte[y * w + x] >= 128 && band(x, y) {
                    let along = if vertical { y } else { x };
                    lo = lo.min(along);
                    hi = hi.max(along);
                }
            }
        }
        let extent = if vertical { b[3] } else { b[2] };
        lo <= hi && (hi - lo + 1) as f64 >= FRONT_SHARE * extent as f64
    })
}

/// The META section: the source, its size and rate, and the build parameters.
fn graph_meta(input: &Path, size: (u32, u32), frames: usize, fps: f64, opts: &BuildOptions) -> GraphMeta {
    let mut params = std::collections::BTreeMap::new();
    for (k, v) in [
        ("threshold", opts.threshold.to_string()),
        ("min_area", opts.min_area.to_string()),
        ("grabcut_iterations", opts.grabcut_iterations.to_string()),
        ("segmenter", if opts.mattes.is_some() { "mattes".to_string() } else { format!("{:?}", opts.segmenter).to_lowercase() }),
        ("pose_model", format!("{:?}", opts.model).to_lowercase()),
        ("shortlist", opts.matching.shortlist.to_string()),
        ("min_gap", opts.matching.min_gap.to_string()),
        ("mirrors", opts.matching.mirrors.to_string()),
        ("inbetween_band", opts.matching.inbetween_band.to_string()),
        ("inbetween_max_steps", opts.inbetweens.max_steps.to_string()),
        ("anchor", "bottom-centre".to_string()),
        ("point_convention", "continuous".to_string()),
    ] {
        params.insert(k.to_string(), v);
    }
    GraphMeta { writer: format!("spritegraph {}", env!("CARGO_PKG_VERSION")), width: size.0, height: size.1, frames: frames as u32, fps, build_seconds: 0.0, source: input.display().to_string(), params, inbetweens: Vec::new(), light: None }
}

/// Runs the whole build and writes `output` atomically. The graph returned is the file's but
/// for its sprites' pixels, which went from disk into the file ([`SpriteStore`]): its sprites
/// carry their sizes only (read the file for the pixels).
///
/// # Errors
/// The first [`BuildError`]; no file is left at `output` on failure.
pub fn build(input: &Path, output: &Path, opts: &BuildOptions) -> Result<(MotionGraph, BuildReport), BuildError> {
    let t0 = Instant::now();
    let mut seconds = StageSeconds::default();
    // Fail early on an unwritable destination rather than after the whole build.
    let dir = output.parent().filter(|d| !d.as_os_str().is_empty()).unwrap_or(Path::new("."));
    if !dir.is_dir() {
        return Err(BuildError::Write(crate::core::format::FormatError::Io { op: "write into", path: dir.display().to_string(), cause: std::io::Error::new(std::io::ErrorKind::NotFound, "no such folder") }));
    }

    // The learned segmenter's models, and its background model from a first pass over the video.
    // The clip's shots are found in that pass (else in a pass of their own; the classic segmenter
    // finds them in the whole clip it holds): the build reads the shot it keeps alone, and the
    // background model is made again of that shot's frames.
    let mut person_tracker = None;
    let mut backdrop = None;
    let mut mosaic: Option<std::sync::Arc<moving_backdrop::Mosaic>> = None;
    let learned_segmenter = opts.mattes.is_none() && opts.segmenter == Segmenter::Learned;
    if learned_segmenter {
        person_tracker = Some(person::PersonTracker::load(&opts.models, opts.model, opts.seed_box, opts.min_area)?);
    }
    let classic = opts.mattes.is_none() && opts.segmenter == Segmenter::Classic;
    // The classic segmenter's kept shot, as frames of those it read.
    let mut classic_shot: Option<std::ops::Range<usize>> = None;
    let look_for_cuts = opts.shot != shots::ShotChoice::All && opts.mattes.is_none() && opts.key_mattes.is_none();
    let mut signatures = Vec::new();
    let t = Instant::now();
    if learned_segmenter && opts.background_model {
        (backdrop, mosaic) = learned_backdrop(input, &opts.read, person_tracker.as_ref(), opts.moving_camera_background, opts.threshold, look_for_cuts.then_some(&mut signatures)).map(|(c, s)| (c, s.map(std::sync::Arc::new)))?;
    } else if look_for_cuts && !classic {
        signatures = shots::scan(input, &opts.read)?;
    }
    let (mut shot_ranges, mut shot_kept, mut read) = (Vec::new(), None, opts.read.clone());
    if look_for_cuts && !signatures.is_empty() {
        let (found, k, _) = pick_shot(&signatures, opts)?;
        (shot_ranges, shot_kept) = (found, Some(k));
        if shot_ranges.len() > 1 {
            read.first = shot_ranges[k][0];
            read.last = Some(shot_ranges[k][1]);
            if learned_segmenter && opts.background_model {
                (backdrop, mosaic) = learned_backdrop(input, &read, person_tracker.as_ref(), opts.moving_camera_background, opts.threshold, None).map(|(c, s)| (c, s.map(std::sync::Arc::new)))?;
            }
        }
    }
    drop(signatures);
    seconds.decode += t.elapsed().as_secs_f64();
    if let Some(p) = person_tracker.as_mut().filter(|_| opts.background_model) {
        p.set_backdrop(backdrop.clone(), mosaic.clone(), opts.threshold);
    }
    // Mattes written (`write_mattes`) count the frames the caller asked for, whichever shot is read.
    let mattes_base = (read.first - opts.read.first) as usize;
    let opts = &BuildOptions { read, ..opts.clone() };

    // Decode, segment, cut and track points a chunk at a time (the classic segmenter needs the
    // whole clip for its background model, so it takes it as one chunk): only a chunk's frames
    // and mattes are held, the sprites and points are kept.
    let expected = opts.read.last.map_or(0, |l| u64::from(l + 1 - opts.read.first));
    let pb = bar(opts.progress, expected, "segment");
    let mut reader = video::Reader::open(input, &opts.read)?;
    let mut cut = CutFrames::default();
    // The sprites' pixels go to disk as each chunk is cut (the build's memory then does not grow
    // with the clip); what matching needs of them is described first.
    let mut store = SpriteStore::new_in(dir).map_err(|cause| BuildError::SpriteStore { what: format!("creating a temporary file in {}", dir.display()), cause })?;
    let mut tracker: Option<points::PointTracker> = None;
    let matte_files = opts.mattes.as_deref().map(matte_files).transpose()?;
    let completed = AtomicUsize::new(0);
    let unlike = AtomicUsize::new(0);
    let rejoined = AtomicUsize::new(0);
    let heads = AtomicUsize::new(0);
    let off_body = AtomicUsize::new(0);
    let against_mosaic = AtomicUsize::new(0);
    let mut off_body_frames = Vec::new();
    if opts.plate.is_some() && (opts.mattes.is_some() || opts.segmenter != Segmenter::Classic) {
        return Err(BuildError::BadOption("a clean plate (--plate) is the classic segmenter's background; pass --segmenter classic with it".into()));
    }
    if opts.mattes.is_none() && opts.segmenter == Segmenter::Mattes {
        return Err(BuildError::BadOption("the mattes segmenter needs a folder of mattes (--mattes DIR)".into()));
    }
    // The light the clip was filmed in (META `light`): the background model's statistics, else
    // (mattes, or no background model) those of every LIGHT_EVERY-th frame outside its matte.
    let mut light = backdrop.as_ref().and_then(backdrop::Backdrop::light);
    let mut outside = crate::core::harmonise::Accumulator::default();
    let mut overlays_dropped = 0usize;
    // The learned segmenter's chunk read and tracked, waiting for GrabCut: the person tracker
    // is sequential (one core), the refinement parallel, so chunk k + 1 is tracked while chunk k
    // is refined.
    let mut tracked: Option<(Vec<Vec<u8>>, usize, Vec<Option<person::PersonProb>>)> = None;
    loop {
        let t = Instant::now();
        let chunk = if classic {
            let mut all = Vec::new();
            loop {
                let c = reader.next_chunk(CHUNK_FRAMES)?;
                if c.is_empty() {
                    break;
                }
                all.extend(c);
                pb.set_length(expected.max(all.len() as u64));
            }
            // The clip's shots, in the frames held: the one kept goes on alone.
            if let Some((w, h)) = reader.size().filter(|_| look_for_cuts && !all.is_empty()) {
                let signatures: Vec<shots::Signature> = all.par_iter().map(|f| shots::Signature::of(f, w as usize, h as usize)).collect();
                let (found, k, kept) = pick_shot(&signatures, opts)?;
                (shot_ranges, shot_kept) = (found, Some(k));
                all.truncate(kept.end);
                all.drain(..kept.start);
                classic_shot = Some(kept);
                pb.set_length(all.len() as u64);
            }
            all
        } else {
            reader.next_chunk(reader.size().map_or(CHUNK_FRAMES, |(w, h)| chunk_frames(w as usize, h as usize)))?
        };
        seconds.decode += t.elapsed().as_secs_f64();
        if chunk.is_empty() && tracked.is_none() {
            break;
        }
        let Some((fw, fh)) = reader.size() else { break };
        let (w, h) = (fw as usize, fh as usize);
        if let Some([x, y, bw, bh]) = opts.seed_box.filter(|&[x, y, bw, bh]| x >= w || y >= h || bw == 0 || bh == 0) {
            return Err(BuildError::BadOption(format!("the seed box {x},{y},{bw},{bh} lies outside the {w}x{h} frame (after --roi and --downscale) or is empty")));
        }
        if expected == 0 {
            pb.set_length(reader.frames_read() as u64);
        }
        let read_at = classic_shot.as_ref().map_or(reader.frames_read() - chunk.len(), |s| s.start);
        let t = Instant::now();
        let (chunk, offset, masks, landmarks, not_its_own) = match (&matte_files, person_tracker.as_mut()) {
            (Some(files), _) => {
                let m = user_mattes(opts.mattes.as_deref().unwrap_or(Path::new(".")), files, read_at, chunk.len(), w, h, &pb)?;
                (chunk, read_at, m, Vec::new(), Vec::new())
            }
            (None, Some(pt)) => {
                let before = tracked.take();
                let (refined, probs) = std::thread::scope(|s| {
                    let track = s.spawn(|| pt.track(&chunk, w, h));
                    let refined = before.map(|(frames, at, probs)| refine_chunk(probs, backdrop.as_ref().map(|b| (b, &completed)), mosaic.as_deref().map(|m| (m, &against_mosaic)), at, (&unlike, &rejoined, &off_body, &heads), &frames, w, h, opts, &pb).map(|r| (frames, at, r.masks, r.landmarks, r.not_its_own)));
                    (refined, track.join().unwrap_or_else(|panic| std::panic::resume_unwind(panic)))
                });
                let probs = probs?;
                let refined = refined.transpose()?;
                if !chunk.is_empty() {
                    tracked = Some((chunk, read_at, probs));
                }
                match refined {
                    Some(r) => r,
                    None => {
                        seconds.segment += t.elapsed().as_secs_f64();
                        continue;
                    }
                }
            }
            (None, None) => {
                let all = video::Frames { rgb: chunk, width: fw, height: fh, fps: reader.fps };
                let (m, bg_light) = classic_frames(&all, opts, &pb, &mut overlays_dropped)?;
                light = light.or(bg_light);
                (all.rgb, read_at, m, Vec::new(), Vec::new())
            }
        };
        if let Some(dir) = &opts.write_mattes {
            write_mattes(dir, mattes_base + offset, &masks, w, h)?;
        }
        let (cuts, masks, cut_off) = cut_sprites(&chunk, w, h, masks, &landmarks, opts.read.first + offset as u32, opts.keep_cut_off, matte_files.is_none());
        off_body_frames.extend(cuts.iter().map(|c| c.frame).filter(|&f| not_its_own.get((f - opts.read.first) as usize - offset).copied().unwrap_or(false)));
        if light.is_none() {
            for (_, (f, m)) in chunk.iter().zip(&masks).enumerate().filter(|(k, _)| (offset + k) % LIGHT_EVERY == 0) {
                if let Some(m) = m {
                    outside.add_rgb8(f, w, h, Some(m));
                }
            }
        }
        seconds.segment += t.elapsed().as_secs_f64();
        let t = Instant::now();
        let pt = tracker.get_or_insert_with(|| points::PointTracker::new(w, h, &opts.points));
        let inputs: Vec<(&SpriteCut, &[u8], &[u8])> = cuts.iter().map(|c| {
            let k = (c.frame - opts.read.first) as usize - offset;
            (c, &chunk[k][..], masks[k].as_deref().unwrap_or(&[]))
        }).collect();
        pt.push(&inputs)?;
        seconds.points += t.elapsed().as_secs_f64();
        cut.found += masks.iter().filter(|m| m.is_some()).count() + cut_off.len();
        let t = Instant::now();
        let mut cuts = cuts;
        cut.shapes.extend(cuts.par_iter().map(|c| shape_of(c, &c.rgba)).collect::<Vec<_>>());
        for c in &mut cuts {
            let sprite = SpriteImage { width: c.bbox.w, height: c.bbox.h, rgba: if opts.keep_masks { c.rgba.clone() } else { std::mem::take(&mut c.rgba) } };
            store.put_frame(c.frame, &sprite).map_err(|cause| BuildError::SpriteStore { what: format!("keeping frame {}'s sprite", c.frame), cause })?;
        }
        seconds.matching += t.elapsed().as_secs_f64();
        cut.cuts.extend(cuts);
        cut.cut_off.extend(cut_off);
        if opts.keep_masks {
            cut.masks.extend(masks);
        } else {
            cut.masks.extend(std::iter::repeat_n(None, chunk.len()));
        }
    }
    pb.finish();
    let learned = person_tracker.as_ref().map(|t| person::TrackCounts { background_completed: completed.load(Ordering::Relaxed), unlike_dropped: unlike.load(Ordering::Relaxed), rejoined: rejoined.load(Ordering::Relaxed), heads_restored: heads.load(Ordering::Relaxed), off_body_dropped: off_body.load(Ordering::Relaxed), mosaic_size: mosaic.as_ref().map(|m| m.size()), mosaic_frames: against_mosaic.load(Ordering::Relaxed), ..t.counts() });
    let someone_else_frames: Vec<u32> = person_tracker.as_ref().map(|t| t.someone_else().iter().map(|f| f + opts.read.first).collect()).unwrap_or_default();
    let hidden_frames: Vec<u32> = person_tracker.as_ref().map(|t| t.hidden().iter().map(|f| f + opts.read.first).collect()).unwrap_or_default();
    let Some(size) = reader.size() else { return Err(BuildError::EmptyVideo { path: input.display().to_string() }) };
    let frames_read = classic_shot.as_ref().map_or(reader.frames_read(), ExactSizeIterator::len);
    let CutFrames { cuts, shapes, masks, cut_off: cut_off_frames, found } = cut;
    if cuts.is_empty() && found > 0 {
        return Err(BuildError::AllCutOff { frames: found });
    }
    if cuts.is_empty() {
        if opts.mattes.is_none() && opts.segmenter == Segmenter::Learned {
            return Err(BuildError::NoPerson { frames: frames_read });
        }
        return Err(BuildError::NoFigure { min_area: opts.min_area });
    }
    // A learned build keeps the selfie model's figure alone for a frame where the pose model
    // loses a person it saw elsewhere; where it saw no body in any kept frame, those figures are
    // parts of a person (fresh HMDB51 RATRACE wave clip: a face and a waving hand in close-up, one
    // hand-sized blob kept of 72 frames).
    if matte_files.is_none() && opts.segmenter == Segmenter::Learned && pose_saw_none(&cuts, &off_body_frames) {
        return Err(BuildError::NoWholePerson { frames: frames_read, selfie: cuts.len() });
    }
    let fp = tracker.map(points::PointTracker::finish).unwrap_or_else(|| points::PointTracker::new(0, 0, &opts.points).finish());

    let t = Instant::now();
    let pb = bar(opts.progress, 1, "match");
    let mut meta = graph_meta(input, size, frames_read, reader.fps, opts);
    meta.light = light.or_else(|| outside.stats());
    // Which shot of a clip cut together from several the graph holds.
    if let Some(k) = shot_kept.filter(|_| shot_ranges.len() > 1) {
        meta.params.insert("shot".to_string(), format!("{} of {}, source frames {}–{}", k + 1, shot_ranges.len(), shot_ranges[k][0], shot_ranges[k][1]));
    }
    // The graph's sprites carry their sizes; their pixels stay in the store. Without the masks
    // kept for scoring, the report's cuts keep no pixels either.
    let (mut graph, assemble_report) = assemble_graph(&cuts, shapes, size.0, &opts.matching, meta);
    pb.inc(1);
    pb.finish();
    seconds.matching += t.elapsed().as_secs_f64();

    let t = Instant::now();
    let pb = bar(opts.progress, 1, "points");
    points::attach(&mut graph, &cuts, &fp, &opts.points, &store)?;
    pb.inc(1);
    pb.finish();
    seconds.points += t.elapsed().as_secs_f64();

    let frames_of_cuts: Vec<u32> = cuts.iter().map(|c| c.frame).collect();
    let a = &assemble_report;
    let inbetweens = super::inbetween::add_inbetweens(&mut graph, &a.near_pairs, &frames_of_cuts, a.calibration.thresholds, opts.matching.inbetween_band, opts.matching.mirrors, &opts.inbetweens, &opts.points, Some(&mut store))?;
    seconds.points += inbetweens.seconds;

    let t = Instant::now();
    let pb = bar(opts.progress, 1, "write");
    graph.meta.build_seconds = t0.elapsed().as_secs_f64();
    crate::core::format::write_file_from(&graph, &store, output)?;
    pb.finish();
    seconds.write = t.elapsed().as_secs_f64();
    let report = BuildReport { frames: frames_read, cut_frames: cuts.len(), cut_off_frames, someone_else_frames, hidden_frames, off_body_frames, shots: shot_ranges, shot_kept, seconds, assemble: assemble_report, masks, cuts, width: size.0, frame_points: fp, learned, inbetweens, overlays_dropped };
    Ok((graph, report))
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_figure_beside_its_landmarks_body_is_not_theirs() {
        // A body standing at x 40–60 of a 200×100 region: shoulders at y 20, hips at 50 (a torso
        // 30 long: bones 7.5 px thick, 15 near it), ankles at 90.
        let mut lm = vec![[0.0f32, 0.0, 0.0]; 33];
        for (i, p) in [(11, [45.0, 20.0]), (12, [55.0, 20.0]), (23, [46.0, 50.0]), (24, [54.0, 50.0]), (25, [46.0, 70.0]), (26, [54.0, 70.0]), (27, [46.0, 90.0]), (28, [54.0, 90.0])] {
            lm[i] = [p[0], p[1], 0.9];
        }
        let near = super::super::body::Body::from_landmarks(&lm).unwrap().widened(NEAR_BODY).cover([0, 0, 200, 100]);
        let figure = |x0: usize, x1: usize| -> Vec<u8> { (0..200 * 100).map(|i| if (x0..x1).contains(&(i % 200)) && (15..95).contains(&(i / 200)) { 255 } else { 0 }).collect() };
        // The figure on the body: nearly all of it on them.
        assert!(segment::share_off_body(&figure(40, 60), &near) <= LANDMARKS_OFF);
        // The same figure 60 px aside (someone else's landmarks): all of it off them.
        assert!(segment::share_off_body(&figure(100, 120), &near) > 0.99);
        // The body with a piece of the scene as wide again beside it: half of it off them.
        assert!(segment::share_off_body(&figure(40, 100), &near) > LANDMARKS_OFF);
    }

    #[test]
    fn a_body_whose_landmarks_go_on_beyond_the_frame_is_cut_off_by_it() {
        // 640×480: the margin is 9 px.
        let mut lm = vec![[320.0f32, 240.0, 0.9]; 33];
        assert!(!beyond_frame(&lm, 640, 480));
        // An ankle the model places 5 px below the frame, unseen: within the margin.
        lm[27] = [300.0, 485.0, 0.2];
        assert!(!beyond_frame(&lm, 640, 480));
        // 30 px below it: the legs go on outside the frame, whatever its presence.
        lm[27] = [300.0, 510.0, 0.1];
        assert!(beyond_frame(&lm, 640, 480));
        // A hand raised out past the top, or a foot past the left side.
        lm[27] = [300.0, 400.0, 0.9];
        lm[15] = [330.0, -20.0, 0.3];
        assert!(beyond_frame(&lm, 640, 480));
        lm[15] = [330.0, 20.0, 0.9];
        lm[31] = [-12.0, 460.0, 0.4];
        assert!(beyond_frame(&lm, 640, 480));
    }

    #[test]
    fn figures_the_pose_model_never_saw_a_body_in_are_no_whole_person() {
        let cut = |frame: u32, landmarks: Vec<[f32; 3]>| SpriteCut { frame, bbox: BBox { x: 0, y: 0, w: 2, h: 2 }, rgba: vec![0; 16], landmarks };
        let selfie_only = [cut(3, Vec::new()), cut(4, Vec::new())];
        assert!(pose_saw_none(&selfie_only, &[]));
        // One frame the pose model saw: a person it lost in the others.
        let some = [cut(3, Vec::new()), cut(4, vec![[1.0, 1.0, 0.9]; 33])];
        assert!(!pose_saw_none(&some, &[]));
        // Landmarks dropped as not the figure's were still a body the model saw.
        assert!(!pose_saw_none(&selfie_only, &[4]));
    }

    #[test]
    fn large_frames_come_in_smaller_chunks() {
        assert_eq!(chunk_frames(640, 480), CHUNK_FRAMES);
        assert_eq!(chunk_frames(1080, 1920), CHUNK_FRAMES);
        assert_eq!(chunk_frames(1920, 1440), 12);
        assert_eq!(chunk_frames(7680, 4320), 4);
        assert!(chunk_frames(1920, 1440) * 1920 * 1440 * 3 <= CHUNK_BYTES);
    }

    /// A 200×100 matte of a 20-wide, 60-tall body at `x`, with an arm 4 px thick out to `reach`.
    fn figure(x: usize, reach: usize) -> (Vec<u8>, [usize; 4]) {
        let (w, h) = (200, 100);
        let mut m = vec![0u8; w * h];
        for y in 20..80 {
            for xx in x..x + 20 {
                m[y * w + xx] = 255;
            }
        }
        for y in 30..34 {
            for xx in x + 20..reach {
                m[y * w + xx] = 255;
            }
        }
        (m, [x, 20, reach.max(x + 20) - x + 1, 61])
    }

    #[test]
    fn a_fist_short_of_the_edge_is_not_cut_off_but_a_body_at_it_is() {
        let (w, h) = (200, 100);
        assert_eq!(edge_margin(w, h), 3);
        // The margin is 3 here, so the front rule never acts: a box at 2 px is cut off.
        let (m, b) = figure(100, 197);
        assert!(touches_edge(&m, b, w, h));
        let (m, b) = figure(100, 180);
        assert!(!touches_edge(&m, b, w, h));
    }

    #[test]
    fn within_the_margin_only_a_wide_front_is_cut_off() {
        // 640×480: the margin is 9 px.
        let (w, h) = (640, 480);
        let fig = |x0: usize, x1: usize, arm_to: usize| {
            let mut m = vec![0u8; w * h];
            for y in 100..400 {
                for x in x0..x1 {
                    m[y * w + x] = 255;
                }
            }
            for y in 150..160 {
                for x in x1..arm_to {
                    m[y * w + x] = 255;
                }
            }
            (m, [x0, 100, arm_to.max(x1) - x0 + 1, 301])
        };
        // A punch ending 6 px short of the right edge: its front is 10 of 300 rows.
        let (m, b) = fig(400, 460, 634);
        assert!(!touches_edge(&m, b, w, h));
        // The same ending 2 px short is cut off whatever its front.
        let (m, b) = fig(400, 460, 638);
        assert!(touches_edge(&m, b, w, h));
        // A body whose side is 6 px short of the edge: its front is all its height.
        let (m, b) = fig(574, 634, 634);
        assert!(touches_edge(&m, b, w, h));
        // Far from every edge.
        let (m, b) = fig(200, 260, 300);
        assert!(!touches_edge(&m, b, w, h));
    }
}
