//! Reading frames with OpenCV's video I/O (FFmpeg or GStreamer back end, or an image sequence
//! such as `frame_%04d.png`). The only place besides [`super::grabcut`] where OpenCV types live;
//! frames leave as plain RGB8 buffers.

use super::BuildError;
use opencv::core::{Mat, Rect, Size};
use opencv::prelude::*;
use opencv::{imgproc, videoio};
use std::path::Path;

/// Decoded frames, RGB8, rows top to bottom.
#[derive(Debug, Clone)]
pub struct Frames {
    /// One buffer per frame, `width * height * 3` bytes.
    pub rgb: Vec<Vec<u8>>,
    /// Width after crop and downscale.
    pub width: u32,
    /// Height after crop and downscale.
    pub height: u32,
    /// Frames per second reported by the container (0 when unknown).
    pub fps: f64,
}

/// Which frames to read and how to shape them.
#[derive(Debug, Clone, Default)]
pub struct ReadOptions {
    /// First frame to keep.
    pub first: u32,
    /// Last frame to keep (inclusive), `None` for the end.
    pub last: Option<u32>,
    /// Region of interest x, y, w, h in source pixels.
    pub roi: Option<[u32; 4]>,
    /// Integer downscale factor (1 = none).
    pub downscale: u32,
}

fn cv(path: &Path, e: opencv::Error) -> BuildError {
    BuildError::Video { path: path.display().to_string(), why: e.message }
}

/// Reads frames from `input`, calling `progress(frames_read)` as it goes.
///
/// # Errors
/// [`BuildError::Video`] when the input cannot be opened or decoded, [`BuildError::EmptyVideo`]
/// when no frame is left after the range.
pub fn read(input: &Path, opts: &ReadOptions, progress: &dyn Fn(u64)) -> Result<Frames, BuildError> {
    let name = input.to_str().ok_or_else(|| BuildError::Video { path: input.display().to_string(), why: "path is not UTF-8".into() })?;
    let is_sequence = name.contains('%');
    if !is_sequence && !input.is_file() {
        return Err(BuildError::Video { path: name.into(), why: "no such file".into() });
    }
    let api = if is_sequence { videoio::CAP_IMAGES } else { videoio::CAP_ANY };
    let mut cap = videoio::VideoCapture::from_file(name, api).map_err(|e| cv(input, e))?;
    if !cap.is_opened().map_err(|e| cv(input, e))? {
        return Err(BuildError::Video { path: name.into(), why: "OpenCV cannot open it as a video or image sequence".into() });
    }
    let fps = cap.get(videoio::CAP_PROP_FPS).unwrap_or(0.0);
    let mut frames = Vec::new();
    let (mut width, mut height) = (0u32, 0u32);
    let mut index = 0u32;
    let mut bgr = Mat::default();
    loop {
        if opts.last.is_some_and(|l| index > l) {
            break;
        }
        let ok = cap.read(&mut bgr).map_err(|e| cv(input, e))?;
        if !ok || bgr.empty() {
            break;
        }
        if index < opts.first {
            index += 1;
            continue;
        }
        let mut img = bgr.clone();
        if let Some([x, y, w, h]) = opts.roi {
            let r = Rect::new(x as i32, y as i32, w as i32, h as i32);
            let full = Rect::new(0, 0, img.cols(), img.rows());
            if r.x < 0 || r.y < 0 || r.x + r.width > full.width || r.y + r.height > full.height || r.width <= 0 || r.height <= 0 {
                return Err(BuildError::BadOption(format!("region of interest {x},{y},{w},{h} is outside the {}x{} frame", full.width, full.height)));
            }
            img = Mat::roi(&img, r).map_err(|e| cv(input, e))?.try_clone().map_err(|e| cv(input, e))?;
        }
        if opts.downscale > 1 {
            let mut small = Mat::default();
            let size = Size::new(img.cols() / opts.downscale as i32, img.rows() / opts.downscale as i32);
            imgproc::resize(&img, &mut small, size, 0.0, 0.0, imgproc::INTER_AREA).map_err(|e| cv(input, e))?;
            img = small;
        }
        let mut rgb = Mat::default();
        imgproc::cvt_color_def(&img, &mut rgb, imgproc::COLOR_BGR2RGB).map_err(|e| cv(input, e))?;
        let (w, h) = (rgb.cols() as u32, rgb.rows() as u32);
        if frames.is_empty() {
            (width, height) = (w, h);
        } else if (w, h) != (width, height) {
            return Err(BuildError::Video { path: name.into(), why: format!("frame {index} is {w}x{h}, earlier frames {width}x{height}") });
        }
        let bytes = rgb.data_bytes().map_err(|e| cv(input, e))?;
        frames.push(bytes.to_vec());
        index += 1;
        progress(frames.len() as u64);
    }
    if frames.is_empty() {
        return Err(BuildError::EmptyVideo { path: name.into() });
    }
    Ok(Frames { rgb: frames, width, height, fps })
}

/// Writes RGB8 frames as a video (mp4v in .mp4, or whatever OpenCV picks for the extension).
///
/// # Errors
/// [`BuildError::Video`] when no writer opens.
pub fn write(path: &Path, frames: &[Vec<u8>], width: u32, height: u32, fps: f64) -> Result<(), BuildError> {
    let name = path.to_str().ok_or_else(|| BuildError::Video { path: path.display().to_string(), why: "path is not UTF-8".into() })?;
    let fourcc = videoio::VideoWriter::fourcc('m', 'p', '4', 'v').map_err(|e| cv(path, e))?;
    let mut wr = videoio::VideoWriter::new(name, fourcc, fps, Size::new(width as i32, height as i32), true).map_err(|e| cv(path, e))?;
    if !wr.is_opened().map_err(|e| cv(path, e))? {
        return Err(BuildError::Video { path: name.into(), why: "no video writer for this format".into() });
    }
    for f in frames {
        let m = Mat::new_rows_cols_with_data(height as i32, (width * 3) as i32, f).map_err(|e| cv(path, e))?;
        let m = m.reshape(3, height as i32).map_err(|e| cv(path, e))?;
        let mut bgr = Mat::default();
        imgproc::cvt_color_def(&m, &mut bgr, imgproc::COLOR_RGB2BGR).map_err(|e| cv(path, e))?;
        wr.write(&bgr).map_err(|e| cv(path, e))?;
    }
    wr.release().map_err(|e| cv(path, e))?;
    Ok(())
}
