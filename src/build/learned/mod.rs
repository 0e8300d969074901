//! The learned person matte's inference (issue 9): MediaPipe's TFLite models run with tract.
//!
//! The models come from the npm packages `@mediapipe/selfie_segmentation` and `@mediapipe/pose`
//! (Apache-2.0 per their package.json), fetched and checked by `.ci/fetch-models` into
//! [`default_model_dir`]. The published `tract-tflite` cannot load them as shipped, so
//! [`prepare`] first rewrites each flatbuffer into operators it runs.
//!
//! - [`SelfieSegmenter`]: `selfie_segmentation.tflite`, any RGB frame → person probability per
//!   pixel (the frame is resized to the model's 256×256 and the mask back).
//! - [`PoseLandmarker`]: `pose_landmark_{lite,full,heavy}.tflite` on a 256×256 person crop →
//!   39 landmarks, presence and a 256×256 segmentation logit map.
//!
//! Inputs are RGB u8, scaled to [0, 1] as MediaPipe feeds these models.

pub mod prepare;

use std::path::{Path, PathBuf};
use std::sync::Arc;

use tract_tflite::prelude::*;

/// Why a learned model could not be loaded or run.
#[derive(Debug, thiserror::Error)]
pub enum LearnedError {
    #[error(
        "model file {} not found: run `.ci/fetch-models` to fetch the models into {} \
         (or set SPRITEGRAPH_MODELS), or use `--segmenter classic`",
        path.display(), default_model_dir().display()
    )]
    MissingModel { path: PathBuf },
    #[error("cannot read model file {}: {source}", path.display())]
    Read { path: PathBuf, source: std::io::Error },
    #[error("cannot prepare model {} for tract: {source}", path.display())]
    Prepare { path: PathBuf, source: prepare::PrepareError },
    #[error("tract cannot load the prepared model {}: {message}", path.display())]
    Load { path: PathBuf, message: String },
    #[error("inference with {} failed: {message}", path.display())]
    Run { path: PathBuf, message: String },
    #[error("{}: expected {expected} bytes of RGB input, got {got}", path.display())]
    InputSize { path: PathBuf, expected: usize, got: usize },
}

/// Where `.ci/fetch-models` puts the models: `$SPRITEGRAPH_MODELS`, else
/// `$HOME/.cache/spritegraph/models`.
pub fn default_model_dir() -> PathBuf {
    if let Some(d) = std::env::var_os("SPRITEGRAPH_MODELS") {
        return PathBuf::from(d);
    }
    let home = std::env::var_os("HOME").unwrap_or_else(|| ".".into());
    PathBuf::from(home).join(".cache/spritegraph/models")
}

/// A prepared, optimised model with one NHWC f32 input.
struct Net {
    path: PathBuf,
    plan: Arc<TypedRunnableModel>,
    /// Input height and width.
    size: (usize, usize),
    /// What the preparation pass rewrote.
    stats: prepare::PrepareStats,
}

impl Net {
    fn load(path: &Path) -> Result<Net, LearnedError> {
        let path = path.to_path_buf();
        if !path.is_file() {
            return Err(LearnedError::MissingModel { path });
        }
        let bytes = std::fs::read(&path).map_err(|source| LearnedError::Read { path: path.clone(), source })?;
        let (prepared, stats) = prepare::prepare(&bytes).map_err(|source| LearnedError::Prepare { path: path.clone(), source })?;
        let load = |e: TractError| LearnedError::Load { path: path.clone(), message: format!("{e:#}") };
        let model = tract_tflite::tflite().model_for_read(&mut &prepared[..]).map_err(load)?;
        let shape = model.input_fact(0).map_err(load)?.shape.as_concrete().map(|s| s.to_vec());
        let size = match shape.as_deref() {
            Some([1, h, w, 3]) => (*h, *w),
            other => {
                let message = format!("input shape {other:?} is not [1, H, W, 3]");
                return Err(LearnedError::Load { path, message });
            }
        };
        let plan = model.into_optimized().map_err(load)?.into_runnable().map_err(load)?;
        Ok(Net { path, plan, size, stats })
    }

    /// Runs on an RGB image already at the model's input size; returns every output as f32.
    fn run(&self, rgb: &[u8]) -> Result<Vec<Vec<f32>>, LearnedError> {
        let (h, w) = self.size;
        if rgb.len() != h * w * 3 {
            return Err(LearnedError::InputSize { path: self.path.clone(), expected: h * w * 3, got: rgb.len() });
        }
        let run = |e: TractError| LearnedError::Run { path: self.path.clone(), message: format!("{e:#}") };
        let data: Vec<f32> = rgb.iter().map(|&v| v as f32 / 255.0).collect();
        let input = Tensor::from_shape(&[1, h, w, 3], &data).map_err(run)?;
        let outputs = self.plan.run(tvec!(input.into())).map_err(run)?;
        outputs.iter().map(|t| Ok(t.cast_to::<f32>()?.try_as_plain_ram()?.as_slice::<f32>()?.to_vec())).collect::<TractResult<Vec<_>>>().map_err(run)
    }
}

impl std::fmt::Debug for Net {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.debug_struct("Net").field("path", &self.path).field("size", &self.size).field("stats", &self.stats).finish()
    }
}

/// `selfie_segmentation.tflite`: person probability per pixel.
#[derive(Debug)]
pub struct SelfieSegmenter {
    net: Net,
}

impl SelfieSegmenter {
    pub fn load(path: impl AsRef<Path>) -> Result<SelfieSegmenter, LearnedError> {
        Ok(SelfieSegmenter { net: Net::load(path.as_ref())? })
    }

    /// The model's input size (height, width).
    pub fn input_size(&self) -> (usize, usize) {
        self.net.size
    }

    /// What [`prepare`] rewrote in this model.
    pub fn prepare_stats(&self) -> &prepare::PrepareStats {
        &self.net.stats
    }

    /// Person probabilities in [0, 1] at the input size, row-major, for an RGB image `w`×`h`.
    pub fn mask(&self, rgb: &[u8], w: usize, h: usize) -> Result<Vec<f32>, LearnedError> {
        if rgb.len() != w * h * 3 {
            return Err(LearnedError::InputSize { path: self.net.path.clone(), expected: w * h * 3, got: rgb.len() });
        }
        let (mh, mw) = self.net.size;
        let small = resize_bilinear_u8(rgb, w, h, 3, mw, mh);
        let out = self.net.run(&small)?;
        let mask = &out[0];
        Ok(resize_bilinear_f32(mask, mw, mh, w, h))
    }
}

/// What the pose landmark model says about a 256×256 person crop.
#[derive(Clone, Debug)]
pub struct PoseOutput {
    /// 33 body landmarks then 6 auxiliary ones: x, y (crop pixels), z, visibility and presence
    /// (the last two logits), as the model emits them.
    pub landmarks: [[f32; 5]; 39],
    /// Probability that a person is in the crop.
    pub presence: f32,
    /// Segmentation logits at the crop size (256×256, row-major).
    pub segmentation: Vec<f32>,
}

/// `pose_landmark_{lite,full,heavy}.tflite`.
#[derive(Debug)]
pub struct PoseLandmarker {
    net: Net,
}

impl PoseLandmarker {
    pub fn load(path: impl AsRef<Path>) -> Result<PoseLandmarker, LearnedError> {
        Ok(PoseLandmarker { net: Net::load(path.as_ref())? })
    }

    /// The crop size the model takes (height, width): 256×256.
    pub fn input_size(&self) -> (usize, usize) {
        self.net.size
    }

    /// What [`prepare`] rewrote in this model.
    pub fn prepare_stats(&self) -> &prepare::PrepareStats {
        &self.net.stats
    }

    /// Runs on an RGB crop at [`Self::input_size`].
    pub fn run(&self, crop_rgb: &[u8]) -> Result<PoseOutput, LearnedError> {
        let out = self.net.run(crop_rgb)?;
        let bad = |what: &str| LearnedError::Run { path: self.net.path.clone(), message: format!("unexpected outputs: {what}") };
        let (lm, presence, seg) = match &out[..] {
            [lm, p, seg, ..] if lm.len() == 39 * 5 && p.len() == 1 => (lm, p[0], seg),
            _ => return Err(bad(&format!("{} outputs of sizes {:?}", out.len(), out.iter().map(Vec::len).collect::<Vec<_>>()))),
        };
        let (h, w) = self.net.size;
        if seg.len() != h * w {
            return Err(bad("segmentation size"));
        }
        let mut landmarks = [[0f32; 5]; 39];
        for (i, l) in landmarks.iter_mut().enumerate() {
            l.copy_from_slice(&lm[i * 5..i * 5 + 5]);
        }
        Ok(PoseOutput { landmarks, presence, segmentation: seg.clone() })
    }
}

/// Bilinear resize with pixel-centre alignment (half-pixel), clamped at the borders. (Plain
/// arguments: source and destination sizes, channel count, and how to read and write a value.)
#[allow(clippy::too_many_arguments)]
fn resample<T: Copy>(src: &[T], sw: usize, sh: usize, ch: usize, dw: usize, dh: usize, get: impl Fn(T) -> f32, mut put: impl FnMut(f32)) {
    let axis = |d: usize, s: usize, n: usize| {
        let x = ((d as f32 + 0.5) * s as f32 / n as f32 - 0.5).clamp(0.0, (s - 1) as f32);
        let x0 = x.floor() as usize;
        (x0, (x0 + 1).min(s - 1), x - x0 as f32)
    };
    for y in 0..dh {
        let (y0, y1, fy) = axis(y, sh, dh);
        for x in 0..dw {
            let (x0, x1, fx) = axis(x, sw, dw);
            for c in 0..ch {
                let p = |yy: usize, xx: usize| get(src[(yy * sw + xx) * ch + c]);
                let top = p(y0, x0) * (1.0 - fx) + p(y0, x1) * fx;
                let bottom = p(y1, x0) * (1.0 - fx) + p(y1, x1) * fx;
                put(top * (1.0 - fy) + bottom * fy);
            }
        }
    }
}

/// Resizes an interleaved u8 image (`ch` channels) to `dw`×`dh`.
pub fn resize_bilinear_u8(src: &[u8], sw: usize, sh: usize, ch: usize, dw: usize, dh: usize) -> Vec<u8> {
    if (sw, sh) == (dw, dh) {
        return src.to_vec();
    }
    let mut out = Vec::with_capacity(dw * dh * ch);
    resample(src, sw, sh, ch, dw, dh, |v| v as f32, |v| out.push(v.round().clamp(0.0, 255.0) as u8));
    out
}

/// Resizes a one-channel f32 map to `dw`×`dh`.
pub fn resize_bilinear_f32(src: &[f32], sw: usize, sh: usize, dw: usize, dh: usize) -> Vec<f32> {
    if (sw, sh) == (dw, dh) {
        return src.to_vec();
    }
    let mut out = Vec::with_capacity(dw * dh);
    resample(src, sw, sh, 1, dw, dh, |v| v, |v| out.push(v));
    out
}
