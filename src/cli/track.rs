//! `spritegraph track-background`: the background clip's camera motion (Sec. VI of Kobayashi et
//! al.; [`spritegraph::core::camera`]) written as `motion.json`.

use anyhow::{Context, Result};
use clap::{Args, ValueEnum};
use spritegraph::core::camera::{Gray, Model, MotionFile, Options, Tracker};
use std::path::{Path, PathBuf};

/// The camera motion fitted.
#[derive(Debug, Clone, Copy, PartialEq, Eq, ValueEnum)]
pub enum ModelArg {
    /// Pan only.
    Translation,
    /// Pan, zoom and roll.
    Similarity,
    /// A plane in perspective (a wide pan, a tilt): eight parameters; motion.json then also holds
    /// `homographies`.
    Homography,
}

impl From<ModelArg> for Model {
    fn from(m: ModelArg) -> Model {
        match m {
            ModelArg::Translation => Model::Translation,
            ModelArg::Similarity => Model::Similarity,
            ModelArg::Homography => Model::Homography,
        }
    }
}

/// Arguments of `track-background`.
#[derive(Debug, Args)]
pub struct TrackArgs {
    /// The background clip: a video or an image sequence (`dir/frame_%04d.png`).
    video: PathBuf,
    /// Where to write motion.json (atomically).
    #[arg(short, long)]
    output: PathBuf,
    /// The motion fitted per frame pair.
    #[arg(long, value_enum, default_value = "similarity")]
    model: ModelArg,
    /// No progress bar.
    #[arg(long)]
    quiet: bool,
}

/// Tracks every frame of `video` from its first; `progress` gets the frames done.
pub(crate) fn track(video: &Path, model: Model, progress: &dyn Fn(u64)) -> Result<MotionFile> {
    let mut reader = spritegraph::build::video::Reader::open(video, &spritegraph::build::video::ReadOptions { downscale: 1, ..Default::default() })?;
    let mut tracker = Tracker::new(Options { model, ..Options::default() });
    let mut done = 0u64;
    loop {
        let chunk = reader.next_chunk(16)?;
        if chunk.is_empty() {
            break;
        }
        let (w, h) = reader.size().context("the reader gave frames without a size")?;
        for rgb in chunk {
            let g = Gray::from_rgb8(&rgb, w as usize, h as usize).with_context(|| format!("frame {done} of {}", video.display()))?;
            tracker.push(g).with_context(|| format!("frame {done} of {}", video.display()))?;
            done += 1;
            progress(done);
        }
    }
    let (w, h) = reader.size().with_context(|| format!("{} has no frames", video.display()))?;
    Ok(MotionFile::of(&tracker, w as usize, h as usize))
}

/// Runs `track-background`.
pub fn run(a: TrackArgs) -> Result<()> {
    use indicatif::{ProgressBar, ProgressDrawTarget, ProgressStyle};
    let pb = if super::show_progress(a.quiet) { ProgressBar::with_draw_target(None, ProgressDrawTarget::stderr()) } else { ProgressBar::hidden() };
    pb.set_style(ProgressStyle::with_template("tracking {spinner} {pos} frames {elapsed} ({per_sec})").unwrap_or_else(|_| ProgressStyle::default_spinner()));
    let motion = track(&a.video, a.model.into(), &|n| pb.set_position(n))?;
    pb.finish_and_clear();
    let text = serde_json::to_string(&motion)?;
    super::write_atomic(&a.output, text.as_bytes())?;
    let lost = motion.inliers.iter().skip(1).filter(|i| i.is_none()).count();
    let last = motion.frames.last().copied().unwrap_or([1.0, 0.0, 0.0, 0.0]);
    eprintln!("tracked {} frames of {}x{} ({} pairs without a motion, taken as still); last frame: scale {:.4}, translation ({:.1}, {:.1}) px", motion.frames.len(), motion.width, motion.height, lost, last[0].hypot(last[1]), last[2], last[3]);
    Ok(())
}
