//! Keyframe mattes (`--key-mattes DIR`, the paper's semi-automatic workflow): the user draws the
//! figure's matte on a few frames (with the host's Roto, say) and the classic segmenter carries
//! each one to the frames around it. Every frame belongs to its nearest key frame; from there the
//! matte moves one frame at a time along dense optical flow (Farnebäck, "Two-frame motion
//! estimation based on polynomial expansion", SCIA 2003), and each step is cut again by GrabCut,
//! the carried matte as probable foreground and the background model's difference mask near it
//! as probable foreground too, so that the matte follows the figure rather than the flow's drift.

use super::grabcut::{self, Prior};
use super::segment;
use super::BuildError;
use opencv::core::{Mat, Vec2f};
use opencv::prelude::*;
use opencv::{imgproc, video};
use rayon::prelude::*;
use std::path::{Path, PathBuf};

fn cv(e: opencv::Error) -> BuildError {
    BuildError::Segment(e.message)
}

/// Pixels around the carried matte that GrabCut may still give to the figure (the rest of the
/// frame is sure background).
const RING: usize = 16;

/// The key matte files in `dir`: each name's last run of digits is the frame it belongs to,
/// counted from the first frame read (as `--write-mattes` names them: `matte_00040.png`).
///
/// # Errors
/// [`BuildError::Matte`] when the folder cannot be read, holds no numbered file, or numbers one
/// frame twice.
pub fn key_files(dir: &Path) -> Result<Vec<(usize, PathBuf)>, BuildError> {
    let err = |why: String| BuildError::Matte { path: dir.display().to_string(), why };
    let mut keys = Vec::new();
    for e in std::fs::read_dir(dir).map_err(|e| err(e.to_string()))? {
        let p = e.map_err(|e| err(e.to_string()))?.path();
        let Some(stem) = p.file_stem().and_then(|s| s.to_str()).filter(|_| p.is_file()) else { continue };
        let digits: String = stem.chars().rev().skip_while(|c| !c.is_ascii_digit()).take_while(char::is_ascii_digit).collect::<Vec<_>>().into_iter().rev().collect();
        if let Ok(frame) = digits.parse::<usize>() {
            keys.push((frame, p));
        }
    }
    keys.sort();
    if keys.is_empty() {
        return Err(err("holds no key matte (a file whose name ends in its frame number, e.g. matte_00040.png)".into()));
    }
    if let Some(w) = keys.windows(2).find(|w| w[0].0 == w[1].0) {
        return Err(err(format!("two key mattes for frame {}: {} and {}", w[0].0, w[0].1.display(), w[1].1.display())));
    }
    Ok(keys)
}

/// Reads key mattes (grey, the frames' size) for the frames of `keys` below `frames`.
///
/// # Errors
/// [`BuildError::Matte`] for an unreadable file, a wrong size, an empty matte or no key inside
/// the clip.
pub fn read_keys(keys: &[(usize, PathBuf)], frames: usize, w: usize, h: usize) -> Result<Vec<(usize, Vec<u8>)>, BuildError> {
    let out: Vec<(usize, Vec<u8>)> = keys
        .iter()
        .filter(|(f, _)| *f < frames)
        .map(|(f, p)| {
            let err = |why: String| BuildError::Matte { path: p.display().to_string(), why };
            let img = image::open(p).map_err(|e| err(e.to_string()))?.to_luma8();
            if img.width() as usize != w || img.height() as usize != h {
                return Err(err(format!("is {}x{}, frames are {w}x{h}", img.width(), img.height())));
            }
            let m: Vec<u8> = img.into_raw().into_iter().map(|v| if v >= 128 { 255 } else { 0 }).collect();
            if !m.contains(&255) {
                return Err(err("is empty: a key matte must show the figure".into()));
            }
            Ok((*f, m))
        })
        .collect::<Result<_, _>>()?;
    if out.is_empty() {
        return Err(BuildError::Matte { path: keys[0].1.display().to_string(), why: format!("no key matte falls inside the {frames} frames read") });
    }
    Ok(out)
}

/// Dense flow from `to` back to `from` (grey frames): for each pixel of `to`, where it was in
/// `from`, as `[dx, dy]` per pixel.
fn flow_back(from: &Mat, to: &Mat) -> Result<Vec<[f32; 2]>, BuildError> {
    let mut flow = Mat::default();
    video::calc_optical_flow_farneback(to, from, &mut flow, 0.5, 3, 15, 3, 5, 1.2, 0).map_err(cv)?;
    Ok(flow.data_typed::<Vec2f>().map_err(cv)?.iter().map(|v| [v[0], v[1]]).collect())
}

/// `mask` (0/255) carried along `flow` (see [`flow_back`]): nearest neighbour.
fn carry(mask: &[u8], flow: &[[f32; 2]], w: usize, h: usize) -> Vec<u8> {
    (0..w * h)
        .map(|i| {
            let (x, y) = ((i % w) as f32 + flow[i][0], (i / w) as f32 + flow[i][1]);
            let (sx, sy) = (x.round(), y.round());
            if sx < 0.0 || sy < 0.0 || sx >= w as f32 || sy >= h as f32 {
                0
            } else {
                mask[sy as usize * w + sx as usize]
            }
        })
        .collect()
}

/// The carried matte `carried` cut again in `frame`: probable foreground on it and on the
/// difference mask `diff` within [`RING`] pixels of it, probable background elsewhere in that
/// ring, sure background beyond. Returns the new full-frame mask (0/255), or the carried one when
/// it is empty.
fn recut(frame: &[u8], carried: &[u8], diff: Option<&[u8]>, w: usize, h: usize, iterations: i32) -> Result<Vec<u8>, BuildError> {
    let (mut x0, mut y0, mut x1, mut y1) = (usize::MAX, usize::MAX, 0, 0);
    for (i, _) in carried.iter().enumerate().filter(|(_, v)| **v >= 128) {
        let (x, y) = (i % w, i / w);
        (x0, y0, x1, y1) = (x0.min(x), y0.min(y), x1.max(x), y1.max(y));
    }
    if x0 == usize::MAX || iterations <= 0 {
        return Ok(carried.to_vec());
    }
    let (rx, ry) = (x0.saturating_sub(RING), y0.saturating_sub(RING));
    let (rw, rh) = ((x1 + RING + 1).min(w) - rx, (y1 + RING + 1).min(h) - ry);
    // Distance to the carried matte, in the ring only (a box test is enough to bound GrabCut).
    let near = segment::dilate(carried, w, h, RING);
    let prior: Vec<Prior> = (0..rw * rh)
        .map(|k| {
            let i = (ry + k / rw) * w + rx + k % rw;
            let edge = k % rw == 0 || k / rw == 0 || k % rw == rw - 1 || k / rw == rh - 1;
            if edge || near[i] == 0 {
                Prior::Background
            } else if carried[i] >= 128 || diff.is_some_and(|d| d[i] != 0) {
                Prior::ProbableForeground
            } else {
                Prior::ProbableBackground
            }
        })
        .collect();
    let cut = grabcut::refine_with_prior(frame, w, &prior, [rx, ry, rw, rh], iterations)?;
    let mut out = vec![0u8; w * h];
    for y in 0..rh {
        out[(ry + y) * w + rx..(ry + y) * w + rx + rw].copy_from_slice(&cut[y * rw..(y + 1) * rw]);
    }
    Ok(out)
}

/// Each frame's figure mask (0/255, full frame) from the key mattes `keys` (frame, mask; sorted,
/// inside the clip): the key frames keep their own; every other frame is reached from its nearest
/// key (the earlier one on a tie) step by step, carried by optical flow and cut again each step
/// (see the module documentation). `diff` is each frame's background-difference mask, if any.
///
/// # Errors
/// [`BuildError::Segment`] if OpenCV fails.
pub fn propagate(frames: &[Vec<u8>], w: usize, h: usize, keys: &[(usize, Vec<u8>)], diff: &[Option<Vec<u8>>], iterations: i32) -> Result<Vec<Vec<u8>>, BuildError> {
    let n = frames.len();
    let grey = |f: &[u8]| -> Result<Mat, BuildError> {
        let m = Mat::new_rows_cols_with_data(h as i32, (w * 3) as i32, f).map_err(cv)?;
        let m = m.reshape(3, h as i32).map_err(cv)?;
        let mut g = Mat::default();
        imgproc::cvt_color_def(&m, &mut g, imgproc::COLOR_RGB2GRAY).map_err(cv)?;
        Ok(g)
    };
    // The frames each key owns: from halfway to the previous key to halfway to the next.
    let spans: Vec<(usize, usize, usize)> = keys
        .iter()
        .enumerate()
        .map(|(i, (k, _))| {
            let lo = if i == 0 { 0 } else { (keys[i - 1].0 + k) / 2 + 1 };
            let hi = if i + 1 == keys.len() { n - 1 } else { (k + keys[i + 1].0) / 2 };
            (lo, *k, hi)
        })
        .collect();
    let pieces: Vec<Vec<(usize, Vec<u8>)>> = spans
        .par_iter()
        .zip(keys.par_iter())
        .map(|(&(lo, k, hi), (_, key))| {
            let mut out = vec![(k, key.clone())];
            for (range, step) in [((k + 1..=hi).collect::<Vec<_>>(), -1i64), ((lo..k).rev().collect(), 1)] {
                let mut m = key.clone();
                for t in range {
                    let prev = (t as i64 + step) as usize;
                    let flow = flow_back(&grey(&frames[prev])?, &grey(&frames[t])?)?;
                    let carried = carry(&m, &flow, w, h);
                    m = recut(&frames[t], &carried, diff.get(t).and_then(Option::as_deref), w, h, iterations)?;
                    out.push((t, m.clone()));
                }
            }
            Ok(out)
        })
        .collect::<Result<_, BuildError>>()?;
    let mut masks = vec![Vec::new(); n];
    for (t, m) in pieces.into_iter().flatten() {
        masks[t] = m;
    }
    Ok(masks)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn key_names_give_their_frames() {
        let d = tempfile::tempdir().unwrap();
        for name in ["matte_00040.png", "roto.0007.png", "notes.txt", "key12.png"] {
            std::fs::write(d.path().join(name), b"x").unwrap();
        }
        let keys: Vec<usize> = key_files(d.path()).unwrap().into_iter().map(|k| k.0).collect();
        assert_eq!(keys, [7, 12, 40]);
        std::fs::write(d.path().join("again_0040.png"), b"x").unwrap();
        assert!(key_files(d.path()).unwrap_err().to_string().contains("two key mattes for frame 40"));
        let empty = tempfile::tempdir().unwrap();
        assert!(key_files(empty.path()).unwrap_err().to_string().contains("no key matte"));
    }

    #[test]
    fn a_matte_is_carried_along_the_flow() {
        // Flow saying every pixel came from 3 px to its left: the matte moves 3 px right.
        let (w, h) = (10, 4);
        let mask: Vec<u8> = (0..w * h).map(|i| if (2..4).contains(&(i % w)) { 255 } else { 0 }).collect();
        let flow = vec![[-3.0f32, 0.0]; w * h];
        let moved = carry(&mask, &flow, w, h);
        let cols: Vec<usize> = (0..w).filter(|&x| moved[x] == 255).collect();
        assert_eq!(cols, [5, 6]);
    }
}
