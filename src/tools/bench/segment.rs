//! `bench segment`: the segmentation stage on clips, per clip — time per frame, frames with a
//! figure, how steady the figure's box height is, and IoU against the truth where there is one
//! (the synthetic actor).

use crate::build::{BuildOptions, Segmenter};
use anyhow::{Context, Result};
use serde::Serialize;
use std::path::{Path, PathBuf};

/// One clip's figures (`bench segment --json`, array `clips`).
#[derive(Debug, Clone, Serialize)]
pub struct ClipSegment {
    /// The clip (file name, or `synthetic actor`).
    pub clip: String,
    /// `learned` or `classic`.
    pub segmenter: String,
    /// Frames read.
    pub frames: usize,
    /// Frames where a figure was cut (and kept).
    pub frames_with_figure: usize,
    /// Frames skipped because the figure touched the frame's edge.
    pub frames_cut_off: usize,
    /// Segmentation stage alone, per frame read.
    pub ms_per_frame: f64,
    /// The whole build (decode to write), per frame read.
    pub build_ms_per_frame: f64,
    /// Peak resident memory of the process during this clip's build, MiB (Linux: `VmHWM` after
    /// resetting it; `None` where that is not available).
    pub peak_memory_mib: Option<f64>,
    /// Share of frames with a figure whose box height is within 25 % of the clip's median height.
    pub box_height_stability: f64,
    /// The same for the box's diagonal, which a figure that turns over (a cartwheel, a roll)
    /// keeps where its height does not: upright with arms up, on its hands mid-wheel and in a
    /// star on the diagonal, a body spans about its own length.
    pub box_diagonal_stability: f64,
    /// The same share for the box of the pose model's body landmarks (those present), over the
    /// frames that have them: how much the body's own height changes, apart from the matte. A
    /// figure that turns over changes it as much as its box does; a matte that takes in
    /// something else, or loses a part, changes only the box. `None` without landmarks (the
    /// classic segmenter).
    pub landmark_height_stability: Option<f64>,
    /// The frames (the clip's, from 0) whose sprite was kept without landmarks because over a
    /// quarter of its figure lay off them (the build's `off their landmarks`): where the pose
    /// model's landmarks were someone else's or wrong, or the figure held a piece of the scene.
    pub frames_off_landmarks: Vec<u32>,
    /// The frames (the clip's, from 0) that begin a new shot ([`crate::build::shots`]); the build
    /// and these figures are of the longest shot alone (`frames` its frames).
    pub shot_cuts: Vec<u32>,
    /// Mean IoU against the true masks (synthetic actor only).
    pub mean_iou: Option<f64>,
    /// Worst frame's IoU against the true masks (synthetic actor only).
    pub worst_iou: Option<f64>,
    /// The frames (from 0) whose IoU is below 0.85, with their IoU (synthetic actor only).
    #[serde(skip_serializing_if = "Vec::is_empty")]
    pub frames_below_085: Vec<(usize, f64)>,
}

/// `bench segment --json`.
#[derive(Debug, Clone, Serialize)]
pub struct SegmentBench {
    /// One entry per clip, in the order given (the synthetic actor first when asked for).
    pub clips: Vec<ClipSegment>,
}

/// Share of `heights` within 25 % of their median (1 when empty).
#[must_use]
pub fn box_height_stability(heights: &[u32]) -> f64 {
    stability(&heights.iter().map(|&h| f64::from(h)).collect::<Vec<_>>())
}

/// The height of the box of `landmarks` (`[x, y, presence]`) present above ½; `None` with
/// fewer than two.
#[must_use]
pub fn landmark_height(landmarks: &[[f32; 3]]) -> Option<f64> {
    let ys: Vec<f32> = landmarks.iter().filter(|l| l[2] > 0.5 && l[1].is_finite()).map(|l| l[1]).collect();
    (ys.len() >= 2).then(|| f64::from(ys.iter().copied().fold(f32::MIN, f32::max) - ys.iter().copied().fold(f32::MAX, f32::min)))
}

/// Share of `values` within 25 % of their median (1 when empty).
#[must_use]
pub fn stability(values: &[f64]) -> f64 {
    if values.is_empty() {
        return 1.0;
    }
    let mut sorted = values.to_vec();
    sorted.sort_by(f64::total_cmp);
    let median = sorted[sorted.len() / 2];
    values.iter().filter(|&&v| (v - median).abs() <= 0.25 * median).count() as f64 / values.len() as f64
}

/// Builds `input` with `segmenter` into a temporary file and reports the segmentation figures.
/// Resets the process's peak resident memory (Linux `clear_refs` 5); false where unsupported.
pub(crate) fn reset_peak_memory() -> bool {
    std::fs::write("/proc/self/clear_refs", "5").is_ok()
}

/// The process's peak resident memory since the last reset, MiB (Linux `VmHWM`).
pub(crate) fn peak_memory_mib() -> Option<f64> {
    status_mib("VmHWM:")
}

/// The process's resident memory now, MiB (Linux `VmRSS`).
pub(crate) fn resident_mib() -> Option<f64> {
    status_mib("VmRSS:")
}

fn status_mib(key: &str) -> Option<f64> {
    let status = std::fs::read_to_string("/proc/self/status").ok()?;
    let line = status.lines().find(|l| l.starts_with(key))?;
    let kib: f64 = line.split_whitespace().nth(1)?.parse().ok()?;
    Some(kib / 1024.0)
}

fn measure(input: &Path, name: String, opts: &BuildOptions) -> Result<(ClipSegment, crate::build::BuildReport)> {
    let tmp = tempfile::tempdir()?;
    let reset = reset_peak_memory();
    let t = std::time::Instant::now();
    let (_, report) = crate::build::build(input, &tmp.path().join("clip.sgraph"), opts).with_context(|| format!("building {}", input.display()))?;
    let wall = t.elapsed().as_secs_f64();
    let n = report.frames.max(1) as f64;
    let heights: Vec<u32> = report.cuts.iter().map(|c| c.bbox.h).collect();
    let clip = ClipSegment {
        clip: name,
        segmenter: format!("{:?}", opts.segmenter).to_lowercase(),
        frames: report.frames,
        frames_with_figure: report.cut_frames,
        frames_cut_off: report.cut_off_frames.len(),
        ms_per_frame: report.seconds.segment * 1000.0 / n,
        build_ms_per_frame: wall * 1000.0 / n,
        peak_memory_mib: if reset { peak_memory_mib() } else { None },
        box_height_stability: box_height_stability(&heights),
        box_diagonal_stability: stability(&report.cuts.iter().map(|c| f64::from(c.bbox.w).hypot(f64::from(c.bbox.h))).collect::<Vec<_>>()),
        landmark_height_stability: Some(report.cuts.iter().filter_map(|c| landmark_height(&c.landmarks)).collect::<Vec<_>>()).filter(|v| !v.is_empty()).map(|v| stability(&v)),
        frames_off_landmarks: report.off_body_frames.clone(),
        shot_cuts: report.shots.iter().skip(1).map(|s| s[0]).collect(),
        mean_iou: None,
        worst_iou: None,
        frames_below_085: Vec::new(),
    };
    Ok((clip, report))
}

/// Runs the benchmark: the synthetic actor (`synthetic_frames` frames, 0 for none, scored against
/// its true masks) and then each clip, all with `segmenter`, the clips with `clip_seed` as their
/// seed box (`build --seed-box`).
///
/// # Errors
/// A clip that cannot be read or built, or missing models for the learned segmenter.
pub fn run(clips: &[PathBuf], synthetic_frames: u32, synthetic_width: u32, segmenter: Segmenter, base: &BuildOptions, clip_seed: Option<[usize; 4]>) -> Result<SegmentBench> {
    // The clips are built as the command line builds them (no masks kept); the synthetic actor
    // keeps its masks to be scored.
    let opts = BuildOptions { segmenter, progress: false, keep_masks: false, ..base.clone() };
    let mut out = Vec::new();
    if synthetic_frames > 0 {
        let tmp = tempfile::tempdir()?;
        let truth = crate::tools::synth::write_clip(tmp.path(), synthetic_frames, synthetic_width, 1, false)?;
        let name = format!("synthetic actor {synthetic_width}x{}", synthetic_width * 3 / 4);
        let (mut clip, report) = measure(&tmp.path().join("frames/frame_%04d.png"), name, &BuildOptions { keep_masks: true, ..opts.clone() })?;
        let masks: Vec<Vec<u8>> = (0..truth.frames.len()).map(|f| Ok(image::open(tmp.path().join(format!("masks/mask_{f:04}.png")))?.to_luma8().into_raw())).collect::<Result<_>>()?;
        let (mean, worst) = crate::tools::quality::segmentation_iou(&report.masks, &masks);
        (clip.mean_iou, clip.worst_iou) = (Some(mean), Some(worst));
        clip.frames_below_085 = crate::tools::quality::frame_iou(&report.masks, &masks).into_iter().enumerate().filter(|&(_, v)| v < 0.85).collect();
        out.push(clip);
    }
    let opts = BuildOptions { seed_box: clip_seed.or(opts.seed_box), ..opts };
    for c in clips {
        let name = c.file_name().map_or_else(|| c.display().to_string(), |n| n.to_string_lossy().into_owned());
        out.push(measure(c, name, &opts)?.0);
    }
    Ok(SegmentBench { clips: out })
}

#[cfg(test)]
mod tests {
    use super::{box_height_stability, landmark_height, stability};

    #[test]
    fn landmark_height_spans_the_present_landmarks() {
        let mut lm = vec![[0.0f32, 0.0, 0.0]; 33];
        assert_eq!(landmark_height(&lm), None);
        lm[0] = [10.0, 20.0, 0.9];
        assert_eq!(landmark_height(&lm), None, "one landmark has no height");
        lm[28] = [12.0, 140.0, 0.8];
        lm[27] = [12.0, 400.0, 0.2];
        assert_eq!(landmark_height(&lm), Some(120.0), "the absent ankle does not count");
        lm[5] = [f32::NAN, f32::NAN, 0.9];
        assert_eq!(landmark_height(&lm), Some(120.0));
    }

    #[test]
    fn stability_counts_boxes_near_the_median_height() {
        assert_eq!(box_height_stability(&[]), 1.0);
        assert_eq!(box_height_stability(&[100, 100, 110, 90]), 1.0);
        // 30 and 200 are more than 25 % off the median 100.
        assert_eq!(box_height_stability(&[100, 100, 30, 200]), 0.5);
        // A body turning over: tall, wide, diagonal; its diagonal stays.
        let boxes = [(40.0f64, 200.0f64), (200.0, 60.0), (150.0, 120.0), (45.0, 195.0)];
        assert_eq!(stability(&boxes.iter().map(|b| b.1).collect::<Vec<_>>()), 0.5);
        assert_eq!(stability(&boxes.iter().map(|b| b.0.hypot(b.1)).collect::<Vec<_>>()), 1.0);
    }
}
