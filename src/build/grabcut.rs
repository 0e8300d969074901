//! The graph-cut refinement of Sec. III-A: OpenCV GrabCut (Rother, Kolmogorov, Blake, "GrabCut:
//! interactive foreground extraction using iterated graph cuts", SIGGRAPH 2004, after Boykov and
//! Jolly's graph cut, ref. [16] of the paper) initialised from the background-model mask inside the
//! figure's box.

use super::BuildError;
use opencv::core::{Mat, Rect, Scalar, CV_8UC1};
use opencv::prelude::*;
use opencv::imgproc;

/// The seed of OpenCV's RNG before each GrabCut.
const GRABCUT_SEED: i32 = 0x5EED;

fn cv(e: opencv::Error) -> BuildError {
    BuildError::Segment(e.message)
}

/// A pixel's prior for [`refine_with_prior`], GrabCut's four labels.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Prior {
    /// Sure background: never foreground.
    Background,
    /// Probably background.
    ProbableBackground,
    /// Probably foreground.
    ProbableForeground,
    /// Sure foreground: always foreground.
    Foreground,
}

impl Prior {
    fn label(self) -> u8 {
        (match self {
            Prior::Background => imgproc::GC_BGD,
            Prior::ProbableBackground => imgproc::GC_PR_BGD,
            Prior::ProbableForeground => imgproc::GC_PR_FGD,
            Prior::Foreground => imgproc::GC_FGD,
        }) as u8
    }
}

/// Refines `mask` (full frame, 0/255) inside `region` (x, y, w, h) of the RGB8 `frame` with
/// `iterations` of GrabCut: mask pixels start as probable foreground, the rest of the region as
/// probable background, the region's one-pixel border as sure background. Returns the refined
/// mask of the region (0/255, `w × h`).
///
/// # Errors
/// [`BuildError::Segment`] if OpenCV fails.
pub fn refine(frame: &[u8], width: usize, mask: &[u8], region: [usize; 4], iterations: i32) -> Result<Vec<u8>, BuildError> {
    refine_excluding(frame, width, mask, None, region, iterations)
}

/// [`refine`] with the pixels where `exclude` (full frame, when given) is not 0 as sure
/// background: what is known not to be the figure (a burned-in overlay, [`super::overlay`]).
///
/// # Errors
/// [`BuildError::Segment`] if OpenCV fails.
pub fn refine_excluding(frame: &[u8], width: usize, mask: &[u8], exclude: Option<&[u8]>, region: [usize; 4], iterations: i32) -> Result<Vec<u8>, BuildError> {
    let [rx, ry, rw, rh] = region;
    let mut init = Vec::with_capacity(rw * rh);
    for y in ry..ry + rh {
        for x in rx..rx + rw {
            let border = x == rx || y == ry || x == rx + rw - 1 || y == ry + rh - 1;
            let excluded = exclude.is_some_and(|e| e[y * width + x] != 0);
            init.push(if border || excluded { Prior::Background } else if mask[y * width + x] != 0 { Prior::ProbableForeground } else { Prior::ProbableBackground });
        }
    }
    refine_with_prior(frame, width, &init, region, iterations)
}

/// Runs `iterations` of GrabCut inside `region` (x, y, w, h) of the RGB8 `frame` (`width` pixels
/// a row) from the per-pixel `prior` of the region (`w × h`, row-major). Returns the region's
/// mask (0/255). The prior needs both a foreground and a background label somewhere.
///
/// # Errors
/// [`BuildError::Segment`] if OpenCV fails.
pub fn refine_with_prior(frame: &[u8], width: usize, prior: &[Prior], region: [usize; 4], iterations: i32) -> Result<Vec<u8>, BuildError> {
    let [rx, ry, rw, rh] = region;
    let mut bgr = Vec::with_capacity(rw * rh * 3);
    for y in ry..ry + rh {
        for x in rx..rx + rw {
            let i = (y * width + x) * 3;
            bgr.extend_from_slice(&[frame[i + 2], frame[i + 1], frame[i]]);
        }
    }
    let init: Vec<u8> = prior.iter().map(|p| p.label()).collect();
    let img = Mat::new_rows_cols_with_data(rh as i32, (rw * 3) as i32, &bgr).map_err(cv)?;
    let img = img.reshape(3, rh as i32).map_err(cv)?.try_clone().map_err(cv)?;
    let mut m = Mat::new_rows_cols_with_default(rh as i32, rw as i32, CV_8UC1, Scalar::all(0.0)).map_err(cv)?;
    m.data_bytes_mut().map_err(cv)?.copy_from_slice(&init);
    let (mut bg_model, mut fg_model) = (Mat::default(), Mat::default());
    // GrabCut seeds its colour models with k-means on OpenCV's thread-local RNG, whose state
    // depends on what that worker thread ran before: reset it so each frame's cut is the same
    // whichever thread runs it, and builds are reproducible.
    opencv::core::set_rng_seed(GRABCUT_SEED).map_err(cv)?;
    imgproc::grab_cut(&img, &mut m, Rect::new(0, 0, rw as i32, rh as i32), &mut bg_model, &mut fg_model, iterations, imgproc::GC_INIT_WITH_MASK).map_err(cv)?;
    let out = m.data_bytes().map_err(cv)?;
    Ok(out.iter().map(|v| if i32::from(*v) == imgproc::GC_FGD || i32::from(*v) == imgproc::GC_PR_FGD { 255 } else { 0 }).collect())
}
