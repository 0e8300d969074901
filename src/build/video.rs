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

/// The file name of frame `i` of a printf-style pattern with one `%d` or `%0Nd`.
fn pattern_path(pattern: &str, i: u32) -> Option<String> {
    let at = pattern.find('%')?;
    let rest = &pattern[at + 1..];
    let end = rest.find('d')?;
    let spec = &rest[..end];
    let width: usize = if spec.is_empty() { 0 } else { spec.parse().ok()? };
    let number = if spec.starts_with('0') { format!("{i:0width$}") } else { format!("{i:width$}") };
    Some(format!("{}{number}{}", &pattern[..at], &rest[end + 1..]))
}

/// An image sequence without a region of interest or downscale, decoded in parallel (PNG decoding
/// is the slow part of reading a sequence, and OpenCV's reader is sequential). `None` when the
/// pattern is not one this fast path understands, so the caller falls back to OpenCV.
fn read_sequence_parallel(pattern: &str, opts: &ReadOptions, progress: &(dyn Fn(u64) + Sync)) -> Option<Result<Frames, BuildError>> {
    use rayon::prelude::*;
    // Only PNG (the image crate here decodes PNG only); other formats go through OpenCV.
    let png = Path::new(pattern).extension().is_some_and(|e| e.eq_ignore_ascii_case("png"));
    if !png || opts.roi.is_some() || opts.downscale > 1 || pattern.matches('%').count() != 1 {
        return None;
    }
    // OpenCV starts a sequence at the first index that exists among 0..5; so do we.
    let start = (0..5).find(|&i| pattern_path(pattern, i).is_some_and(|p| Path::new(&p).is_file()))?;
    let mut paths = Vec::new();
    let mut i = start;
    while let Some(p) = pattern_path(pattern, i) {
        if !Path::new(&p).is_file() {
            break;
        }
        paths.push(p);
        i += 1;
    }
    let first = opts.first as usize;
    let last = opts.last.map_or(paths.len(), |l| (l as usize + 1).min(paths.len()));
    if first >= last {
        return Some(Err(BuildError::EmptyVideo { path: pattern.into() }));
    }
    let done = std::sync::atomic::AtomicU64::new(0);
    let decoded: Result<Vec<(u32, u32, Vec<u8>)>, BuildError> = paths[first..last]
        .par_iter()
        .map(|p| {
            let img = image::open(p).map_err(|e| BuildError::Video { path: p.clone(), why: e.to_string() })?.to_rgb8();
            progress(done.fetch_add(1, std::sync::atomic::Ordering::Relaxed) + 1);
            Ok((img.width(), img.height(), img.into_raw()))
        })
        .collect();
    let decoded = match decoded {
        Ok(d) => d,
        Err(e) => return Some(Err(e)),
    };
    let (width, height) = (decoded[0].0, decoded[0].1);
    if let Some((k, (w, h, _))) = decoded.iter().enumerate().find(|(_, (w, h, _))| (*w, *h) != (width, height)) {
        return Some(Err(BuildError::Video { path: pattern.into(), why: format!("frame {} is {w}x{h}, the first is {width}x{height}", first + k) }));
    }
    Some(Ok(Frames { rgb: decoded.into_iter().map(|d| d.2).collect(), width, height, fps: 0.0 }))
}

/// Reads frames from `input`, calling `progress(frames_read)` as it goes.
///
/// # Errors
/// [`BuildError::Video`] when the input cannot be opened or decoded, [`BuildError::EmptyVideo`]
/// when no frame is left after the range.
pub fn read(input: &Path, opts: &ReadOptions, progress: &(dyn Fn(u64) + Sync)) -> Result<Frames, BuildError> {
    let name = input.to_str().ok_or_else(|| BuildError::Video { path: input.display().to_string(), why: "path is not UTF-8".into() })?;
    let is_sequence = name.contains('%');
    if is_sequence {
        if let Some(r) = read_sequence_parallel(name, opts, progress) {
            return r;
        }
    }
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

#[cfg(test)]
mod tests {
    #[test]
    fn patterns_expand_like_printf() {
        assert_eq!(super::pattern_path("f/frame_%04d.png", 7).as_deref(), Some("f/frame_0007.png"));
        assert_eq!(super::pattern_path("a%db", 12).as_deref(), Some("a12b"));
        assert_eq!(super::pattern_path("x%3d.png", 5).as_deref(), Some("x  5.png"));
        assert_eq!(super::pattern_path("none.png", 1), None);
    }
}
