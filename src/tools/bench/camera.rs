//! `bench camera`: the background camera tracker of [`crate::core::camera`] on the generated
//! panned, zoomed and rolled clip of [`crate::tools::panned`] (640×480, 300 frames; a pure pan for
//! the translation model, the same clip seen in perspective for the homography model), without and
//! with a figure walking across it: the error per frame pair, the drift of the accumulated motion,
//! and milliseconds per frame (tracking only; the frames are generated beforehand).

use crate::core::camera::{Gray, Model, Options, Tracker};
use crate::tools::panned::{score_projective, MotionError, PannedClip};
use anyhow::Result;
use rayon::prelude::*;
use serde::Serialize;

/// One clip's figures.
#[derive(Debug, Clone, Serialize)]
pub struct CameraRun {
    /// Whether the walking figure covers part of the background.
    pub figure: bool,
    /// Errors against the truth (pixels).
    pub error: MotionError,
    /// Mean share of tracked features that are inliers.
    pub inlier_share: f64,
    /// Pairs that gave no motion.
    pub lost_pairs: usize,
    /// Tracking time per frame (pyramid, features, Lucas–Kanade, RANSAC), ms, one thread.
    pub ms_per_frame: f64,
}

/// `bench camera --json`.
#[derive(Debug, Clone, Serialize)]
pub struct CameraBench {
    /// Frame width.
    pub width: usize,
    /// Frame height.
    pub height: usize,
    /// Frames per clip.
    pub frames: usize,
    /// `translation`, `similarity` or `homography`.
    pub model: String,
    /// Whether the clip is seen in perspective (the truth a homography).
    pub perspective: bool,
    /// The plain clip, then the clip with the figure.
    pub runs: Vec<CameraRun>,
}

/// Tracks `clip` with `opt`; returns the motion, the fits' inlier share, lost pairs and ms per frame.
///
/// # Errors
/// When the clip's frames cannot be tracked at all (a bug in the generator).
pub fn track(clip: &PannedClip, opt: &Options) -> Result<(Vec<crate::core::camera::Similarity>, f64, usize, f64)> {
    let (t, share, lost, ms) = track_projective(clip, opt)?;
    Ok((t.motion().to_vec(), share, lost, ms))
}

/// [`track`], returning the tracker (its similarities and homographies).
///
/// # Errors
/// As [`track`].
pub fn track_projective(clip: &PannedClip, opt: &Options) -> Result<(Tracker, f64, usize, f64)> {
    let frames: Vec<Gray> = (0..clip.frames).into_par_iter().map(|t| Gray::from_rgb8(&clip.frame(t), clip.width, clip.height)).collect::<Result<_, _>>()?;
    let mut tracker = Tracker::new(*opt);
    let start = std::time::Instant::now();
    for f in frames {
        tracker.push(f)?;
    }
    let ms = start.elapsed().as_secs_f64() * 1e3 / clip.frames.max(1) as f64;
    let fits = &tracker.fits()[1..];
    let lost = fits.iter().filter(|f| f.is_none()).count();
    let share = fits.iter().flatten().map(|f| f.inliers as f64 / f.tracked.max(1) as f64).sum::<f64>() / (fits.len() - lost).max(1) as f64;
    Ok((tracker, share, lost, ms))
}

/// Runs the benchmark at `width × 3/4·width`, `frames` frames.
///
/// # Errors
/// As [`track`].
pub fn run(width: usize, frames: usize, model: Model, perspective: bool) -> Result<CameraBench> {
    let height = width * 3 / 4;
    let opt = Options { model, ..Options::default() };
    let mut runs = Vec::new();
    for figure in [false, true] {
        // The translation model gets a pure pan; the similarity model the pan, zoom and roll;
        // `perspective` adds the tilt and swing.
        // The clip in perspective also zooms and rolls.
        let clip = PannedClip { width, height, frames, figure, zoom: model != Model::Translation || perspective, perspective, ..PannedClip::standard() };
        let (tracker, inlier_share, lost_pairs, ms_per_frame) = track_projective(&clip, &opt)?;
        runs.push(CameraRun { figure, error: score_projective(&clip, tracker.projective()), inlier_share, lost_pairs, ms_per_frame });
    }
    Ok(CameraBench { width, height, frames, model: format!("{model:?}").to_lowercase(), perspective, runs })
}
